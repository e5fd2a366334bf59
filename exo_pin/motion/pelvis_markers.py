"""The pelvis's motion from a C3D file's pelvis markers: the stance leg's moving base without an IK file (beyond the paper).

* **The pelvis frame** (ISB: Wu et al. 2002, J Biomech 35:543-548, its origin moved to Plug-in Gait's): origin O at
  the ASIS midpoint (LASI + RASI) / 2; Z along RASI - LASI (right); X the part of O - S orthogonal to Z (forward),
  S the PSIS midpoint (LPSI + RPSI) / 2, or SACR where the file lacks a PSIS marker; Y = Z x X (up). These are
  OpenSim's pelvis axes (X forward, Y up, Z right); Plug-in Gait's pelvis (x forward, y left, z up, the same
  origin) is the same frame, its axes X, -Z and Y.
* **The hip joint centre** by Harrington et al. 2007 (J Biomech 40:595-602, "Prediction of the hip joint centre in
  adults, children, and patients with cerebral palsy based on magnetic resonance imaging"), from the pelvis width
  PW = \\|RASI - LASI\\| and depth PD = \\|O - S\\|, in mm, in that frame: x = -0.24 PD - 9.9, y = -0.30 PW - 10.9,
  z = 0.33 PW + 7.3 (the right hip; the left's z negated). PW and PD are their medians over the trial (a rigid
  pelvis): one hip offset, as an OpenSim model's ``location_in_parent``.
* **The lab's axes** are the force platforms' (:mod:`exo_pin.motion.platforms`): Z up, OpenSim's X = X_lab,
  Y = Z_lab, Z = -Y_lab.
* **Angles**: the frame's rotation in OpenSim's ground, R = Rz(tilt) Rx(list) Ry(rotation) (intrinsic Z X Y, as
  OpenSim's pelvis coordinates), each angle unwrapped over the trial, and O as the translations go through
  :func:`exo_pin.motion.pelvis.pelvis_motion`: the same splines, derivatives and frames as an IK file's pelvis.
* **Gaps** (a NaN sample, a negative residual, a marker at exactly the origin): ``gaps`` as
  :func:`exo_pin.motion.gaps.handle_gaps` takes it, by default ``fill`` (bridged up to 0.1 s; longer, or at an end
  of the trial, refused naming the marker's column and frames). A marker the file lacks is refused by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError, TrajectoryFileError
from .files import MIN_ROWS_DERIVED
from .gaps import GAP_MODES, handle_gaps
from .labfiles import LabTable
from .labreaders import check_side
from .pelvis import PelvisMotion, pelvis_motion
from .platforms import LAB_TO_OPENSIM, _point_scale, _point_times, c3d_markers, open_c3d

__all__ = ["PelvisMarkers", "pelvis_markers", "pelvis_from_c3d", "harrington_hip", "PELVIS_MARKERS",
           "PELVIS_WIDTH_M", "PELVIS_DEPTH_M"]

PELVIS_MARKERS = ("LASI", "RASI", "LPSI", "RPSI", "SACR")
"""Plug-in Gait's pelvis markers (matched in any case, a ``Name:`` prefix aside)."""
PELVIS_WIDTH_M = (0.10, 0.50)
"""The ASIS distances read as a pelvis's, m (a child's 0.15 to a large adult's 0.35, with margins)."""
PELVIS_DEPTH_M = (0.05, 0.35)
"""The ASIS-to-PSIS midpoint distances read as a pelvis's, m."""


def harrington_hip(width: float, depth: float, side: str = "right") -> NDArray[np.float64]:
    """The hip joint centre in the pelvis frame by Harrington et al. 2007 (module docstring), OpenSim's axes.

    Parameters
    ----------
    width : float
        The pelvis width, \\|RASI - LASI\\|, m.
    depth : float
        The pelvis depth, \\|ASIS midpoint - PSIS midpoint\\|, m.
    side : {"right", "left"}, optional
        The hip.

    Returns
    -------
    ndarray, shape (3,)
        X forward, Y up, Z right, m, from the ASIS midpoint.

    Raises
    ------
    ExoPinError
        A side not right or left.
    """
    lateral = 0.33 * width + 0.0073
    return np.array([-0.24 * depth - 0.0099, -0.30 * width - 0.0109,
                     lateral if check_side(side, "--side") == "right" else -lateral])


