"""Gait-lab files in: OpenSim Storage (``.mot``, ``.sto``) and C3D model-output angles as the leg's trajectory.

:func:`read_storage`, :func:`read_c3d` (both in :mod:`exo_pin.motion.labreaders`, re-exported here) and
:func:`read_gaitlab` (either, by the file's extension, as :data:`exo_pin.motion.formats.TRAJECTORY_FORMATS` says)
turn what a gait lab hands over into a :class:`~exo_pin.motion.trajectory.Trajectory` of the leg
(``docs/conventions.md``, joints), named after the file's stem, in three steps:

1. the file as a table of columns (:mod:`exo_pin.motion.labfiles`: OpenSim Storage as OpenSim's
   tools write it, ``inDegrees`` or what OpenSim assumes without it; C3D points by ``ezc3d``,
   :mod:`exo_pin.motion.c3dfiles`);
2. which column is which joint (:mod:`exo_pin.motion.mappings`): a user mapping, or the model
   found from the columns (gait2392/2354, Rajagopal 2015, gait10dof18musc, exo_pin's own names),
   or Plug-in Gait's angle points for a C3D (with or without a suffix, one set at a time);
   ``side="left"`` reads the left leg's columns with the right ones' signs (the models mirror the
   left leg's axes). Where the columns cannot tell the knee's sign (gait2392's columns are
   Rajagopal's without ``knee_angle_r_beta``), the data does (:func:`~exo_pin.motion.mappings.knee_sign`);
   a Rajagopal file whose knee reads hyperextended beyond 10 deg in most samples is refused as a
   wrong guess (give a mapping). Joints the file does not have (``knee_rotation`` in OpenSim's
   models, ``ankle_inversion`` in the planar one and in Plug-in Gait's) are held at zero, and the
   pelvis's and other bodies' columns and the other leg's are ignored: said once, in
   :meth:`GaitLabSource.describe`;
3. the trajectory, as for a positions-only CSV (:mod:`exo_pin.motion.files`): angles in radians
   (a file read as radians whose mapped angles pass 2 pi is refused: it is in degrees), at least
   six samples and 0.1 s, increasing times, angles within 10 deg of the range of motion (unless
   ``limits_margin_rad`` is None), and positions, velocities and accelerations from one quintic
   spline per joint, checked against the samples' finite differences and refused where the curve departs
   from a sample by over :data:`~exo_pin.motion.files.MAX_DEPARTURE_DEG` (samples no smooth curve follows).

**Gaps.** A sample missing from a used column (a C3D point flagged invalid, residual < 0, or a
``nan`` cell in a Storage file) is refused by default (``gaps="refuse"``), filled (``"fill"``) or
cut away with the recording's ends (``"trim"``): :mod:`exo_pin.motion.gaps`.

The result is a :class:`RecordedTrajectory`: a trajectory with its ``source``. The way back out is
:func:`exo_pin.motion.labfiles.write_mot` (re-exported here), whose files read back through the
``exo_pin`` mapping.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from numpy.typing import ArrayLike

from ..errors import ExoPinError
from .formats import GAITLAB_SUFFIXES, TRAJECTORY_FORMATS
from .gaps import GAP_MODES, MAX_GAP_S
from .labfiles import write_mot
from .labreaders import SIDES, GaitLabSource, RecordedTrajectory, read_c3d, read_storage
from .limits import LIMIT_MARGIN_RAD
from .mappings import MODELS, PLUG_IN_GAIT, Channel, detect_model, load_mapping

__all__ = ["read_gaitlab", "read_storage", "read_c3d", "GaitLabSource", "RecordedTrajectory", "SIDES", "GAP_MODES",
           "MAX_GAP_S", "write_mot", "load_mapping", "detect_model", "Channel", "MODELS", "PLUG_IN_GAIT",
           "GAITLAB_SUFFIXES"]


def read_gaitlab(path: str | Path, side: str = "right", mapping: str | Path | Mapping | None = None,
                 gaps: str = "refuse", limits: tuple[ArrayLike, ArrayLike] | None = None,
                 limits_margin_rad: float | None = LIMIT_MARGIN_RAD, progress: bool = True,
                 what: str = "mapping", option: str = "path", lowpass_hz: float | None = None) -> RecordedTrajectory:
    """:func:`read_c3d` for a ``.c3d`` file, :func:`read_storage` for a ``.mot`` or ``.sto``: the reader
    :data:`~exo_pin.motion.formats.TRAJECTORY_FORMATS` gives the file's suffix.

    Parameters
    ----------
    path : str or Path
        The file (its extension, any case, chooses the reader).
    side, mapping, gaps, limits, limits_margin_rad, progress, what, option, lowpass_hz
        As :func:`read_storage`.

    Returns
    -------
    RecordedTrajectory

    Raises
    ------
    ExoPinError
        Another extension, or what the reader raises.

    Examples
    --------
    A knee bending 20 deg, written as OpenSim writes a motion (the exo's joint names, degrees) and read back:

    >>> import math, tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from exo_pin.motion.gaitlab import read_gaitlab, write_mot
    >>> t = np.linspace(0.0, 1.0, 101)
    >>> q = np.zeros((t.size, 7))
    >>> q[:, 3] = math.radians(20.0) * np.sin(math.pi * t) ** 2      # knee_flexion
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     tr = read_gaitlab(write_mot(t, q, Path(folder) / "bend.MOT"))
    >>> tr.name, tr.q.shape, round(math.degrees(tr.q[:, 3].max()), 3)
    ('bend', (101, 7), 20.0)
    >>> print(tr.source.describe())
    trajectory bend.MOT: exo_pin's own joints (write_mot) (inDegrees=yes): 7 joints by name
    >>> read_gaitlab("bend.csv")
    Traceback (most recent call last):
    ...
    exo_pin.errors.ExoPinError: bend.csv: not a gait-lab file (.mot, .sto, .c3d)
    """
    row = TRAJECTORY_FORMATS.find(path)
    if row is None or not row.gaitlab:
        raise ExoPinError(f"{path}: not a gait-lab file ({', '.join(GAITLAB_SUFFIXES)})", file=path)
    return row.reader(path, side=side, mapping=mapping, gaps=gaps, limits=limits, limits_margin_rad=limits_margin_rad,
                      progress=progress, what=what, option=option, lowpass_hz=lowpass_hz)
