"""One foot's ground reaction from a C3D file's force platforms, computed by ``ezc3d`` (beyond the paper: the stance leg).

* **Platforms.** ``ezc3d.c3d(path, extract_forceplat_data=True)`` computes each platform's force, centre of
  pressure and free moment in the laboratory frame from ``FORCE_PLATFORM`` (``TYPE``, ``CORNERS``, ``ORIGIN``,
  ``CHANNEL``, ``CAL_MATRIX``) and the analog channels; that is what is read, no calibration is redone. Types 1-4
  are read (ezc3d computes no other); a type 4 needs its ``CAL_MATRIX``; ezc3d applies none to a type 3, so a
  type 3 with a ``CAL_MATRIX`` other than the identity is refused. Positions are in ``POINT:UNITS`` (mm, cm, m),
  forces in N, moments in N times that unit (ezc3d's assumption: the channels' ``ANALOG:UNITS``, where given,
  must agree); the result is in m, N and N m.
* **Sign.** A platform measures what the foot applies to it; the foot's reaction is its opposite. The sign is
  taken under which a platform's loaded vertical force points up (a file that stores the reaction reads as is).
* **Axes.** The lab's Z is up (ezc3d's assumption and most labs'); OpenSim's axes are X_os = X_lab,
  Y_os = Z_lab, Z_os = -Y_lab. A platform whose loaded force (over 20 N) is not mostly along the lab's Z (the
  median of \\|Fz\\| / \\|F\\| under :data:`VERTICAL_MIN`) is refused, saying so.
* **Contacts and feet.** A platform is loaded where its vertical reaction exceeds :data:`LOADED_N`; each run of
  loaded samples (a contact; runs under :data:`MIN_CONTACT_S` are noise and dropped) goes to one foot:
  ``markers``: the foot whose markers (:data:`FOOT_MARKERS`, any case, a ``Name:`` prefix aside) lie nearest the
  centre of pressure over the contact (the median 3-D distance to the heel-toe segment, or to the markers there
  are); refused where the nearest is over :data:`MAX_FOOT_DISTANCE_M` away or where each foot is nearest for
  over a quarter of the contact (two feet on one platform cannot be told apart). ``events``: the foot whose
  stance (``EVENT`` ``Foot Strike`` to the next ``Foot Off``, context ``Right``/``Left``) covers most of the
  contact, at least half; refused where both cover 90 %. ``auto`` takes the markers where each foot has one,
  else the events; neither: refused, naming what is missing.
* **A foot on two platforms** at once: forces summed, moments about the lab origin summed, the centre of
  pressure recomputed on the floor (the mean height of the loaded platforms' centres of pressure) and the free
  moment about it. Out of contact the force and free moment are 0 and the point is the nearest contact's.
* **Times** are the analog samples': ``first / POINT:RATE + i / analog rate``, ``first`` the header's first
  frame as :mod:`exo_pin.motion.c3dfiles` counts it (:func:`exo_pin.stance.moments.trial_moments` interpolates).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError, TrajectoryFileError
from ..util.reading import MiB, regular_file, shown
from .c3dfiles import C3D_MAX_BYTES, EZC3D_BYTES_PER_BYTE, _check_frames, c3d_layout
from .gaps import _runs
from .labreaders import check_side
from .reaction import GroundReaction

__all__ = ["read_c3d_platforms", "open_c3d", "c3d_markers", "FOOT_MARKERS", "ASSIGN_MODES", "LOADED_N", "MIN_CONTACT_S",
           "VERTICAL_MIN", "MAX_FOOT_DISTANCE_M", "LAB_TO_OPENSIM"]

FOOT_MARKERS = {"right": ("RHEE", "RTOE", "RANK"), "left": ("LHEE", "LTOE", "LANK")}
"""Per foot, Plug-in Gait's heel, toe and ankle markers (matched in any case)."""
ASSIGN_MODES = ("auto", "markers", "events")
LOADED_N = 20.0
"""A platform carries a foot where its vertical force exceeds this, N (the stance threshold)."""
MIN_CONTACT_S = 0.02
"""A loaded run shorter than this is a spike of the platform's noise, not a contact, s."""
VERTICAL_MIN = 0.7
"""The least median \\|Fz\\| / \\|F\\| of a platform's loaded samples for the lab's Z to be its vertical
(a walking foot's reaction leans some 15 deg at most: 0.97)."""
MAX_FOOT_DISTANCE_M = 0.3
"""The farthest a contact's centre of pressure may lie from the foot it is given to, m."""
LAB_TO_OPENSIM = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
"""The lab's axes (Z up) into OpenSim's (X forward, Y up, Z right): ``LAB_TO_OPENSIM @ v``."""
_LENGTHS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
_CHANNELS = {1: 6, 2: 6, 3: 8, 4: 6}
_SIDE_BODY = {"right": "calcn_r", "left": "calcn_l"}