@dataclass(frozen=True, eq=False)
class PelvisMarkers:
    """The pelvis as its markers give it, in OpenSim's ground axes, before smoothing.

    Parameters
    ----------
    t : ndarray, shape (n,)
        The frames' times, s.
    angles : ndarray, shape (n, 3)
        Tilt, list and rotation, rad (R = Rz(tilt) Rx(list) Ry(rotation)), unwrapped.
    origin : ndarray, shape (n, 3)
        The ASIS midpoint, m.
    hip_offset : ndarray, shape (3,)
        The side's hip centre in the pelvis frame (Harrington et al. 2007), m.
    width, depth : float
        The pelvis width and depth (medians), m.
    source : str
        The file, the markers used and what the gaps got, for messages.
    """

    t: NDArray[np.float64]
    angles: NDArray[np.float64]
    origin: NDArray[np.float64]
    hip_offset: NDArray[np.float64]
    width: float
    depth: float
    source: str


def _markers(c3d, where: str) -> tuple[list[str], dict[str, NDArray]]:
    """The markers used (LASI, RASI, then LPSI and RPSI or SACR), refused by name where the file lacks one."""
    found = c3d_markers(c3d, where, set(PELVIS_MARKERS), option="--trajectory")
    need = "the pelvis needs LASI, RASI and LPSI with RPSI, or SACR"
    for name in ("LASI", "RASI"):
        if name not in found:
            raise TrajectoryFileError(f"{where}: no {name} marker: {need}", option="--trajectory", file=where,
                                      column=name)
    back = ["LPSI", "RPSI"] if "LPSI" in found and "RPSI" in found else ["SACR"]
    if back == ["SACR"] and "SACR" not in found:
        lacking = next(n for n in ("LPSI", "RPSI") if n not in found)
        raise TrajectoryFileError(f"{where}: no {lacking} marker (nor SACR): {need}", option="--trajectory", file=where,
                                  column=lacking)
    return ["LASI", "RASI", *back], found


def _frame(lasi: NDArray, rasi: NDArray, back: NDArray, where: str) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The pelvis frame (module docstring) in OpenSim's ground: rotation (n, 3, 3), origin, width and depth (n,)."""
    origin = (lasi + rasi) / 2.0
    across = rasi - lasi
    width = np.linalg.norm(across, axis=1)
    to_front = origin - back
    depth = np.linalg.norm(to_front, axis=1)
    z = across / np.maximum(width, 1e-12)[:, None]
    x = to_front - np.einsum("ij,ij->i", to_front, z)[:, None] * z
    size = np.linalg.norm(x, axis=1)
    if np.any(size < 0.2 * np.maximum(depth, 1e-12)) or np.any(width < 1e-6):
        k = int(np.argmax((size < 0.2 * depth) | (width < 1e-6)))
        raise TrajectoryFileError(f"{where}: sample {k + 1}: the pelvis markers are nearly in line; no pelvis frame can "
                                  "be drawn through them", option="--trajectory", file=where)
    x = x / size[:, None]
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2), origin, width, depth


