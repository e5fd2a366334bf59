"""`exo-pin view`: the exported page draws the leg (checked from a headless Chromium screenshot)
and opens with a camera that frames both legs (checked from the camera written into the page)."""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

import exo_pin
from exo_pin.motion.movements import paper_motion
from exo_pin.studies.view import load_run, replay

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
WIDTH, HEIGHT = 1000, 700


def screenshot(html, png, size=(WIDTH, HEIGHT)):
    cmd = [CHROMIUM, "--headless=new", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
           "--enable-unsafe-swiftshader", f"--window-size={size[0]},{size[1]}", "--virtual-time-budget=3000",
           f"--screenshot={png}", f"file://{html}"]
    for attempt in range(3):  # headless Chromium now and then hangs at start-up (a few % of runs, any page)
        try:
            subprocess.run(cmd, check=True, capture_output=True, timeout=40)
            break
        except subprocess.TimeoutExpired:
            if attempt == 2:
                raise
    from PIL import Image

    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def skin_mask(img):
    """Pixels of the leg's URDF colours (warm: red well above blue); the empty scene is blue and grey."""
    return (img[..., 0] > img[..., 2] + 40) & (img[..., 0] > 90)


def skin_pixels(img):
    return int(skin_mask(img).sum())


def ghost_mask(img, background):
    """Pixels that differ from the empty scene and are bluish (the translucent reference)."""
    diff = np.abs(img - background).sum(axis=-1) > 40
    return diff & (img[..., 2] > img[..., 0] + 40)


def ghost_pixels(img, background):
    return int(ghost_mask(img, background).sum())


def inside(mask, margin):
    """Whether the mask's pixels all lie at least ``margin`` pixels from the image's edges."""
    rows, cols = np.nonzero(mask)
    h, w = mask.shape
    return rows.min() >= margin and cols.min() >= margin and rows.max() < h - margin and cols.max() < w - margin


def scene_commands(html: str) -> list[dict]:
    """The page's drawing commands (meshcat inlines each as a base64 msgpack blob)."""
    import umsgpack

    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'base64,([A-Za-z0-9+/=]+)"', html)]