def _refuse(where: str, message: str, **kw) -> TrajectoryFileError:
    return TrajectoryFileError(f"{where}: {message}", option=kw.pop("option", "--grf"), file=where, **kw)


def open_c3d(path: str | Path, option: str = "--grf", forceplat: bool = False):
    """A C3D file opened by ``ezc3d`` after :func:`exo_pin.motion.c3dfiles.c3d_table`'s checks (a regular file under
    the cap, its reading fits the memory, frame counts that agree with its data).

    Parameters
    ----------
    path : str or Path
        The file.
    option : str, optional
        Who named it, for the messages.
    forceplat : bool, optional
        Have ``ezc3d`` compute the force platforms (``extract_forceplat_data``); what it cannot compute is raised.

    Returns
    -------
    ezc3d.c3d

    Raises
    ------
    TrajectoryFileError
        No such file, not a regular file, over :data:`~exo_pin.motion.c3dfiles.C3D_MAX_BYTES`, frame counts that
        disagree or a truncated file, or one ``ezc3d`` cannot read (``forceplat=False``).
    RuntimeError, ValueError, IndexError
        ``ezc3d`` could not compute the platforms (``forceplat=True``).
    ResourceError
        Reading it would take more memory than the machine has to spare.
    """
    import ezc3d

    from ..util.budget import check_memory

    where = str(path)
    if not os.path.lexists(path):
        raise _refuse(where, "cannot read: no such file", option=option)
    try:
        regular_file(path, option, C3D_MAX_BYTES)
    except ValueError as exc:
        raise TrajectoryFileError(str(exc), file=where, option=option) from None
    size = Path(path).stat().st_size
    check_memory(size * EZC3D_BYTES_PER_BYTE, f"{option} {where} ({size / MiB:.0f} MiB of C3D, read whole by ezc3d)")
    said = _check_frames(c3d_layout(path), where)
    if forceplat:
        c3d = ezc3d.c3d(str(path), extract_forceplat_data=True)
    else:
        try:
            c3d = ezc3d.c3d(str(path))
        except (RuntimeError, ValueError, OSError, IndexError, MemoryError) as exc:
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise _refuse(where, f"not a C3D file ezc3d can read ({shown(first, 80)})", option=option) from None
    n = np.shape(c3d["data"]["points"])[2] if np.ndim(c3d["data"]["points"]) == 3 else 0
    if said is not None and n != said:
        raise _refuse(where, f"truncated: it says {said} frames, ezc3d read {n}", option=option)
    return c3d


def _values(params, group: str, name: str) -> list:
    value = params[group][name]["value"] if group in params and name in params[group] else []
    return list(np.ravel(value, order="F")) if isinstance(value, np.ndarray) else list(value)


def _point_scale(c3d, where: str, option: str = "--grf") -> float:
    """Metres per unit of the points (``POINT:UNITS`` mm, cm or m; absent: m, as ``ezc3d`` assumes)."""
    units = [str(u).strip().lower() for u in _values(c3d["parameters"], "POINT", "UNITS")]
    unit = units[0] if units else "m"
    if unit not in _LENGTHS:
        raise _refuse(where, f"POINT:UNITS is {shown(unit)}; expected mm, cm or m", option=option, column="POINT:UNITS")
    return _LENGTHS[unit]