def pelvis_markers(path: str | Path, side: str = "right", gaps: str = "fill") -> PelvisMarkers:
    """The pelvis frame, its angles and the hip offset from a C3D file's pelvis markers (module docstring).

    Parameters
    ----------
    path : str or Path
        The C3D file.
    side : {"right", "left"}, optional
        The hip whose offset is given.
    gaps : {"refuse", "fill", "trim"}, optional
        What a marker's missing samples get (:func:`exo_pin.motion.gaps.handle_gaps`); default ``fill``.

    Returns
    -------
    PelvisMarkers

    Raises
    ------
    TrajectoryFileError
        What :func:`exo_pin.motion.platforms.open_c3d` refuses; no LASI or RASI, or neither LPSI with RPSI nor
        SACR (named); gaps the mode cannot bridge (the marker's column and frames); fewer than six frames; markers
        in line, or a pelvis width or depth no pelvis has (units?).
    ExoPinError
        A ``side`` or ``gaps`` not among the choices.
    """
    check_side(side, "--side")
    if gaps not in GAP_MODES:
        raise ExoPinError(f"gaps: expected one of {', '.join(GAP_MODES)}, got {gaps!r}", option="gaps")
    where = str(path)
    c3d = open_c3d(path, "--trajectory")
    scale = _point_scale(c3d, where, "--trajectory")
    t, frames = _point_times(c3d, where, "--trajectory")
    names, found = _markers(c3d, where)
    columns = [f"{n}.{a}" for n in names for a in "XYZ"]
    values = np.column_stack([found[n] for n in names]) if t.size else np.empty((0, len(columns)))
    table = LabTable(where, t, frames, "frame", columns, lambda c: values[:, columns.index(c)], False, "")
    values, keep, note = handle_gaps(table, columns, values, gaps)
    t = t[keep]
    if t.size < MIN_ROWS_DERIVED:
        raise TrajectoryFileError(f"{where}: {t.size} frames of pelvis markers; the pelvis's motion needs at least "
                                  f"{MIN_ROWS_DERIVED}", option="--trajectory", file=where)
    pts = [values[:, 3 * i:3 * i + 3] * scale @ LAB_TO_OPENSIM.T for i in range(len(names))]
    back = pts[2] if len(names) == 3 else (pts[2] + pts[3]) / 2.0
    R, origin, width, depth = _frame(pts[0], pts[1], back, where)
    pw, pd = float(np.median(width)), float(np.median(depth))
    for what, value, (low, high) in (("width", pw, PELVIS_WIDTH_M), ("depth", pd, PELVIS_DEPTH_M)):
        if not low <= value <= high:
            raise TrajectoryFileError(f"{where}: a pelvis {what} of {value:.3g} m, outside {low:g}-{high:g} m: not a "
                                      "pelvis's markers, or POINT:UNITS is wrong", option="--trajectory", file=where)
    from scipy.spatial.transform import Rotation

    angles = np.unwrap(Rotation.from_matrix(R).as_euler("ZXY"), axis=0)
    source = f"{where} (pelvis from {', '.join(names)}; hip by Harrington et al. 2007{'; ' + note if note else ''})"
    return PelvisMarkers(t, angles, origin, harrington_hip(pw, pd, side), pw, pd, source)


def pelvis_from_c3d(path: str | Path, side: str = "right", at: ArrayLike | None = None, *,
                    gaps: str = "fill", lowpass_hz: float | None = None) -> PelvisMotion:
    """The pelvis's motion from a C3D file's pelvis markers, the side's hip centre its moving base (module docstring).

    Parameters
    ----------
    path : str or Path
        The C3D file.
    side : {"right", "left"}, optional
        The stance hip.
    at : array_like, optional
        The times to give the motion at (default the file's frames'), inside the trial.
    gaps : {"refuse", "fill", "trim"}, optional
        What a marker's missing samples get; default ``fill``.
    lowpass_hz : float, optional
        OpenSim's coordinate low-pass (:func:`exo_pin.motion.pelvis.pelvis_motion`).

    Returns
    -------
    PelvisMotion
        As :func:`exo_pin.motion.pelvis.pelvis_from_storage` gives it, in the leg's world frame.

    Raises
    ------
    TrajectoryFileError
        What :func:`pelvis_markers` refuses.
    ExoPinError
        A ``side`` or ``gaps`` not among the choices.
    """
    m = pelvis_markers(path, side, gaps)
    return pelvis_motion(m.t, m.angles, m.origin, m.hip_offset, at, lowpass_hz)
