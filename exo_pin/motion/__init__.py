"""Joint motions: the trajectory type, its files, limits, and every built-in motion.

* :mod:`.trajectory` — :class:`~exo_pin.motion.trajectory.Trajectory` and its interpolation;
* :mod:`.files` — CSV reading (one smoothing spline per joint, :mod:`.smoothing`) and writing;
* :mod:`.formats` — the trajectory files by suffix (``.csv``, ``.mot``, ``.sto``, ``.c3d``): what each is, its reader;
* :mod:`.gaitlab` — gait-lab files (OpenSim ``.mot``/``.sto``, C3D angle points) as trajectories, by
  :mod:`.labreaders` from :mod:`.labfiles` (Storage files as tables; the ``.mot`` writer), :mod:`.c3dfiles` (C3D
  points as tables), :mod:`.mappings` (which column is which joint) and :mod:`.gaps` (missing samples refused,
  filled or trimmed);
* :mod:`.texttables` — the numbers of a CSV's or Storage file's rows, read in bounded time and memory;
* :mod:`.limits` — the range of motion: how far a motion leaves it, clipping, the refuse/clip/warn policy;
* :mod:`.movements` — Fig 10's range-of-motion movements and the random family;
* :mod:`.walking` — normative walking from real gait data;
* :mod:`.spec` — the short texts the command line names a motion by (``paper:MODE:SPEED``, ...).
"""
