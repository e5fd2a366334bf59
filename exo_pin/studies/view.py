"""Meshcat replay of a run or a trajectory, and a self-contained HTML export that opens offline.

The actual leg is drawn with the URDF's colours and the reference as a translucent ghost
beside it (``ghost_offset`` metres to the side, default 0.45 m: tracking errors of hundredths of
a degree would make an overlaid ghost invisible). Both are animated with meshcat's
``Animation`` (Pinocchio's ``MeshcatVisualizer`` loads the geometry and gives the node names);
``static_html`` inlines meshcat's JavaScript with the scene, so the page needs no server and
no network.

The page (and the live viewer) opens framed on the replay: every pose of both legs (the corners
of their geometry's bounding boxes in every animation frame, so any subject size and the whole
motion fit) takes at most ``FRAMING_FILL`` of a window of aspect ``FRAMING_ASPECT`` or wider
(1000 x 700 included), seen from the front-left (``VIEW_AZIMUTH_DEG``), looking
``VIEW_ELEVATION_DEG`` down, and meshcat's grid is moved down to the legs' lowest point (the
floor). This meshcat's viewer always looks at the world origin (its orbit controls ignore the
translation of ``/Cameras/default`` that its documentation calls the target), so the scene is
shifted instead: the framing's centre is the origin, the legs' roots (the pelvis) and meshcat's
axes triad are moved by the same translation, and the camera orbits about the legs.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import ExoPinError
from ..leg.model import Robot
from ..util.arguments import real
from ..util.budget import check_memory
from ..util.writing import write_text

__all__ = ["replay", "load_run", "frame_rate", "GHOST_RGBA", "BYTES_PER_FRAME_GEOMETRY"]

GHOST_RGBA = (0.35, 0.65, 1.0, 0.35)
"""Colour of the reference ghost: translucent blue."""

VIEW_AZIMUTH_DEG = 30.0
"""The camera's bearing from the legs' front (+x), towards their lateral side (-y), degrees."""
VIEW_ELEVATION_DEG = 15.0
"""How far the camera looks down, degrees."""
VIEW_FOV_DEG = 50.0
"""The camera's vertical field of view, degrees (meshcat's default is 75)."""
FRAMING_FILL = 0.8
"""The largest fraction of the window's width and height the legs take."""
FRAMING_ASPECT = 4 / 3
"""The narrowest window (width / height) the framing is computed for."""

_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
"""World (z up) to the Y-up frame of ``/Cameras/default/rotated``."""


def _visualizer(robot: Robot, viewer, root: str, color=None):
    from pinocchio.visualize import MeshcatVisualizer

    viz = MeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model.copy(), copy_models=False)
    viz.initViewer(viewer=viewer)
    viz.loadViewerModel(rootNodeName=root, visual_color=None if color is None else list(color))
    return viz


def _local_corners(geometry_object) -> np.ndarray:
    """The 8 corners of a geometry's bounding box in its own frame (its origin if it has none), (8, 4).

    Computed on a clone: the robot's geometry (shared with its visual model's copies) keeps its own
    bounding-box cache untouched."""
    try:
        geom = geometry_object.geometry.clone()
        geom.computeLocalAABB()
        lo, hi = np.asarray(geom.aabb_local.min_, float), np.asarray(geom.aabb_local.max_, float)
    except (AttributeError, RuntimeError, TypeError):
        lo = hi = np.zeros(3)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        lo = hi = np.zeros(3)
    return np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def _placements(viz, q, corners: list[np.ndarray]) -> tuple[list[np.ndarray], np.ndarray]:
    """(homogeneous transforms of every visual geometry at ``q``, with each mesh's scale applied as
    Pinocchio's ``MeshcatVisualizer.display`` does; the corners of their bounding boxes, (m, 3)),
    in the robot's frame. ``corners``: each geometry's :func:`_local_corners`."""
    from pinocchio.visualize.meshcat_visualizer import applyScalingOnHomegeneousTransform

    pin.forwardKinematics(viz.model, viz.data, q)
    pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
    oMg = [M.homogeneous for M in viz.visual_data.oMg]
    transforms = [applyScalingOnHomegeneousTransform(T, g.meshScale) for T, g in zip(oMg, viz.visual_model.geometryObjects)]
    return transforms, np.concatenate([(c @ T.T)[:, :3] for T, c in zip(oMg, corners)])


