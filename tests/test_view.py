"""`exo-pin view`: the exported page draws the leg (checked from a headless Chromium screenshot)."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest

from exo_pin.motions import paper_motion
from exo_pin.view import load_run, replay

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


def screenshot(html, png):
    subprocess.run([CHROMIUM, "--headless=new", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader", "--window-size=640,480", "--virtual-time-budget=3000",
                    f"--screenshot={png}", f"file://{html}"], check=True, capture_output=True, timeout=120)
    from PIL import Image

    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def skin_pixels(img):
    """Pixels of the leg's URDF colours (warm: red well above blue); the empty scene is blue and grey."""
    return int(((img[..., 0] > img[..., 2] + 40) & (img[..., 0] > 90)).sum())


def ghost_pixels(img, background):
    """Pixels that differ from the empty scene and are bluish (the translucent reference)."""
    diff = np.abs(img - background).sum(axis=-1) > 40
    return int((diff & (img[..., 2] > img[..., 0] + 40)).sum())


@pytest.mark.skipif(CHROMIUM is None, reason="needs Chromium (Debian: apt-get install chromium; .ci/run installs it)")
def test_exported_page_draws_the_leg_and_its_ghost(robot, tmp_path):
    import meshcat

    motion = paper_motion("simultaneous", 100.0)
    page = replay(robot, motion.t[:500], motion.q[:500], motion.q[:500], html=tmp_path / "replay.html")
    assert "MeshCat.Viewer" in page.read_text() and "http" not in page.read_text()[:2000].lower()
    # The empty scene with the same camera: the same page builder with nothing loaded.
    viewer = meshcat.Visualizer()
    try:
        viewer.delete()
        import meshcat.transformations as tf

        viewer["/Cameras/default"].set_transform(tf.translation_matrix([0.0, 0.225, -0.45]))
        viewer["/Cameras/default/rotated/<object>"].set_property("position", [1.6, 0.0, 0.15])
        (tmp_path / "empty.html").write_text(viewer.static_html())
    finally:
        viewer.window.server_proc.kill()
    img = screenshot(page, tmp_path / "replay.png")
    empty = screenshot(tmp_path / "empty.html", tmp_path / "empty.png")
    assert skin_pixels(empty) < 200          # only the red axis of the origin triad
    assert skin_pixels(img) > 10 * max(skin_pixels(empty), 100)  # the actual leg is drawn
    assert ghost_pixels(img, empty) > 500   # and so is the reference ghost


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