def _rotation(quat_xyzw):
    x, y, z, w = quat_xyzw
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def framing(html: str, robot) -> dict:
    """The camera and the legs' key points as the page shows them, in pixels of a 1000 x 700 window.

    meshcat's camera sits at ``/Cameras/default`` composed with the Y-up ``rotated`` frame and
    the camera object's ``position`` (default (3, 1, 0)), field of view ``fov`` (default 75 deg,
    vertical). Its viewer's orbit controls make it look at the world origin whatever the
    translation of ``/Cameras/default`` (meshcat-python#133; a page's screenshot agrees to a
    pixel), z up. The points: the pelvis origin and the corners of the pelvis and foot boxes
    (the toe and heel) of the actual leg and the ghost, in every animation frame and the static pose.
    """
    cmds = scene_commands(html)
    transforms = {c["path"]: np.array(c["matrix"], float).reshape(4, 4).T for c in cmds if c["type"] == "set_transform"}
    props = {(c["path"], c["property"]): c["value"] for c in cmds if c["type"] == "set_property"}
    tracks = {}
    for c in cmds:
        if c["type"] == "set_animation":
            for a in c["animations"]:
                keys = {t["name"]: [k["value"] for k in t["keys"]] for t in a["clip"]["tracks"]}
                tracks[a["path"]] = list(zip(keys[".position"], keys[".quaternion"]))

    def parent(path):  # the composed transforms of the path's ancestors
        T, parts = np.eye(4), path.strip("/").split("/")
        for i in range(1, len(parts)):
            T = T @ transforms.get("/" + "/".join(parts[:i]), np.eye(4))
        return T

    cam = "/Cameras/default/rotated/<object>"
    eye_local = np.array(props.get((cam, "position"), [3.0, 1.0, 0.0]), float)
    y_up = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]])
    eye = (transforms.get("/Cameras/default", np.eye(4)) @ y_up @ np.r_[eye_local, 1.0])[:3]
    fov = float(props.get((cam, "fov"), 75.0))
    grid_z = transforms.get("/Grid", np.eye(4))[2, 3]
    boxes = {g.name: np.asarray(g.geometry.halfSide) for g in robot.visual_model.geometryObjects
             if g.name in ("pelvis_0", "foot_0")}
    corners = {n: np.array([[x, y, z, 1.0] for x in (-h[0], h[0]) for y in (-h[1], h[1]) for z in (-h[2], h[2])])
               for n, h in boxes.items()}
    points = {}
    for root in ("actual", "reference"):
        pts = [parent(f"/meshcat/{root}/visuals")[:3, 3]]  # the pelvis origin
        for name, c in corners.items():
            path = f"/meshcat/{root}/visuals/{name}"
            poses = [transforms[path]]
            for pos, quat in tracks.get(path, []):
                T = np.eye(4)
                T[:3, :3], T[:3, 3] = _rotation(quat), pos
                poses.append(T)
            pts += [(parent(path) @ T @ c.T).T[:, :3] for T in poses]
        points[root] = np.vstack(pts)

    f = (HEIGHT / 2) / np.tan(np.radians(fov) / 2)
    back = eye / np.linalg.norm(eye)
    right = np.cross(-back, [0, 0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(back, right)

    def project(p):
        d = p - eye
        depth = -(d @ back)
        return np.stack([WIDTH / 2 + f * (d @ right) / depth, HEIGHT / 2 - f * (d @ up) / depth, depth], axis=-1)

    return {"eye": eye, "camera_translation": transforms.get("/Cameras/default", np.eye(4))[:3, 3], "grid_z": grid_z,
            "points": points, "pixels": {k: project(v) for k, v in points.items()}}


@pytest.mark.parametrize("height_in, weight_lb", [(70, 170), (84, 300), (50, 90)])
def test_page_opens_framed_on_both_legs(height_in, weight_lb, tmp_path):
    """For a short, the default and a tall subject over the full range-of-motion replay: the pelvis,
    toe and heel of the leg and of its ghost project inside a 1000 x 700 window, in front of the
    camera, which looks slightly down from above the grid, itself under the legs."""
    robot = exo_pin.load_subject(exo_pin.Subject.from_imperial(height_in, weight_lb))
    motion = paper_motion("simultaneous", 100.0)
    t, q = motion.t[::10], motion.q[::10]
    page = replay(robot, t, q, q, html=tmp_path / "replay.html")
    view = framing(page.read_text(), robot)
    for root, px in view["pixels"].items():
        assert np.all(px[:, 2] > 0), root  # in front of the camera
        margin = 10
        assert px[:, 0].min() >= margin and px[:, 0].max() <= WIDTH - margin, (root, px[:, 0].min(), px[:, 0].max())
        assert px[:, 1].min() >= margin and px[:, 1].max() <= HEIGHT - margin, (root, px[:, 1].min(), px[:, 1].max())
    lowest = min(p[:, 2].min() for p in view["points"].values())
    assert view["grid_z"] <= lowest + 1e-6 < view["eye"][2]  # the grid is the floor; the camera above it
    elevation = np.degrees(np.arcsin(view["eye"][2] / np.linalg.norm(view["eye"])))
    assert 5 <= elevation <= 30  # looking slightly down at the legs
    # The legs are not lost in the window: together they span at least half its height.
    ys = np.concatenate([px[:, 1] for px in view["pixels"].values()])
    assert ys.max() - ys.min() > HEIGHT / 2
    # meshcat documents /Cameras/default's translation as the orbit's target; its viewer looks at
    # the origin. Both agree only when that translation is zero.
    np.testing.assert_allclose(view["camera_translation"], 0.0, atol=1e-12)


@pytest.mark.skipif(CHROMIUM is None, reason="needs Chromium (Debian: apt-get install chromium; .ci/run installs it)")
def test_exported_page_draws_the_leg_and_its_ghost(robot, tmp_path):
    import meshcat

    motion = paper_motion("simultaneous", 100.0)
    # Replay into a server of our own, so that the empty scene (the same camera and grid, the
    # legs deleted) comes from the same page builder.
    viewer = meshcat.Visualizer()
    try:
        page = replay(robot, motion.t[:500], motion.q[:500], motion.q[:500], html=tmp_path / "replay.html",
                      zmq_url=viewer.window.zmq_url)
        viewer["actual"].delete()
        viewer["reference"].delete()
        (tmp_path / "empty.html").write_text(viewer.static_html())
    finally:
        viewer.window.server_proc.kill()
        viewer.window.server_proc.wait()
    assert "MeshCat.Viewer" in page.read_text() and "http" not in page.read_text()[:2000].lower()
    img = screenshot(page, tmp_path / "replay.png")
    empty = screenshot(tmp_path / "empty.html", tmp_path / "empty.png")
    assert img.shape[:2] == (HEIGHT, WIDTH)
    assert skin_pixels(empty) < 400          # only the red axis of the triad at the pelvis
    assert skin_pixels(img) > 10 * max(skin_pixels(empty), 200)  # the actual leg is drawn
    assert ghost_pixels(img, empty) > 500   # and so is the reference ghost
    # Both legs lie inside the window, away from its edges (the old camera cut the foot off).
    assert inside(skin_mask(img) & ~skin_mask(empty), 20)
    assert inside(ghost_mask(img, empty), 20)


def test_load_run_and_view_command(tmp_path):
    run = lambda *a: subprocess.run([sys.executable, "-m", "exo_pin.cli", *a], capture_output=True, text=True,
                                    timeout=600)
    res = run("track", "--controller", "pd_gravity", "--trajectory", "gait:3:0.5", "--output", str(tmp_path / "r"))
    assert res.returncode == 0, res.stderr
    t, q, q_ref, subject = load_run(tmp_path / "r")
    assert q.shape == q_ref.shape == (t.size, 7) and subject["height_m"] == pytest.approx(70 * 0.0254)
    res = run("view", str(tmp_path / "r"))
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "r" / "replay.html").stat().st_size > 500_000  # meshcat's JavaScript is inlined
    res = run("view", str(tmp_path / "nothing"))
    assert res.returncode == 2 and "not a run folder" in res.stderr