def _frame(viewer, points: np.ndarray) -> np.ndarray:
    """Aim meshcat's camera at ``points`` (world, z up, (m, 3)) and put its grid under them.

    Returns the translation that brings the framing's centre to the origin, which the caller
    applies to what it draws (the camera looks at the origin). The centre is that of the points'
    box in the camera's axes; the camera sits at the smallest distance that keeps every point
    inside ``FRAMING_FILL`` of the view of a window of aspect ``FRAMING_ASPECT``.
    """
    import meshcat.transformations as tf

    points = points[np.all(np.isfinite(points), axis=1)]
    if not points.size:  # nothing finite to frame (a diverged run): the origin
        points = np.zeros((1, 3))
    az, el = np.radians(VIEW_AZIMUTH_DEG), np.radians(VIEW_ELEVATION_DEG)
    back = np.array([np.cos(el) * np.cos(az), -np.cos(el) * np.sin(az), np.sin(el)])  # target to camera
    right = np.cross(-back, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -back)
    axes = np.stack([right, up, back])
    local = points @ axes.T
    centre = ((local.min(axis=0) + local.max(axis=0)) / 2) @ axes
    r = (points - centre) @ axes.T
    ty = FRAMING_FILL * np.tan(np.radians(VIEW_FOV_DEG) / 2)
    tx = ty * FRAMING_ASPECT
    # A point lies inside the view when |r.right| <= tx (D - r.back) and |r.up| <= ty (D - r.back).
    distance = max(float(np.max(r[:, 2] + np.maximum(np.abs(r[:, 0]) / tx, np.abs(r[:, 1]) / ty))), 1e-3)
    shift = tf.translation_matrix(-centre)
    floor = points[:, 2].min()
    viewer["/Cameras/default"].set_transform(np.eye(4))
    viewer["/Cameras/default/rotated/<object>"].set_property("fov", VIEW_FOV_DEG)
    viewer["/Cameras/default/rotated/<object>"].set_property("position", (_Y_UP @ (distance * back)).tolist())
    viewer["/Grid"].set_transform(tf.translation_matrix([-centre[0], -centre[1], floor - centre[2]]))
    viewer["/Axes"].set_transform(shift)
    return shift


BYTES_PER_FRAME_GEOMETRY = 2048
"""What building the page keeps per animation frame and geometry (meshcat's transform objects and their text)."""


def frame_rate(t: np.ndarray, fps: float) -> float:
    """The replay's frame rate: ``fps``, at most the run's sampling rate (more frames would repeat samples).

    Parameters
    ----------
    t : ndarray, shape (n,)
        The run's sample times, s.
    fps : float
        The frame rate asked for.

    Returns
    -------
    float

    Raises
    ------
    ExoPinError
        ``fps`` not positive and finite.
    """
    fps = real("fps", fps, 0.0, lo_open=True)
    if t.size < 2 or not t[-1] > t[0]:
        return float(fps)
    return float(min(fps, (t.size - 1) / (t[-1] - t[0])))