def _point_rate(c3d, where: str, option: str) -> float:
    rate = _values(c3d["parameters"], "POINT", "RATE")
    rate = float(rate[0]) if rate else float(c3d["header"]["points"]["frame_rate"])
    if not (math.isfinite(rate) and rate > 0):
        raise _refuse(where, f"POINT:RATE is {rate!r}, not a positive rate", option=option, column="POINT:RATE")
    return rate


def _point_times(c3d, where: str, option: str = "--grf") -> tuple[NDArray, NDArray]:
    """The point frames' times, s, and frame numbers (from 1), as :func:`~exo_pin.motion.c3dfiles.c3d_table` has them."""
    rate = _point_rate(c3d, where, option)
    n = np.shape(c3d["data"]["points"])[2] if np.ndim(c3d["data"]["points"]) == 3 else 0
    first = int(c3d["header"]["points"]["first_frame"])
    return (first + np.arange(n)) / rate, first + 1 + np.arange(n)


def c3d_markers(c3d, where: str, names, option: str = "--grf") -> dict[str, NDArray]:
    """The markers among ``names`` that the file holds, each (n, 3) in the file's units, NaN where invalid.

    Parameters
    ----------
    c3d : ezc3d.c3d
        The file, opened.
    where : str
        The file, for the message.
    names : iterable of str
        The labels wanted, upper case; a file's label matches in any case, its ``Name:`` prefix aside.
    option : str, optional
        Who named it.

    Returns
    -------
    dict
        Label (as asked) to samples. A sample is invalid where ``ezc3d`` reads NaN, the residual is negative, or
        all three coordinates are exactly 0 (a gap some software writes as the origin).

    Raises
    ------
    TrajectoryFileError
        One label for two subjects (``A:LASI`` and ``B:LASI``).
    """
    labels = [str(x).strip() for x in _values(c3d["parameters"], "POINT", "LABELS")]
    points = np.asarray(c3d["data"]["points"], dtype=float)
    residuals = c3d["data"].get("meta_points", {}).get("residuals")
    residuals = np.asarray(residuals) if residuals is not None and np.ndim(residuals) == 3 else None
    found: dict[str, NDArray] = {}
    for k, label in enumerate(labels[:points.shape[1] if points.ndim == 3 else 0]):
        base = label.rpartition(":")[2].upper()
        if base not in names:
            continue
        if base in found:
            raise _refuse(where, f"two points are {base} ({shown(label)} and another): keep one subject's markers",
                          option=option, column=base)
        xyz = points[:3, k, :].T.copy()
        bad = ~np.isfinite(xyz).all(axis=1) | np.all(xyz == 0.0, axis=1)
        if residuals is not None:
            bad |= residuals[0, k, :] < 0
        xyz[bad] = np.nan
        found[base] = xyz
    return found


def _stances(c3d) -> dict[str, list[tuple[float, float]]] | None:
    """Per foot, (start, end) times of its stances from the ``EVENT`` group, ``Foot Strike`` to the next ``Foot Off``
    of its context (open at an end: from -inf, to inf); None where the file has no such event."""
    params = c3d["parameters"]
    labels = [str(x).strip().lower() for x in _values(params, "EVENT", "LABELS")]
    contexts = [str(x).strip().lower() for x in _values(params, "EVENT", "CONTEXTS")]
    times = np.asarray(params["EVENT"]["TIMES"]["value"], float) if labels and "TIMES" in params["EVENT"] else None
    if times is None or times.ndim != 2 or times.shape[0] != 2:
        return None
    events = sorted((60.0 * times[0, i] + times[1, i], contexts[i], labels[i])
                    for i in range(min(len(labels), len(contexts), times.shape[1]))
                    if labels[i] in ("foot strike", "foot off") and contexts[i] in ("right", "left"))
    if not events:
        return None
    out: dict[str, list[tuple[float, float]]] = {"right": [], "left": []}
    for side, stances in out.items():
        start, first = None, True
        for time, context, label in events:
            if context != side:
                continue
            if label == "foot strike":
                start = time if start is None else start
            elif start is not None or first:  # a Foot Off before any strike: a stance from the start
                stances.append((-math.inf if start is None else start, time))
                start = None
            first = False
        if start is not None:
            stances.append((start, math.inf))
    return out


