"""A gait trial's ground reaction on one foot, read from OpenSim's files (beyond the paper: the stance leg).

* An **ExternalLoads** ``.xml`` (what OpenSim's Inverse Dynamics tool takes): each ``ExternalForce`` names
  the body it acts on (``applied_to_body``: ``calcn_r``, ``calcn_l``), the frames its force and point are
  expressed in, the column prefixes of its force, point and torque (``force_identifier`` ``ground_force_v``
  gives ``ground_force_vx``, ``_vy``, ``_vz``) and the Storage file that holds them (``datafile``, or each
  force's ``data_source_name``), a path relative to the ``.xml``.
* A ground-reaction **Storage** ``.mot``/``.sto`` alone, with OpenSim's example column names: the first
  platform's ``ground_force_v*``, ``ground_force_p*``, ``ground_torque_*`` for the right foot and the
  ``1_``-prefixed set for the left (the pairing of OpenSim's gait10dof18musc and Hamner examples).

The result is :class:`GroundReaction` in the laboratory's ground frame, OpenSim's axes (X forward, Y up,
Z right), SI units: force (N), its point of application, the centre of pressure (m), and the free moment
(N m). Only forces and points expressed in ``ground`` are read (the examples' and the common case); another
frame is refused by name. Rotating into the leg's frame (x forward, y left, z up) is the caller's, with the
pelvis's motion. :data:`GROUND_REACTION_FORMATS` is their suffix table (:mod:`exo_pin.motion.formats`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import TrajectoryFileError
from ..util.reading import read_bytes
from .formats import FileFormat, FormatTable
from .labfiles import storage_table
from .labreaders import check_side

__all__ = ["GroundReaction", "read_external_loads", "read_grf_storage", "GROUND_REACTION_FORMATS", "read_ground_reaction",
           "EXTERNAL_LOADS_MAX_BYTES", "SIDES", "OPENSIM_TO_LEG"]

EXTERNAL_LOADS_MAX_BYTES = 1 << 20
"""The largest ExternalLoads ``.xml`` read: OpenSim's are a few kB."""
OPENSIM_TO_LEG = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""OpenSim's ground axes (X forward, Y up, Z right) into the leg's base frame's (x forward, y left, z up):
a vector's leg coordinates are ``OPENSIM_TO_LEG @ v``."""
SIDES = {"right": ("_r", ""), "left": ("_l", "1_")}
"""Per foot: the suffix of OpenSim's foot bodies (``calcn_r``) and the prefix of its example columns."""


