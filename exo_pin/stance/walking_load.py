"""A normative stance load for the built-in walking references (beyond the paper): the right foot's ground reaction
and the pelvis's motion that carry a ``walking:CLASS`` reference as a lab trial's load is carried.

:func:`walking_stance` turns a walking reference (:func:`exo_pin.motion.walking.walking_motion`: right heel strike at
t = 0, stride period :func:`exo_pin.motion.walking.walking_period`) and a body mass into a
:class:`exo_pin.stance.load.StanceLoad`. What it is made of, and where each part comes from:

* **Ground reaction over stance** (``exo_pin/data/gait/stance_normative.csv``, :func:`stance_curves`): the right
  foot's force over body weight (vertical double hump, fore-aft braking then propulsion, medio-lateral), its centre
  of pressure along the sole (heel 0 to toe 1) and across it, and the vertical free moment, at 0-100 % of stance.
  Derived once (``benchmarks/build_stance_normative.py``) from OpenSim's example walk, opensim-models
  gait10dof18musc subject01 (72.6 kg; cited as its README asks: the data folder's README).
* **Stance fraction** (:func:`stance_fraction`): :data:`STANCE_FRACTION` of the cycle, 62 % at the slow class and
  59 % at the fast one, linear in the Froude-scaled speed between (and beyond) them: stance is about 60 % of the
  cycle at free speed, longer when slower, shorter when faster (Perry J., Burnfield J.M. (2010) *Gait Analysis:
  Normal and Pathological Function*, 2nd ed., SLACK, ch. 1-2). The trial's own right stance is 64 % of its 1.24 s
  stride. The curves are stretched onto that stance: times scale with the stride, forces with the mass.
* **Both feet** (:meth:`NormativeStance.foot_force`): the left foot's reaction is the right's half a cycle later,
  medio-lateral mirrored. The vertical curve is scaled so both feet's vertical impulse over a stride is m g T, and
  the fore-aft curve has its stance mean removed in proportion to the vertical one (the force's line tilted, no
  step at heel strike or toe-off) so the horizontal impulse over a stride is zero: the motion is periodic.
* **Pelvis** (:meth:`NormativeStance.pelvis`): Newton on the whole body, (F_right + F_left)/m + g is the centre of
  mass's acceleration, taken as the stance hip centre's (an approximation: the hip rides with the trunk, whose
  relative motion is a few cm). The force is linear between the curves' samples, so the acceleration is
  piecewise linear in time and its exact integrals are the periodic velocity (mean forward speed = stride length /
  T, the class's speed scaled to the leg's Froude number: :func:`walking_speed`; mean lateral and vertical 0) and
  position. Its orientation is Schwartz et al. 2008's normative pelvis (``schwartz2008_kinetics.csv``, classes
  ``Slow`` and ``Fast`` for the two speed classes, linear in the speed fraction between and beyond them;
  :func:`pelvis_angle_coefficients`), a Fourier series over the cycle, so the angular velocity and acceleration are
  exact. Plug-in Gait's angles of the ipsilateral (right) side map onto the leg's base frame as
  R = Ry(tilt) Rx(-obliquity) Rz(rotation), intrinsic: anterior tilt pitches the pelvis nose-down about +y (the
  thigh's angle in the world is hip flexion less tilt), obliquity positive lifts the right side, rotation positive
  brings the right side forward (the order is Plug-in Gait's tilt, obliquity, rotation; at these few degrees any
  order agrees to second order). Without it the upright pelvis leaves the thigh 11-14 deg too far forward.
* **The point** (:func:`walking_stance`): the COP on the reference's own foot: the sole frame (``heel``, x heel to
  toe) of the leg's forward kinematics at the reference's joint angles, on the pelvis at that sample, at the
  normative fraction of the foot's length (``heel`` to ``toe``) along it and across it, on the sole. The mean hip
  height is set so the COP's mean height over stance is 0 (the ground). Outside stance the force is zero.

Gravity is ``-G z`` with the leg's ``G`` (9.81 m/s^2); the world is REP-103 (x forward, y left, z up).
"""

from __future__ import annotations

import csv
import functools
import math
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PPoly
from scipy.spatial.transform import Rotation