def replay(robot: Robot, t: np.ndarray, q: np.ndarray, q_ref: np.ndarray | None = None, *,
           html: str | Path | None = None, fps: float = 30.0, ghost_offset: float = 0.45,
           zmq_url: str | None = None, open_browser: bool = False, wait: bool = False) -> Path | None:
    """Animate ``q`` (and the ghost ``q_ref``) over times ``t`` in meshcat.

    Parameters
    ----------
    robot : Robot
        The robot, loaded with its geometry.
    t : array_like, shape (n,)
        Sample times, s, increasing.
    q : array_like, shape (n, nq)
        Joint angles of the actual leg, rad.
    q_ref : array_like, shape (n, nq), optional
        Reference angles, rad, drawn as the translucent ghost (:data:`GHOST_RGBA`).
    html : str or Path, optional
        Write the self-contained page there (parents created) and return its path.
    fps : float, optional
        Frames per second of the animation (the samples nearest each frame are shown).
    ghost_offset : float, optional
        The ghost's sideways (+y) offset from the actual leg, m.
    zmq_url : str, optional
        An existing meshcat server (default: start one for this call).
    open_browser : bool, optional
        Open the live viewer in a browser.
    wait : bool, optional
        With ``open_browser``, block until Ctrl-C (the server is kept running otherwise).

    Returns
    -------
    Path or None
        The page written, None without ``html``.

    Raises
    ------
    ExoPinError
        A robot without geometry, ``q`` / ``q_ref`` not of shape (len(t), nq), or not finite.
    ResourceError
        A page too large to build (:func:`exo_pin.util.budget.check_memory`); ``fps`` above the run's
        sampling rate is lowered to it (:func:`frame_rate`).
    """
    import meshcat
    import meshcat.transformations as tf
    from meshcat.animation import Animation

    if robot.visual_model is None:
        raise ExoPinError("view: the robot was loaded without geometry (geometry=False)")
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape != (t.size, robot.nq) or (q_ref is not None and np.shape(q_ref) != q.shape):
        raise ExoPinError(f"view: expected q of shape ({t.size}, {robot.nq}), got {q.shape}")
    fps = frame_rate(t, fps)
    for name, arr in (("t", t), ("q", q), ("q_ref", q_ref)):
        bad = None if arr is None else np.flatnonzero(~np.isfinite(np.asarray(arr, float).reshape(t.size, -1)).all(axis=1))
        if bad is not None and bad.size:
            more = f" and {bad.size - 1} more" if bad.size > 1 else ""
            raise ExoPinError(f"view: {name}: sample {bad[0]} (t = {t[bad[0]]:g} s){more} not finite")
    check_memory(((t[-1] - t[0]) * fps + 1) * len(robot.visual_model.geometryObjects) * (2 if q_ref is not None else 1)
                 * BYTES_PER_FRAME_GEOMETRY, f"view: a {t[-1] - t[0]:.3g} s replay at {fps:g} frames/s",
                 fix="lower --fps")
    viewer = meshcat.Visualizer(zmq_url=zmq_url)
    try:
        viewer.delete()
        actors = [("actual", _visualizer(robot, viewer, "actual"), q, np.eye(4))]
        if q_ref is not None:
            offset = tf.translation_matrix([0.0, ghost_offset, 0.0])
            actors.append(("reference", _visualizer(robot, viewer, "reference", GHOST_RGBA), np.asarray(q_ref, float),
                           offset))
        # Frames at the animation rate (the run is sampled at the control rate).
        frames = np.arange(t[0], t[-1] + 1e-12, 1.0 / fps) if t.size > 1 else t[:1]
        idx = np.minimum(np.searchsorted(t, frames), t.size - 1)
        shown = np.unique(np.r_[0, idx])  # the static pose and the animation's samples
        poses, points = [], []
        for _, viz, qs, base in actors:
            corners = [_local_corners(g) for g in viz.visual_model.geometryObjects]
            placed = [_placements(viz, qs[k], corners) for k in shown]
            poses.append({int(k): T for k, (T, _) in zip(shown, placed)})
            points += [c @ base[:3, :3].T + base[:3, 3] for _, c in placed]
        shift = _frame(viewer, np.concatenate(points))
        anim = Animation(default_framerate=fps)
        for (root, viz, _, base), pose in zip(actors, poses):
            viewer[root].set_transform(shift @ base)
            names = [viz.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in viz.visual_model.geometryObjects]
            for name, T in zip(names, pose[0]):  # the first frame as the static pose
                viewer[name].set_transform(T)
            for f, k in enumerate(idx):
                with anim.at_frame(viewer, f) as frame:
                    for name, T in zip(names, pose[int(k)]):
                        frame[name].set_transform(T)
        viewer.set_animation(anim, play=True, repetitions=0)
        out = None
        if html is not None:
            out = Path(html)
            out.parent.mkdir(parents=True, exist_ok=True)
            write_text(out, viewer.static_html())
        if open_browser:
            viewer.open()
            if wait:
                print(f"meshcat at {viewer.url()}; Ctrl-C to stop")
                try:
                    while True:
                        time.sleep(1.0)
                except KeyboardInterrupt:
                    pass
        return out
    finally:
        proc = getattr(viewer.window, "server_proc", None)
        if proc is not None and zmq_url is None and not (open_browser and not wait):
            proc.kill()
            proc.wait()


def load_run(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, dict | None]:
    """What a replay needs from an ``exo-pin track`` output folder: :meth:`exo_pin.sim.results.SimResult.read`.

    Parameters
    ----------
    path : str or Path
        The run's folder (``timeseries.csv``, ``metrics.json``).

    Returns
    -------
    t, q, q_ref, subject
        As :meth:`~exo_pin.sim.results.SimResult.read` returns them.

    Raises
    ------
    ExoPinError
        A folder that is not a run's, or a damaged ``timeseries.csv``.
    """
    from ..sim.results import SimResult

    return SimResult.read(path)