def _check_platforms(c3d, where: str) -> int:
    """The platforms' count, their parameters checked (module docstring); refused one line naming what is wrong."""
    params = c3d["parameters"]
    used = _values(params, "FORCE_PLATFORM", "USED")
    count = int(used[0]) if used else 0
    if count <= 0:  # ezc3d makes an absent group one of USED 0
        raise _refuse(where, "no force platforms (no FORCE_PLATFORM group, or its USED is 0)", column="FORCE_PLATFORM:USED")
    _point_scale(c3d, where)
    types = [int(x) for x in _values(params, "FORCE_PLATFORM", "TYPE")]
    if len(types) < count:
        raise _refuse(where, f"FORCE_PLATFORM:TYPE gives {len(types)} types for {count} platforms")
    n_analog = int(np.shape(c3d["data"]["analogs"])[1]) if np.ndim(c3d["data"]["analogs"]) == 3 else 0
    channel = params["FORCE_PLATFORM"].get("CHANNEL", {}).get("value", np.zeros((0, 0)))
    channel = np.asarray(channel, dtype=int).reshape(np.shape(channel)[0], -1) if np.size(channel) else np.zeros((0, 0))
    cal = params["FORCE_PLATFORM"].get("CAL_MATRIX", {}).get("value", [])
    cal = np.asarray(cal, dtype=float)
    for k, kind in enumerate(types[:count]):
        name = f"platform {k + 1}"
        if kind not in _CHANNELS:
            raise _refuse(where, f"{name} is of TYPE {kind}, which ezc3d cannot compute (it computes types 1-4)")
        need = _CHANNELS[kind]
        if channel.shape[0] < need or channel.shape[1] <= k:
            raise _refuse(where, f"{name}: its analog channels are missing (FORCE_PLATFORM:CHANNEL holds no {need} "
                                 f"channels for it)", column="FORCE_PLATFORM:CHANNEL")
        chans = channel[:need, k]
        if chans.min() < 1 or chans.max() > n_analog:
            bad = int(chans[(chans < 1) | (chans > n_analog)][0])
            raise _refuse(where, f"{name}: its analog channels are missing (FORCE_PLATFORM:CHANNEL names channel {bad}, "
                                 f"the file has {n_analog})", column="FORCE_PLATFORM:CHANNEL")
        mine = cal[:, :, k] if cal.ndim == 3 and cal.shape[2] > k else None
        if kind == 4 and (mine is None or mine.shape[0] < 6 or mine.shape[1] < 6 or not np.any(mine[:6, :6])):
            raise _refuse(where, f"{name} (TYPE 4) has no FORCE_PLATFORM:CAL_MATRIX: a platform without calibration, "
                                 "whose channels are not yet forces", column="FORCE_PLATFORM:CAL_MATRIX")
        if kind == 3 and mine is not None and np.any(mine) and not np.allclose(mine, np.eye(*mine.shape[:2])):
            raise _refuse(where, f"{name} (TYPE 3) has a CAL_MATRIX other than the identity, which ezc3d does not "
                                 "apply: its forces would be uncalibrated", column="FORCE_PLATFORM:CAL_MATRIX")
        _check_channel_units(c3d, where, name, kind, chans)
    return count


def _check_channel_units(c3d, where: str, name: str, kind: int, chans: NDArray) -> None:
    """The force channels in N and the moment channels in N times the points' unit, where ANALOG:UNITS says."""
    if kind == 4:
        return  # raw channels (V), made forces by CAL_MATRIX
    units = [str(u).strip() for u in _values(c3d["parameters"], "ANALOG", "UNITS")]
    point = (_values(c3d["parameters"], "POINT", "UNITS") or ["m"])[0].strip().lower()
    forces, moments = {1: (3, (5,)), 2: (3, (3, 4, 5)), 3: (8, ())}[kind]
    for j in range(len(chans)):
        unit = units[chans[j] - 1] if chans[j] - 1 < len(units) else ""
        want = "n" if j < forces else "n" + point if j in moments else None
        got = unit.lower().replace(" ", "").replace(".", "").replace("*", "").replace("·", "")
        if unit and want is not None and got != want:
            raise _refuse(where, f"{name}: analog channel {chans[j]} is in {shown(unit)}, ezc3d reads it in "
                                 f"{'N' if want == 'n' else 'N' + point} (the points are in {point})",
                          column="ANALOG:UNITS")


