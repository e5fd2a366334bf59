"""What the stance leg needs of a laboratory's scaled OpenSim model (``.osim``): the hip centre in the pelvis.

The IK file places the pelvis's origin; the stance hip's centre is that origin plus the hip joint's offset in
the pelvis frame. In an OpenSim 4 model (``Version`` 40000 and later) the hip joint (``hip_r``, ``hip_l``)
names its parent frame (``socket_parent_frame``, a ``PhysicalOffsetFrame`` on ``/bodyset/pelvis`` among the
joint's ``frames``) and the offset is that frame's ``translation``; in an OpenSim 3 model the joint's
``location_in_parent``. Both are in the pelvis frame, OpenSim axes (X forward, Y up, Z right), metres.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import TrajectoryFileError
from ..util.reading import read_bytes
from .labreaders import check_side

__all__ = ["hip_offset", "OSIM_MAX_BYTES"]

OSIM_MAX_BYTES = 64 << 20
"""The largest ``.osim`` read (OpenSim's full-body models are a few MB)."""


def _vector(text: str | None, where: str, what: str) -> NDArray[np.float64]:
    try:
        v = np.array([float(x) for x in (text or "").split()])
    except ValueError:
        v = np.zeros(0)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise TrajectoryFileError(f"{where}: {what} is {(text or '').strip()[:60]!r}, not three numbers", file=where)
    return v


def hip_offset(path: str | Path, side: str = "right") -> NDArray[np.float64]:
    """The hip centre of ``side`` in the pelvis frame of an OpenSim model (module docstring).

    Parameters
    ----------
    path : str or Path
        The ``.osim`` file.
    side : {"right", "left"}, optional
        The hip: the joint ``hip_r`` (``hip_l``).

    Returns
    -------
    ndarray, shape (3,)
        m, OpenSim axes.

    Raises
    ------
    TrajectoryFileError
        Not XML, no such hip joint, a parent frame that is not on the pelvis, or an offset that is not three
        numbers.
    """
    where = str(path)
    check_side(side, "--side")
    try:
        root = ET.fromstring(read_bytes(path, "--osim", OSIM_MAX_BYTES))
    except ET.ParseError as exc:
        raise TrajectoryFileError(f"{where}: not an XML file ({exc})", file=where) from None
    name = "hip_r" if side == "right" else "hip_l"
    joint = next((j for j in root.iter() if j.get("name") == name and j.find("coordinates") is not None), None)
    if joint is None:
        raise TrajectoryFileError(f"{where}: no joint {name!r}: not an OpenSim model with a {side} hip", file=where)
    legacy = joint.find("location_in_parent")
    if legacy is not None:
        return _vector(legacy.text, where, f"{name}'s location_in_parent")
    parent = (joint.findtext("socket_parent_frame") or "").strip()
    frame = next((f for f in joint.iter("PhysicalOffsetFrame") if f.get("name") == parent), None)
    if frame is None:
        raise TrajectoryFileError(f"{where}: {name}'s parent frame {parent!r} is not among its frames", file=where)
    on = (frame.findtext("socket_parent") or "").strip()
    if not on.endswith("pelvis"):
        raise TrajectoryFileError(f"{where}: {name}'s parent frame is on {on!r}, not the pelvis", file=where)
    return _vector(frame.findtext("translation"), where, f"{name}'s parent frame translation")