from ..errors import ExoPinError
from ..motion.pelvis import PelvisMotion
from ..motion.walking import EVALUATION_CLASSES, NOMINAL_LEG_M, SPEED_CLASSES, speed_fraction, walking_motion, walking_period
from ..util.arguments import real
from .load import StanceLoad

__all__ = ["STANCE_FRACTION", "CURVES", "MATCH_TOLERANCE_RAD", "G", "PELVIS_HARMONICS", "NormativeStance",
           "stance_curves", "stance_fraction", "walking_speed", "pelvis_angle_coefficients", "stance_model",
           "walking_stance"]

G = 9.81
"""Gravity, m/s^2 (the leg's models' and :mod:`exo_pin.motion.walking`'s)."""
STANCE_FRACTION = {"slow": 0.62, "fast": 0.59}
"""Stance as a fraction of the gait cycle at the two speed classes (Perry and Burnfield 2010, module docstring)."""
FILE = "stance_normative.csv"
CURVES = ("force_x_bw", "force_y_bw", "force_z_bw", "cop_along", "cop_across", "free_moment_z")
"""The CSV's columns after ``stance_pct`` (the data folder's README)."""
MATCH_TOLERANCE_RAD = math.radians(2.0)
"""How far a trajectory's joint angles may lie from the walking reference of its speed and leg (rounding, a file's
filtering), rad: a shift of 1 % of the cycle or another class lies beyond it."""

PELVIS_HARMONICS = 6
"""Harmonics of the pelvis angles' Fourier fit (least squares on the table's 50 distinct samples)."""
PELVIS_SIGNS = {"X": 1.0, "Y": -1.0, "Z": 1.0}
"""Plug-in Gait's pelvis angle -> the angle about the leg's y, x, z (module docstring)."""

Vector = NDArray[np.float64]
_EY, _EX, _EZ = np.eye(3)[1], np.eye(3)[0], np.eye(3)[2]


def _table_path(name: str = FILE) -> Path:
    return Path(str(resources.files("exo_pin") / "data" / "gait" / name))