def _loads(c3d, where: str, count: int, t: NDArray) -> list[tuple[NDArray, NDArray, NDArray]]:
    """Each platform's reaction on the foot, lab axes and file units: force (n, 3), COP (n, 3), free moment (n,)."""
    out = []
    for k, p in enumerate(c3d["data"]["platform"][:count]):
        name = f"platform {k + 1}"
        if str(p["unit_force"]).strip() != "N":
            raise _refuse(where, f"{name}: forces in {shown(p['unit_force'])}; expected N")
        force = np.asarray(p["force"], float).T
        cop = np.asarray(p["center_of_pressure"], float).T
        free = np.asarray(p["Tz"], float).T[:, 2]
        size = np.linalg.norm(force, axis=1)
        bad = np.flatnonzero(~np.isfinite(force).all(axis=1))
        if bad.size:
            raise _refuse(where, f"{name}: its force at {t[bad[0]]:.4g} s is not a number (a gap in its analog data)")
        loaded = size > LOADED_N
        sign = 1.0
        if loaded.any():
            ratio = float(np.median(np.abs(force[loaded, 2]) / size[loaded]))
            if ratio < VERTICAL_MIN:
                axis = "XYZ"[int(np.argmax(np.abs(force[loaded]).mean(axis=0)))]
                raise _refuse(where, f"{name}'s loaded force is not along the lab's Z but mostly its {axis} (median "
                                     f"|Fz|/|F| {ratio:.2f}): exo_pin takes the lab's Z as up (X_os = X_lab, "
                                     f"Y_os = Z_lab, Z_os = -Y_lab)")
            sign = -1.0 if np.median(force[loaded, 2]) < 0 else 1.0
        out.append((sign * force, cop, sign * free))
    return out


def _contacts(loads, t: NDArray, where: str) -> list[tuple[int, int, int]]:
    """(platform, first, last sample) of each contact: a run over :data:`LOADED_N`, :data:`MIN_CONTACT_S` at least."""
    out = []
    for k, (force, cop, _) in enumerate(loads):
        for a, b in _runs(force[:, 2] > LOADED_N):
            if t[b] - t[a] < MIN_CONTACT_S:
                continue
            bad = np.flatnonzero(~np.isfinite(cop[a:b + 1]).all(axis=1))
            if bad.size:
                raise _refuse(where, f"platform {k + 1}: its centre of pressure at {t[a + bad[0]]:.4g} s is not a number")
            out.append((k, a, b))
    return out