@dataclass(frozen=True, eq=False)
class GroundReaction:
    """One foot's ground reaction over a trial, in the ground frame (OpenSim axes: X forward, Y up, Z right).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    force : ndarray, shape (n, 3)
        The force the ground applies to the foot, N.
    point : ndarray, shape (n, 3)
        Its point of application (the centre of pressure), m.
    torque : ndarray, shape (n, 3)
        The free moment about that point, N m.
    body : str
        The body OpenSim applies it to (``calcn_r``).
    source : str
        The file(s) it came from, for messages.
    """

    t: NDArray[np.float64]
    force: NDArray[np.float64]
    point: NDArray[np.float64]
    torque: NDArray[np.float64]
    body: str
    source: str

    def in_leg_frame(self, hip_centre: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Force, point and free moment in the leg's base frame (REP-103: x forward, y left, z up) with the hip
        centre at ``hip_centre`` (ground coordinates, OpenSim axes) and the pelvis upright and still: OpenSim's
        X, Y, Z are the leg's x, z and -y; the point is taken relative to the hip centre.

        Parameters
        ----------
        hip_centre : array_like, shape (3,) or (n, 3)
            The stance hip's centre in the ground frame, m (one point, or one a sample).

        Returns
        -------
        force, point, moment : ndarray, shape (n, 3)
            N, m and N m, in the leg's axes.
        """
        hip = np.broadcast_to(np.asarray(hip_centre, dtype=float), self.point.shape)
        return self.force @ OPENSIM_TO_LEG.T, (self.point - hip) @ OPENSIM_TO_LEG.T, self.torque @ OPENSIM_TO_LEG.T

    def loaded(self, threshold_n: float = 20.0) -> NDArray[np.bool_]:
        """The samples where the foot is loaded: the vertical force above ``threshold_n`` (the stance phase).

        Parameters
        ----------
        threshold_n : float, optional
            The vertical force that counts as contact, N (default 20, the issue's stance threshold).

        Returns
        -------
        ndarray of bool, shape (n,)
        """
        return self.force[:, 1] > threshold_n


def _columns(table, prefix: str, where: str, axes: str = "xyz") -> NDArray[np.float64]:
    names = [f"{prefix}{a}" for a in axes]
    missing = [n for n in names if n not in table.columns]
    if missing:
        raise TrajectoryFileError(f"{where}: no column {missing[0]!r} (its columns: {', '.join(table.columns[:12])}"
                                  f"{' ...' if len(table.columns) > 12 else ''})", file=where, column=missing[0])
    out = np.column_stack([table.read(n) for n in names])
    bad = np.flatnonzero(~np.isfinite(out).all(axis=1))
    if bad.size:
        raise TrajectoryFileError(f"{where}: {prefix}{axes}: {table.row_word} {int(table.rows[bad[0]])} holds a value that "
                                  "is not a number", file=where, row=int(table.rows[bad[0]]), column=names[0])
    return out


def _reaction(path: Path, force_id: str, point_id: str, torque_id: str, body: str, source: str) -> GroundReaction:
    table = storage_table(path, option="--grf")
    where = str(path)
    return GroundReaction(table.t, _columns(table, force_id, where), _columns(table, point_id, where),
                          _columns(table, torque_id, where), body, source)


def read_grf_storage(path: str | Path, side: str = "right") -> GroundReaction:
    """One foot's ground reaction from a Storage file with OpenSim's example column names (module docstring).

    Parameters
    ----------
    path : str or Path
        The ``.mot``/``.sto`` file.
    side : {"right", "left"}, optional
        The foot: ``ground_force_v*``... for the right, ``1_ground_force_v*``... for the left.

    Returns
    -------
    GroundReaction

    Raises
    ------
    TrajectoryFileError
        A file that is not a Storage file, or a missing or non-numeric column.
    """
    suffix, prefix = _side(side)
    return _reaction(Path(path), f"{prefix}ground_force_v", f"{prefix}ground_force_p", f"{prefix}ground_torque_",
                     f"calcn{suffix}", str(path))


def _side(side: str) -> tuple[str, str]:
    return SIDES[check_side(side, "--side")]


def _text(node: ET.Element, tag: str, where: str, default: str | None = None) -> str:
    found = node.find(tag)
    if found is None or not (found.text or "").strip():
        if default is not None:
            return default
        raise TrajectoryFileError(f"{where}: ExternalForce {node.get('name')!r} has no <{tag}>", file=where)
    return found.text.strip()


def read_external_loads(path: str | Path, side: str = "right") -> GroundReaction:
    """One foot's ground reaction from an OpenSim ExternalLoads ``.xml`` and the Storage file it names.

    Parameters
    ----------
    path : str or Path
        The ``.xml``.
    side : {"right", "left"}, optional
        The foot: the ``ExternalForce`` applied to a body ending ``_r`` (``_l``).

    Returns
    -------
    GroundReaction

    Raises
    ------
    TrajectoryFileError
        A file that is not XML or holds no ExternalLoads, no force on that foot (or two), a force or point
        expressed in another frame than ``ground``, no data file named, or what :func:`read_grf_storage`'s
        reading refuses in the data file.
    """
    path = Path(path)
    where = str(path)
    suffix, _ = _side(side)
    try:
        root = ET.fromstring(read_bytes(path, "--grf", EXTERNAL_LOADS_MAX_BYTES))
    except ET.ParseError as exc:
        raise TrajectoryFileError(f"{where}: not an XML file ({exc})", file=where) from None
    loads = root if root.tag == "ExternalLoads" else root.find("ExternalLoads")
    if loads is None:
        raise TrajectoryFileError(f"{where}: no <ExternalLoads> element: not an OpenSim external loads file", file=where)
    forces = loads.findall("./objects/ExternalForce")
    bodies = [_text(f, "applied_to_body", where) for f in forces]
    mine = [f for f, b in zip(forces, bodies) if b.endswith(suffix)]
    if len(mine) != 1:
        raise TrajectoryFileError(f"{where}: {len(mine)} ExternalForce elements act on a {side} foot (a body ending "
                                  f"{suffix!r}); its forces act on {', '.join(bodies) or 'nothing'}", file=where,
                                  option="--side")
    force = mine[0]
    for tag in ("force_expressed_in_body", "point_expressed_in_body"):
        frame = _text(force, tag, where, default="ground")
        if frame != "ground":
            raise TrajectoryFileError(f"{where}: ExternalForce {force.get('name')!r}: <{tag}> is {frame!r}; only forces "
                                      "and points expressed in ground are read", file=where)
    datafile = (loads.findtext("datafile") or "").strip() or _text(force, "data_source_name", where)
    data = Path(datafile) if Path(datafile).is_absolute() else path.parent / datafile
    return _reaction(data, _text(force, "force_identifier", where), _text(force, "point_identifier", where),
                     _text(force, "torque_identifier", where), bodies[forces.index(force)], f"{where} ({data})")


GROUND_REACTION_FORMATS = FormatTable("ground-reaction", (
    FileFormat(".xml", "an OpenSim ExternalLoads file, with the Storage file it names", read_external_loads, True),
    FileFormat(".mot", "an OpenSim ground-reaction Storage file, OpenSim's example column names", read_grf_storage, True),
    FileFormat(".sto", "an OpenSim ground-reaction Storage file, OpenSim's example column names", read_grf_storage, True),
))
"""The ground-reaction files read, by suffix (C3D force platforms and insole CSV come next)."""


def read_ground_reaction(path: str | Path, side: str = "right") -> GroundReaction:
    """The ground reaction a file holds for one foot, by the file's suffix (:data:`GROUND_REACTION_FORMATS`).

    Parameters
    ----------
    path : str or Path
        An ExternalLoads ``.xml`` or a ground-reaction ``.mot``/``.sto``.
    side : {"right", "left"}, optional
        The foot.

    Returns
    -------
    GroundReaction

    Raises
    ------
    ExoPinError
        A suffix the table does not have, or what the format's reader refuses.
    """
    return GROUND_REACTION_FORMATS.lookup(path).reader(path, side=side)
