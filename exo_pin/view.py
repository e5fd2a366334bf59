"""Meshcat replay of a run or a trajectory, and a self-contained HTML export that opens offline.

The actual leg is drawn with the URDF's colours and the reference as a translucent ghost
beside it (``ghost_offset`` metres to the side, default 0.45 m: tracking errors of hundredths of
a degree would make an overlaid ghost invisible). Both are animated with meshcat's
``Animation`` (Pinocchio's ``MeshcatVisualizer`` loads the geometry and gives the node names);
``static_html`` inlines meshcat's JavaScript with the scene, so the page needs no server and
no network.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from .model import Robot

__all__ = ["replay", "load_run", "GHOST_RGBA"]

GHOST_RGBA = (0.35, 0.65, 1.0, 0.35)
"""Colour of the reference ghost: translucent blue."""


def _visualizer(robot: Robot, viewer, root: str, color=None):
    from pinocchio.visualize import MeshcatVisualizer

    viz = MeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model.copy(), copy_models=False)
    viz.initViewer(viewer=viewer)
    viz.loadViewerModel(rootNodeName=root, visual_color=None if color is None else list(color))
    return viz


def _placements(viz, q, base: np.ndarray) -> list[np.ndarray]:
    """Homogeneous transforms of every visual geometry at ``q``, offset by ``base``, with each mesh's
    scale applied as Pinocchio's ``MeshcatVisualizer.display`` does."""
    from pinocchio.visualize.meshcat_visualizer import applyScalingOnHomegeneousTransform

    pin.forwardKinematics(viz.model, viz.data, q)
    pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
    return [applyScalingOnHomegeneousTransform(base @ M.homogeneous, g.meshScale)
            for M, g in zip(viz.visual_data.oMg, viz.visual_model.geometryObjects)]


def replay(robot: Robot, t: np.ndarray, q: np.ndarray, q_ref: np.ndarray | None = None, *,
           html: str | Path | None = None, fps: float = 30.0, ghost_offset: float = 0.45,
           zmq_url: str | None = None, open_browser: bool = False, wait: bool = False) -> Path | None:
    """Animate ``q`` (and the ghost ``q_ref``) over times ``t`` in meshcat.

    Args:
        html: write the self-contained page there and return its path.
        zmq_url: an existing meshcat server (default: start one for this call).
        open_browser: open the live viewer in a browser; ``wait`` blocks until Ctrl-C.
    """
    import meshcat
    import meshcat.transformations as tf
    from meshcat.animation import Animation

    if robot.visual_model is None:
        raise ValueError("view: the robot was loaded without geometry (geometry=False)")
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape != (t.size, robot.nq) or (q_ref is not None and np.shape(q_ref) != q.shape):
        raise ValueError(f"view: expected q of shape ({t.size}, {robot.nq}), got {q.shape}")
    viewer = meshcat.Visualizer(zmq_url=zmq_url)
    try:
        viewer.delete()
        actors = [(_visualizer(robot, viewer, "actual"), q, np.eye(4))]
        if q_ref is not None:
            offset = tf.translation_matrix([0.0, ghost_offset, 0.0])
            actors.append((_visualizer(robot, viewer, "reference", GHOST_RGBA), np.asarray(q_ref, float), offset))
        viewer["/Cameras/default"].set_transform(tf.translation_matrix([0.0, ghost_offset / 2, -0.45]))
        viewer["/Cameras/default/rotated/<object>"].set_property("position", [1.6, 0.0, 0.15])
        # Frames at the animation rate (the run is sampled at the control rate).
        frames = np.arange(t[0], t[-1] + 1e-12, 1.0 / fps) if t.size > 1 else t[:1]
        idx = np.minimum(np.searchsorted(t, frames), t.size - 1)
        anim = Animation(default_framerate=fps)
        for viz, qs, base in actors:
            names = [viz.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in viz.visual_model.geometryObjects]
            for name, T in zip(names, _placements(viz, qs[0], base)):  # the first frame as the static pose
                viewer[name].set_transform(T)
            for f, k in enumerate(idx):
                with anim.at_frame(viewer, f) as frame:
                    for name, T in zip(names, _placements(viz, qs[k], base)):
                        frame[name].set_transform(T)
        viewer.set_animation(anim, play=True, repetitions=0)
        out = None
        if html is not None:
            out = Path(html)
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(viewer.static_html(), encoding="utf-8")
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
    """(t, q, q_ref, subject) from a ``track`` output folder (timeseries.csv, metrics.json)."""
    path = Path(path)
    ts = path / "timeseries.csv"
    if not ts.is_file():
        raise ValueError(f"view: {path}: no timeseries.csv (expected an `exo-pin track` output folder)")
    header = ts.read_text(encoding="utf-8").splitlines()[0].split(",")
    data = np.loadtxt(ts, delimiter=",", skiprows=1, ndmin=2)
    col = {name: i for i, name in enumerate(header)}
    try:
        q = data[:, [col[f"q{j}"] for j in range(1, 8)]]
        q_ref = data[:, [col[f"q_ref{j}"] for j in range(1, 8)]]
    except KeyError as exc:
        raise ValueError(f"view: {ts}: missing column {exc.args[0]}") from None
    subject = None
    if (path / "metrics.json").is_file():
        subject = json.loads((path / "metrics.json").read_text(encoding="utf-8")).get("subject")
    return data[:, col["t"]], q, q_ref, subject