def _foot_distance(cop: NDArray, marks: dict[str, NDArray], heel: str, toe: str) -> NDArray:
    """Per sample, the distance from the COP to the heel-toe segment, else to the nearest of the markers there are."""
    d = np.full(cop.shape[0], np.inf)
    for m in marks.values():
        d = np.fmin(d, np.linalg.norm(cop - m, axis=1))
    if heel in marks and toe in marks:
        a, b = marks[heel], marks[toe]
        ab = b - a
        u = np.clip(np.einsum("ij,ij->i", cop - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0.0, 1.0)
        seg = np.linalg.norm(cop - (a + u[:, None] * ab), axis=1)
        d = np.where(np.isfinite(seg), seg, d)
    return np.where(np.isfinite(d), d, np.inf)


def _by_markers(c3d, loads, contacts, t: NDArray, markers, scale: float, where: str) -> list[str]:
    """The foot of each contact: the nearest to its centre of pressure (module docstring)."""
    tp, _ = _point_times(c3d, where)
    rate = _point_rate(c3d, where, "--grf")
    step = float(t[1] - t[0]) if t.size > 1 else 1.0 / rate
    out = []
    for k, a, b in contacts:
        span = f"platform {k + 1} at {t[a]:.3f}-{t[b]:.3f} s"
        idx = np.arange(math.ceil((t[a] - tp[0]) * rate - 1e-9), math.floor((t[b] - tp[0]) * rate + 1e-9) + 1)
        idx = np.unique(np.clip(idx if idx.size else [round(((t[a] + t[b]) / 2 - tp[0]) * rate)], 0, tp.size - 1))
        cop = loads[k][1][np.clip(np.rint((tp[idx] - t[0]) / step).astype(int), a, b)]
        dist = {}
        for side, (heel, toe, ankle) in FOOT_MARKERS.items():
            marks = {n: markers[n][idx] for n in (heel, toe, ankle) if n in markers}
            dist[side] = _foot_distance(cop, marks, heel, toe) * scale
        med = {side: float(np.median(d)) for side, d in dist.items()}
        foot = min(med, key=med.get)
        if not math.isfinite(med[foot]):
            raise _refuse(where, f"{span}: neither foot's markers ({', '.join(sum(FOOT_MARKERS.values(), ()))}) are "
                                 "seen during the contact: which foot it is cannot be told")
        if med[foot] > MAX_FOOT_DISTANCE_M:
            raise _refuse(where, f"{span}: the centre of pressure is {med[foot]:.2f} m from the nearest foot's markers "
                                 f"(more than {MAX_FOOT_DISTANCE_M:g} m): the markers and the platforms disagree")
        seen = np.isfinite(dist["right"]) & np.isfinite(dist["left"])
        share = float(np.mean(dist["right"][seen] < dist["left"][seen])) if seen.any() else 1.0
        if min(share, 1.0 - share) > 0.25:
            raise _refuse(where, f"{span}: the centre of pressure is nearest the right foot for {share:.0%} of the "
                                 f"contact and the left for {1 - share:.0%}: two feet on one platform cannot be told "
                                 "apart")
        out.append(foot)
    return out


def _by_events(contacts, t: NDArray, stances, where: str) -> list[str]:
    """The foot of each contact: the one whose stances cover most of it (module docstring)."""
    out = []
    for k, a, b in contacts:
        span = f"platform {k + 1} at {t[a]:.3f}-{t[b]:.3f} s"
        length = max(t[b] - t[a], 1e-9)
        cover = {side: sum(max(0.0, min(t[b], e) - max(t[a], s)) for s, e in stances[side]) / length
                 for side in ("right", "left")}
        foot = max(cover, key=cover.get)
        if cover[foot] < 0.5:
            raise _refuse(where, f"{span}: the events put neither foot in stance for half of the contact (right "
                                 f"{cover['right']:.0%}, left {cover['left']:.0%})")
        if min(cover.values()) >= 0.9:
            raise _refuse(where, f"{span}: the events put both feet in stance through the contact: which foot it is "
                                 "cannot be told")
        out.append(foot)
    return out


def _assign(c3d, loads, contacts, t: NDArray, assign: str, scale: float, where: str) -> tuple[list[str], str]:
    """Each contact's foot and how it was told: by the markers or by the events (``assign``)."""
    markers = c3d_markers(c3d, where, set(sum(FOOT_MARKERS.values(), ())))
    lacking = [s for s in FOOT_MARKERS if not any(n in markers for n in FOOT_MARKERS[s])]
    no_markers = " and ".join(f"no {'/'.join(FOOT_MARKERS[s])} marker for the {s} foot" for s in lacking)
    if assign == "markers" or (assign == "auto" and not lacking):
        if lacking:
            raise _refuse(where, f"{no_markers}: cannot tell which foot is on which platform by the markers")
        return _by_markers(c3d, loads, contacts, t, markers, scale, where), "markers"
    stances = _stances(c3d)
    if stances is None:
        no_events = "no Foot Strike/Foot Off events of context Right or Left (EVENT group)"
        what = no_events if assign == "events" else f"{no_markers} and {no_events}"
        raise _refuse(where, f"{what}: cannot tell which foot is on which platform")
    return _by_events(contacts, t, stances, where), "events"


def _combine(loads, masks: list[NDArray]) -> tuple[NDArray, NDArray, NDArray]:
    """One foot's force, COP and free moment (lab axes) from the platforms under it (module docstring)."""
    n = masks[0].size
    force, moment = np.zeros((n, 3)), np.zeros((n, 3))
    height, count = np.zeros(n), np.zeros(n)
    for (f, c, tz), m in zip(loads, masks):
        f, c, tz = (np.where(m[:, None] if x.ndim == 2 else m, x, 0.0) for x in (f, c, tz))
        force += f
        moment += np.cross(c, f)
        moment[:, 2] += tz
        height += np.where(m, c[:, 2], 0.0)
        count += m
    on = count > 0
    point, free = np.zeros((n, 3)), np.zeros(n)
    h = height[on] / count[on]
    fx, fy, fz = force[on].T
    point[on] = np.column_stack([(h * fx - moment[on, 1]) / fz, (moment[on, 0] + h * fy) / fz, h])
    free[on] = moment[on, 2] - (point[on, 0] * fy - point[on, 1] * fx)
    if on.any():
        last = np.maximum.accumulate(np.where(on, np.arange(n), -1))
        last[last < 0] = int(np.flatnonzero(on)[0])
        point = point[last]
    return force, point, free


def read_c3d_platforms(path: str | Path, side: str = "right", *, assign: str = "auto") -> GroundReaction:
    """One foot's ground reaction from a C3D file's force platforms (module docstring), in OpenSim's axes, SI.

    Parameters
    ----------
    path : str or Path
        The C3D file.
    side : {"right", "left"}, optional
        The foot.
    assign : {"auto", "markers", "events"}, optional
        How each contact is given to a foot: the foot markers, the gait events, or the markers where both feet
        have some and the events otherwise.

    Returns
    -------
    GroundReaction
        At the analog samples; ``body`` ``calcn_r`` or ``calcn_l``.

    Raises
    ------
    TrajectoryFileError
        What :func:`open_c3d` refuses; no ``FORCE_PLATFORM`` group or no platform; a type ezc3d cannot compute;
        a type 4 without ``CAL_MATRIX``; missing analog channels; units ezc3d would misread; a loaded force not
        along the lab's Z; a contact no foot can be told for (no markers and no events, markers far from the
        centre of pressure or two feet on one platform, events that cover both feet or neither).
    ExoPinError
        A ``side`` or ``assign`` not among the choices.
    """
    side = check_side(side, "--side")
    if assign not in ASSIGN_MODES:
        raise ExoPinError(f"assign: expected one of {', '.join(ASSIGN_MODES)}, got {shown(assign)}", option="assign")
    where = str(path)
    try:
        c3d = open_c3d(path, "--grf", forceplat=True)
    except (RuntimeError, ValueError, IndexError, OSError) as exc:
        if isinstance(exc, ExoPinError):
            raise
        _check_platforms(open_c3d(path, "--grf"), where)  # says which platform and why, where it can
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise _refuse(where, f"ezc3d cannot compute its force platforms ({shown(first, 80)})") from None
    count = _check_platforms(c3d, where)
    scale = _point_scale(c3d, where)  # ezc3d's unit_position
    n = np.shape(c3d["data"]["platform"][0]["force"])[1]
    t0 = int(c3d["header"]["points"]["first_frame"]) / _point_rate(c3d, where, "--grf")
    t = t0 + np.arange(n) / float(c3d["header"]["analogs"]["frame_rate"])
    loads = _loads(c3d, where, count, t)
    contacts = _contacts(loads, t, where)
    feet, how = _assign(c3d, loads, contacts, t, assign, scale, where) if contacts else ([], "no contact")
    masks = [np.zeros(n, dtype=bool) for _ in loads]
    for (k, a, b), foot in zip(contacts, feet):
        if foot == side:
            masks[k][a:b + 1] = True
    force, point, free = _combine(loads, masks)
    used = sorted({k + 1 for (k, _, _), foot in zip(contacts, feet) if foot == side})
    L = LAB_TO_OPENSIM
    torque = np.column_stack([np.zeros(n), free, np.zeros(n)]) * scale  # the lab's Z is OpenSim's Y
    source = (f"{where} (C3D force platform{'s' if len(used) != 1 else ''} {', '.join(map(str, used)) or 'none'} "
              f"under the {side} foot, by the {how})")
    return GroundReaction(t, force @ L.T, point @ L.T * scale, torque, _SIDE_BODY[side], source)
