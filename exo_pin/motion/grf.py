"""A gait trial's ground reaction on one foot, read from OpenSim's files (beyond the paper: the stance leg).

* An **ExternalLoads** ``.xml`` (what OpenSim's Inverse Dynamics tool takes): each ``ExternalForce`` names
  the body it acts on (``applied_to_body``: ``calcn_r``, ``calcn_l``), the frames its force and point are
  expressed in, the column prefixes of its force, point and torque (``force_identifier`` ``ground_force_v``
  gives ``ground_force_vx``, ``_vy``, ``_vz``) and the Storage file that holds them (``datafile``, or each
  force's ``data_source_name``), a path relative to the ``.xml``.
* A ground-reaction **Storage** ``.mot``/``.sto`` alone, with OpenSim's example column names: the first
  platform's ``ground_force_v*``, ``ground_force_p*``, ``ground_torque_*`` for the right foot and the
  ``1_``-prefixed set for the left (the pairing of OpenSim's gait10dof18musc and Hamner examples).
* A **C3D** file's force platforms, computed by ``ezc3d`` and given to the feet
  (:func:`exo_pin.motion.platforms.read_c3d_platforms`).

The result is :class:`GroundReaction` in the laboratory's ground frame, OpenSim's axes (X forward, Y up,
Z right), SI units: force (N), its point of application, the centre of pressure (m), and the free moment
(N m); the type is :mod:`exo_pin.motion.reaction`'s, re-exported here. Only forces and points expressed in
``ground`` are read (the examples' and the common case); another
frame is refused by name. Rotating into the leg's frame (x forward, y left, z up) is the caller's, with the
pelvis's motion. :data:`GROUND_REACTION_FORMATS` is their suffix table (:mod:`exo_pin.motion.formats`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import TrajectoryFileError
from ..util.reading import read_bytes
from .formats import FileFormat, FormatTable
from .labfiles import storage_table
from .labreaders import check_side
from .platforms import read_c3d_platforms
from .reaction import OPENSIM_TO_LEG, GroundReaction

__all__ = ["GroundReaction", "read_external_loads", "read_grf_storage", "GROUND_REACTION_FORMATS", "read_ground_reaction",
           "EXTERNAL_LOADS_MAX_BYTES", "SIDES", "OPENSIM_TO_LEG", "read_c3d_platforms"]

EXTERNAL_LOADS_MAX_BYTES = 1 << 20
"""The largest ExternalLoads ``.xml`` read: OpenSim's are a few kB."""
SIDES = {"right": ("_r", ""), "left": ("_l", "1_")}
"""Per foot: the suffix of OpenSim's foot bodies (``calcn_r``) and the prefix of its example columns."""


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
    FileFormat(".c3d", "a C3D file's force platforms (computed by ezc3d), each contact given to a foot",
               read_c3d_platforms, True),
))
"""The ground-reaction files read, by suffix. An insole CSV is not one of them: it holds the reaction in the sole's
frame, not the ground's (:mod:`exo_pin.motion.insole`)."""


def read_ground_reaction(path: str | Path, side: str = "right") -> GroundReaction:
    """The ground reaction a file holds for one foot, by the file's suffix (:data:`GROUND_REACTION_FORMATS`).

    Parameters
    ----------
    path : str or Path
        An ExternalLoads ``.xml``, a ground-reaction ``.mot``/``.sto`` or a C3D with force platforms.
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