@functools.lru_cache(maxsize=1)
def stance_curves() -> dict[str, Vector]:
    """The shipped normative stance (module docstring): ``stance_pct`` (101,) and each of :data:`CURVES`.

    Returns
    -------
    dict of str to ndarray
        Cached: not to be modified. Forces over body weight; the COP over the foot's length; the free moment over
        body weight times the foot's length.

    Raises
    ------
    ExoPinError
        A damaged file (missing columns, not numbers, stance not 0 to 100 %).
    """
    path = _table_path()
    rows = [line for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")]
    if rows[0].split(",") != ["stance_pct", *CURVES]:
        raise ExoPinError(f"{path}: expected the columns stance_pct, {', '.join(CURVES)}", file=path)
    try:
        data = np.array([[float(x) for x in r.split(",")] for r in rows[1:]], dtype=np.float64).reshape(-1, 7)
    except ValueError:
        raise ExoPinError(f"{path}: a row that is not seven numbers", file=path) from None
    pct = data[:, 0]
    if pct[0] != 0.0 or pct[-1] != 100.0 or np.any(np.diff(pct) <= 0) or not np.all(np.isfinite(data)):
        raise ExoPinError(f"{path}: stance_pct must rise from 0 to 100 and every cell be finite", file=path)
    return {"stance_pct": pct, **{c: data[:, j + 1] for j, c in enumerate(CURVES)}}


def walking_speed(speed: str | float, leg_m: float = NOMINAL_LEG_M) -> float:
    """The walking speed of a class for a leg of ``leg_m`` metres, m/s: the class's speed at
    :data:`~exo_pin.motion.walking.NOMINAL_LEG_M` at the same Froude number (v / sqrt(g L)); a number is itself.

    Parameters
    ----------
    speed : str or float
        A class (``slow``, ``fast``, ``cgm23_spont``) or a speed, m/s.
    leg_m : float, optional
        m.

    Returns
    -------
    float
        m/s.

    Raises
    ------
    ExoPinError
        An unknown class or a speed that is not a positive number.
    """
    if isinstance(speed, str):
        classes = {**SPEED_CLASSES, **EVALUATION_CLASSES}
        if speed not in classes:
            raise ExoPinError(f"speed: expected a class ({', '.join(classes)}) or m/s, got {speed!r}", option="speed")
        return classes[speed][0] * math.sqrt(leg_m / NOMINAL_LEG_M)
    return real("speed", speed, 0.0, lo_open=True)


def stance_fraction(speed: str | float, leg_m: float = NOMINAL_LEG_M) -> float:
    """The right foot's stance as a fraction of the gait cycle (:data:`STANCE_FRACTION`, linear in the speed
    fraction of :func:`exo_pin.motion.walking.speed_fraction`).

    Parameters
    ----------
    speed : str or float
        A class or a speed, m/s.
    leg_m : float, optional
        m.

    Returns
    -------
    float

    Raises
    ------
    ExoPinError
        As :func:`walking_speed`.
    """
    alpha = speed_fraction(walking_speed(speed, leg_m), leg_m)
    return STANCE_FRACTION["slow"] + alpha * (STANCE_FRACTION["fast"] - STANCE_FRACTION["slow"])


@functools.lru_cache(maxsize=4)
def _pelvis_fit(speed_class: str) -> Vector:
    with open(_table_path("schwartz2008_kinetics.csv"), newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["speed_class"] == speed_class and float(r["cycle_pct"]) < 100.0]
    phase = np.array([float(r["cycle_pct"]) for r in rows]) / 100.0
    angles = np.radians([[PELVIS_SIGNS[a] * float(r[f"pelvis_angle_{a}_mean"]) for a in "XYZ"] for r in rows])
    k = 2 * math.pi * phase[:, None] * np.arange(1, PELVIS_HARMONICS + 1)
    basis = np.concatenate([np.ones((phase.size, 1)), np.cos(k), np.sin(k)], axis=1)
    return np.linalg.lstsq(basis, angles, rcond=None)[0].T


def pelvis_angle_coefficients(alpha: float) -> Vector:
    """The pelvis's tilt, obliquity and rotation over the cycle at speed fraction ``alpha`` (0 slow, 1 fast), as the
    angles about the leg's y, x and z (:data:`PELVIS_SIGNS`): Fourier coefficients a0, a_k, b_k, rad.

    Parameters
    ----------
    alpha : float
        :func:`exo_pin.motion.walking.speed_fraction`; Schwartz's ``Slow`` at 0 and ``Fast`` at 1, linear.

    Returns
    -------
    ndarray, shape (3, 2 PELVIS_HARMONICS + 1)
    """
    return (1.0 - alpha) * _pelvis_fit("Slow") + alpha * _pelvis_fit("Fast")


def _fourier(coef: Vector, t: Vector, period: float) -> tuple[Vector, Vector, Vector]:
    """Values, rates and second rates (n, 3) of Fourier series ``coef`` (3, 2H+1) over a cycle of ``period`` s."""
    H = (coef.shape[1] - 1) // 2
    wk = 2 * math.pi / period * np.arange(1, H + 1)
    c, s = np.cos(t[:, None] * wk), np.sin(t[:, None] * wk)
    a, b = coef[:, 1:H + 1], coef[:, H + 1:]
    return (coef[:, 0] + c @ a.T + s @ b.T, c @ (b * wk).T - s @ (a * wk).T,
            -(c @ (a * wk ** 2).T + s @ (b * wk ** 2).T))


def _orientation(coef: Vector, t: Vector, period: float) -> tuple[Vector, Vector, Vector]:
    """R = Ry(a) Rx(b) Rz(c) (intrinsic), its angular velocity and acceleration in world axes (exact)."""
    (a, b, c), (da, db, dc), (dda, ddb, ddc) = (x.T for x in _fourier(coef, t, period))
    R = Rotation.from_euler("YXZ", np.column_stack([a, b, c])).as_matrix()
    ex = Rotation.from_euler("Y", a[:, None]).as_matrix() @ _EX  # the obliquity axis after the tilt
    ez = Rotation.from_euler("YX", np.column_stack([a, b])).as_matrix() @ _EZ  # the rotation axis after both
    w_a = da[:, None] * _EY
    w_ab = w_a + db[:, None] * ex
    w = w_ab + dc[:, None] * ez
    alpha = (dda[:, None] * _EY + ddb[:, None] * ex + db[:, None] * np.cross(w_a, ex)
             + ddc[:, None] * ez + dc[:, None] * np.cross(w_ab, ez))
    return R, w, alpha


@dataclass(frozen=True, eq=False)
class NormativeStance:
    """Both feet's normative ground reaction and the pelvis's motion it implies, for one subject and speed.

    Parameters
    ----------
    mass_kg : float
        Body mass, kg.
    period_s : float
        The stride period, s.
    stance : float
        The stance fraction of the cycle.
    speed_m_s : float
        Mean forward speed, m/s (stride length / period).
    hip_height_m : float, optional
        The pelvis's mean height, m.
    angles : ndarray, shape (3, 2 H + 1), optional
        The pelvis's orientation (:func:`pelvis_angle_coefficients`); None: upright.
    """

    mass_kg: float
    period_s: float
    stance: float
    speed_m_s: float
    hip_height_m: float = NOMINAL_LEG_M
    angles: Vector | None = None

    def __post_init__(self) -> None:
        c = stance_curves()
        u = c["stance_pct"] / 100.0
        fz = c["force_z_bw"]
        kz = 1.0 / (2.0 * self.stance * np.trapezoid(fz, u))  # both feet: sum of impulses = m g T
        fx = c["force_x_bw"] - np.trapezoid(c["force_x_bw"], u) / np.trapezoid(fz, u) * fz
        object.__setattr__(self, "_u", u)
        object.__setattr__(self, "_bw", np.column_stack([fx, c["force_y_bw"], kz * fz]))
        object.__setattr__(self, "_motion", self._integrate())

    def phase(self, t: ArrayLike, side: str = "right") -> tuple[Vector, NDArray[np.bool_]]:
        """The foot's phase in its own stance (0 at its heel strike, 1 at its toe-off) and whether it is in stance.

        Parameters
        ----------
        t : array_like, shape (n,)
            Times, s (the right heel strikes at 0).
        side : {"right", "left"}, optional
            The foot (the left half a cycle later).

        Returns
        -------
        u : ndarray, shape (n,)
            Stance phase 0-1 (meaningless outside stance).
        inside : ndarray of bool, shape (n,)
        """
        if side not in ("right", "left"):
            raise ExoPinError(f"side: expected right or left, got {side!r}", option="side")
        phi = np.mod(np.asarray(t, dtype=float) / self.period_s - (0.5 if side == "left" else 0.0), 1.0)
        phi = np.where(phi > 1.0 - 1e-12, 0.0, phi)
        return phi / self.stance, phi < self.stance

    def foot_force(self, t: ArrayLike, side: str = "right") -> Vector:
        """The ground reaction on one foot at ``t``, N, world axes (the left's lateral component mirrored).

        Parameters
        ----------
        t : array_like, shape (n,)
            Times, s.
        side : {"right", "left"}, optional

        Returns
        -------
        ndarray, shape (n, 3)
            Zero outside the foot's stance.
        """
        u, inside = self.phase(t, side)
        f = np.column_stack([np.interp(u, self._u, self._bw[:, j]) for j in range(3)]) * (self.mass_kg * G)
        if side == "left":
            f[:, 1] *= -1.0
        return np.where(inside[:, None], f, 0.0)

    def _pieces(self) -> tuple[Vector, Vector]:
        """The cycle's breakpoints (s) and the total force's one-sided values at each piece's ends, (m, 2, 3)."""
        s = self.stance
        knots = np.concatenate([self._u * s, np.mod(0.5 + self._u * s, 1.0), [0.0, 1.0]])
        phi = np.unique(np.round(knots, 14))
        h, mid = np.diff(phi), 0.5 * (phi[:-1] + phi[1:])
        ends = np.zeros((mid.size, 2, 3))
        for offset, mirror in ((0.0, 1.0), (0.5, -1.0)):
            loc = np.mod(mid - offset, 1.0)
            inside = loc < s
            for e, sign in ((0, -0.5), (1, 0.5)):
                u = np.clip((loc + sign * h) / s, 0.0, 1.0)
                f = np.column_stack([np.interp(u, self._u, self._bw[:, j]) for j in range(3)])
                f[:, 1] *= mirror
                ends[:, e] += np.where(inside[:, None], f, 0.0)
        return phi * self.period_s, ends * (self.mass_kg * G)

    def _integrate(self) -> tuple[PPoly, PPoly, PPoly]:
        """Acceleration, velocity and position over one cycle (position from 0; the drift is the mean speed)."""
        x, ends = self._pieces()
        g = np.array([0.0, 0.0, -G])
        a0, a1 = ends[:, 0] / self.mass_kg + g, ends[:, 1] / self.mass_kg + g
        slope = (a1 - a0) / np.diff(x)[:, None]
        acc = PPoly(np.stack([slope, a0]), x)
        v = acc.antiderivative()
        T = self.period_s
        mean_v = v.antiderivative()(T) / T
        v.c[-1] += np.array([self.speed_m_s, 0.0, 0.0]) - mean_v  # the constant term of every piece
        p = v.antiderivative()
        mean_p = p.antiderivative()(T) / T - np.array([self.speed_m_s * T / 2.0, 0.0, 0.0])
        p.c[-1] += np.array([0.0, 0.0, self.hip_height_m]) - mean_p
        return acc, v, p

    def pelvis(self, times: ArrayLike) -> PelvisMotion:
        """The pelvis (stance hip centre) at ``times``: Newton's motion and the normative orientation (module docstring).

        Parameters
        ----------
        times : array_like, shape (n,)
            s.

        Returns
        -------
        PelvisMotion
        """
        t = np.asarray(times, dtype=float)
        T = self.period_s
        cycles = np.floor(t / T)
        tm = np.clip(t - cycles * T, 0.0, T)
        acc, v, p = self._motion
        position = p(tm)
        position[:, 0] += cycles * self.speed_m_s * T - self.speed_m_s * T / 2.0
        if self.angles is None:
            R, w, alpha = np.broadcast_to(np.eye(3), (t.size, 3, 3)).copy(), np.zeros((t.size, 3)), np.zeros((t.size, 3))
        else:
            R, w, alpha = _orientation(np.asarray(self.angles, dtype=float), tm, T)
        return PelvisMotion(t, R, position, v(tm), acc(tm), w, alpha)

    def cop_fractions(self, t: ArrayLike) -> Vector:
        """The right foot's centre of pressure at ``t``: along the sole (heel 0, toe 1) and across it (medial +),
        fractions of the foot's length.

        Parameters
        ----------
        t : array_like, shape (n,)
            s.

        Returns
        -------
        ndarray, shape (n, 2)
        """
        c = stance_curves()
        u, _ = self.phase(t)
        return np.column_stack([np.interp(np.clip(u, 0.0, 1.0), self._u, c[k]) for k in ("cop_along", "cop_across")])

    def free_moment(self, t: ArrayLike, foot_m: float) -> Vector:
        """The right foot's vertical free moment, N m (zero outside stance).

        Parameters
        ----------
        t : array_like, shape (n,)
            s.
        foot_m : float
            The foot's length, m.

        Returns
        -------
        ndarray, shape (n,)
        """
        u, inside = self.phase(t)
        m = np.interp(np.clip(u, 0.0, 1.0), self._u, stance_curves()["free_moment_z"]) * self.mass_kg * G * foot_m
        return np.where(inside, m, 0.0)


def stance_model(speed: str | float, mass_kg: float, leg_m: float = NOMINAL_LEG_M) -> NormativeStance:
    """The normative stance of a subject walking at a class or a speed (module docstring).

    Parameters
    ----------
    speed : str or float
        As :func:`exo_pin.motion.walking.walking_motion`.
    mass_kg : float
        Body mass, kg, positive.
    leg_m : float, optional
        The leg length, m, as the reference's.

    Returns
    -------
    NormativeStance

    Raises
    ------
    ExoPinError
        A mass that is not a positive number, and what :func:`exo_pin.motion.walking.walking_period` refuses.
    """
    mass = real("mass_kg", mass_kg, 0.0, lo_open=True)
    period = walking_period(speed, leg_m)
    v = walking_speed(speed, leg_m)
    alpha = speed_fraction(v, leg_m)
    return NormativeStance(mass, period, stance_fraction(speed, leg_m), v, leg_m, pelvis_angle_coefficients(alpha))


def _check_reference(trajectory, speed: str | float, leg_m: float, period: float) -> None:
    """Refuse a trajectory that is not the walking reference of ``speed`` (heel strike at 0, that period)."""
    t = np.asarray(trajectory.t, dtype=float)
    if t[0] < -1e-9:
        raise ExoPinError(f"trajectory: starts at {t[0]:g} s; a walking reference starts at right heel strike, "
                          "t = 0", option="trajectory")
    ref = walking_motion(speed, duration_s=period, rate_hz=800.0 / period, leg_m=leg_m)
    if np.shape(trajectory.q)[1:] != ref.q.shape[1:]:
        raise ExoPinError(f"trajectory: {np.shape(trajectory.q)[1]} joints, expected {ref.q.shape[1]}",
                          option="trajectory")
    q_ref = np.column_stack([np.interp(t, ref.t, ref.q[:, j], period=period) for j in range(ref.q.shape[1])])
    off = float(np.abs(np.asarray(trajectory.q) - q_ref).max())
    if off > MATCH_TOLERANCE_RAD:
        raise ExoPinError(f"trajectory: not walking at {speed} for a {leg_m:g} m leg (stride {period:.3f} s from "
                          f"heel strike at 0): its joints lie {math.degrees(off):.1f} deg from that reference",
                          option="trajectory")


def _sole(model: pin.Model) -> tuple[int, float]:
    """The sole frame's id and the foot's length (``heel`` to ``toe``), m."""
    if not (model.existFrame("heel") and model.existFrame("toe")):
        raise ExoPinError("robot: no 'heel' and 'toe' frames: the normative stance needs the foot's sole", option="robot")
    heel, toe = (model.frames[model.getFrameId(n)].placement.translation for n in ("heel", "toe"))
    return model.getFrameId("heel"), float(np.linalg.norm(toe - heel))


def walking_stance(robot, trajectory, speed: str | float, mass_kg: float, leg_m: float = NOMINAL_LEG_M) -> StanceLoad:
    """The normative stance load of a walking reference (module docstring), on the ``foot`` frame in world axes.

    Parameters
    ----------
    robot : Robot
        The leg (:func:`exo_pin.leg.model.load_subject`; its ``heel`` and ``toe`` frames give the sole).
    trajectory : Trajectory
        The walking reference, ``walking_motion(speed, ..., leg_m=leg_m)`` (rad; right heel strike at t = 0).
    speed : str or float
        The class or speed (m/s) the reference was built at.
    mass_kg : float
        The subject's body mass, kg.
    leg_m : float, optional
        The leg length the reference was built for, m.

    Returns
    -------
    StanceLoad
        At the reference's samples: the right foot's force (N), the COP on its sole (world, m), the free moment
        (N m, about the vertical); the pelvis evaluable at any times.

    Raises
    ------
    ExoPinError
        A mass that is not a positive number, an unknown class or unsupported speed or leg, a trajectory that is
        not that walking reference (starts before 0, other joints, angles beyond :data:`MATCH_TOLERANCE_RAD`), a
        robot without a sole.
    """
    stance = stance_model(speed, mass_kg, leg_m)
    _check_reference(trajectory, speed, leg_m, stance.period_s)
    model = robot.model
    heel, foot_m = _sole(model)
    t, data = np.asarray(trajectory.t, dtype=float), model.createData()
    frac = stance.cop_fractions(t) * foot_m
    R = stance.pelvis(t).rotation
    rel = np.empty((t.size, 3))  # the COP from the hip centre, world axes
    for k, q in enumerate(np.asarray(trajectory.q, dtype=float)):
        pin.framesForwardKinematics(model, data, q)
        sole = data.oMf[heel]
        rel[k] = R[k] @ (sole.translation + sole.rotation @ np.array([frac[k, 0], frac[k, 1], 0.0]))
    _, inside = stance.phase(t)
    if inside.any():  # the mean hip height that puts the COP's mean height over stance on the ground
        z = stance.pelvis(t).position[inside, 2] + rel[inside, 2]
        stance = replace(stance, hip_height_m=stance.hip_height_m - float(z.mean()))
    point = stance.pelvis(t).position + rel
    moment = np.zeros((t.size, 3))
    moment[:, 2] = stance.free_moment(t, foot_m)
    return StanceLoad(stance.pelvis, t, stance.foot_force(t), point, moment, frame="foot", world=True)
