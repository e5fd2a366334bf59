"""The joints' drive trains: motor behind a reducer, per joint (beyond the paper).

The paper's leg has ideal torque sources. A real exoskeleton's joint is a motor behind a reducer
(a harmonic drive, a ball screw), and three of its properties change the loop a controller sees:

* **Reflected inertia** J_a = J_rotor N^2 (rotor plus the reducer's input stage, N the ratio), added
  to the joint's own diagonal of M. It is written into the URDF's transmission tags
  (``drake:rotor_inertia``, ``drake:gear_ratio``) and read back into ``model.armature``, so
  Pinocchio's CRBA, RNEA and ABA include it.
* **Reducer friction**, Coulomb T_r and viscous b_r at the joint, written as the URDF's
  ``<dynamics friction= damping=>``. It shares the tanh of the joint friction of eqs 41-43 (the same
  omega_brk), so joint plus reducer friction is again one :class:`~exo_pin.leg.friction.StribeckFriction`,
  exactly: T_brk + T_r, T_C + T_r, f + b_r.
* **The torque-speed envelope**: |tau| <= the peak torque (the drive's current limit); motoring
  (tau omega > 0), |tau| <= the stall torque times (1 - |omega| / the no-load speed) (the voltage
  limit), both at the joint. It saturates the torque in the plant (:mod:`exo_pin.sim.simulator`).

``none`` is the paper's leg (``leg.yaml``'s placeholder drive: 0.01 kg m^2 of armature, no reducer
friction, no envelope). ``default`` is the shipped set ``urdf/actuators/default.yaml`` (its source is
cited in the file); other sets load from YAML of the same form (docs/guide.md, actuators).

The learned models were trained on the paper's leg. An actuator set's known terms are added in
closed form (:meth:`ActuatorSet.known_terms`): (J_a - J_paper) qdd + tau_reducer(qd), so that
network + known terms = the inverse dynamics of the leg with the set's armature and friction.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError
from ..util.reading import MiB, read_yaml, shown
from ..util.resources import JOINT_NAMES, URDF_DIR, leg_table
from .friction import StribeckFriction

__all__ = ["Drive", "ActuatorSet", "load_actuators", "ACTUATOR_SETS", "paper_armature", "DRIVE_FIELDS", "FIELD_LIMITS",
           "MAX_REFLECTED_INERTIA", "ACTUATOR_MAX_BYTES"]

Vector = NDArray[np.float64]

ACTUATOR_DIR = URDF_DIR / "actuators"
ACTUATOR_SETS: tuple[str, ...] = ("default", "none")
"""The names ``--actuators`` takes besides a YAML file."""
ACTUATOR_MAX_BYTES = 1 * MiB
"""The largest actuator set read (the shipped one is 5 kB): a larger file is refused before it is read."""

DRIVE_FIELDS: dict[str, tuple[str, bool]] = {
    "rotor_inertia": ("kg m^2, at the motor: rotor plus the reducer's input stage", True),
    "gear_ratio": ("reduction N, motor turns per joint turn", True),
    "peak_torque": ("N m at the joint: the drive's current limit", True),
    "continuous_torque": ("N m at the joint: rated (thermal), reported against the run's RMS torque", True),
    "stall_torque": ("N m at the joint: the voltage line's torque at zero speed (default: peak_torque)", False),
    "max_speed": ("rad/s at the joint: the motor's no-load speed over N", True),
    "coulomb": ("N m at the joint: the reducer's Coulomb friction", True),
    "viscous": ("N m s/rad at the joint: the reducer's viscous friction", True),
    "efficiency": ("the reducer's efficiency (documentation; the friction terms model the loss)", False),
}
"""Each drive's numeric fields: (meaning and unit, required)."""


def paper_armature() -> Vector:
    """The paper's leg's armature per joint, kg m^2 (``leg.yaml``: rotor_inertia gear_ratio^2, 0.01).

    Returns
    -------
    ndarray, shape (7,)
        The armature the shipped networks were trained with.
    """
    return np.array([j["rotor_inertia"] * j["gear_ratio"] ** 2 for j in leg_table()["joints"]], dtype=float)


@dataclass(frozen=True)
class Drive:
    """One joint's drive train; every torque, speed and friction at the joint.

    Parameters
    ----------
    joint : str
        The joint (:data:`~exo_pin.util.resources.JOINT_NAMES`).
    rotor_inertia, gear_ratio, peak_torque, continuous_torque, stall_torque, max_speed, coulomb, viscous : float
        See :data:`DRIVE_FIELDS`.
    efficiency : float or None
        The reducer's efficiency, in (0, 1].
    motor, reducer : str
        What they are (documentation).
    """

    joint: str
    rotor_inertia: float
    gear_ratio: float
    peak_torque: float
    continuous_torque: float
    stall_torque: float
    max_speed: float
    coulomb: float
    viscous: float
    efficiency: float | None = None
    motor: str = ""
    reducer: str = ""

    @property
    def reflected_inertia(self) -> float:
        """J_rotor N^2, kg m^2 (inf, never an OverflowError, for a ratio too large to square)."""
        return self.rotor_inertia * self.gear_ratio * self.gear_ratio


@dataclass(frozen=True, eq=False)
class ActuatorSet:
    """The seven joints' drives, in :data:`~exo_pin.util.resources.JOINT_NAMES` order.

    Parameters
    ----------
    name : str
        The set's name.
    source : str
        Where its numbers come from (a citation).
    drives : tuple of Drive
        One per joint, in joint order.
    path : Path
        The YAML file it was read from (the URDF template reads it too).
    """

    name: str
    source: str
    drives: tuple[Drive, ...]
    path: Path
    _arrays: dict = field(default_factory=dict, repr=False, init=False)

    def _array(self, key: str) -> Vector:
        if key not in self._arrays:
            values = [d.reflected_inertia if key == "reflected_inertia" else getattr(d, key) for d in self.drives]
            arr = np.array(values, dtype=float)
            arr.setflags(write=False)
            self._arrays[key] = arr
        return self._arrays[key]

    @property
    def reflected_inertia(self) -> Vector:
        """J_a per joint, kg m^2 (the plant's armature)."""
        return self._array("reflected_inertia")

    @property
    def peak_torque(self) -> Vector:
        """N m per joint."""
        return self._array("peak_torque")

    @property
    def continuous_torque(self) -> Vector:
        """N m per joint."""
        return self._array("continuous_torque")

    @property
    def max_speed(self) -> Vector:
        """rad/s per joint."""
        return self._array("max_speed")

    def reducer_friction(self, breakaway_velocity: ArrayLike) -> StribeckFriction:
        """The reducers' Coulomb and viscous friction as eq (41) without its Stribeck hump.

        Parameters
        ----------
        breakaway_velocity : array_like, shape (7,)
            omega_brk of the joint friction it adds to (the tanh is shared).

        Returns
        -------
        StribeckFriction
        """
        c = self._array("coulomb")
        return StribeckFriction(c, c, self._array("viscous"), breakaway_velocity)

    def with_joint_friction(self, joint: StribeckFriction | None) -> StribeckFriction:
        """Joint friction (eqs 41-43) plus the reducers', exactly one :class:`StribeckFriction`.

        Parameters
        ----------
        joint : StribeckFriction or None
            The joint friction (None: the reducers' alone, with the leg's omega_brk).

        Returns
        -------
        StribeckFriction
        """
        if joint is None:
            w = leg_table()["friction_ratios"]["breakaway_velocity"]
            return self.reducer_friction(np.full(len(self.drives), w))
        c, b = self._array("coulomb"), self._array("viscous")
        return StribeckFriction(joint.breakaway_torque + c, joint.coulomb_torque + c, joint.viscous + b,
                                joint.breakaway_velocity)

    def torque_limits(self, tau: Vector, v: Vector) -> Vector:
        """The largest |tau| each joint's drive delivers in ``tau``'s direction at speed ``v``, N m.

        Parameters
        ----------
        tau : ndarray, shape (7,)
            The commanded torques (their signs), N m.
        v : ndarray, shape (7,)
            Joint velocities, rad/s.

        Returns
        -------
        ndarray, shape (7,)
            The peak torque, less where motoring along the voltage line (zero beyond the no-load speed).
        """
        stall, w0 = self._array("stall_torque"), self._array("max_speed")
        line = stall * np.maximum(0.0, 1.0 - np.abs(v) / w0)
        return np.where(tau * v > 0.0, np.minimum(self.peak_torque, line), self.peak_torque)

    def saturate(self, tau: Vector, v: Vector) -> Vector:
        """``tau`` clipped to :meth:`torque_limits` (the plant's saturation).

        Parameters
        ----------
        tau : ndarray, shape (7,)
            N m.
        v : ndarray, shape (7,)
            rad/s.

        Returns
        -------
        ndarray, shape (7,)
            N m.
        """
        lim = self.torque_limits(tau, v)
        return np.clip(tau, -lim, lim)

    def known_terms(self, qd: Vector, qdd: Vector) -> Vector:
        """What a network trained on the paper's leg lacks: (J_a - J_paper) qdd + tau_reducer(qd), N m.

        Parameters
        ----------
        qd : ndarray, shape (..., 7)
            Joint velocities, rad/s.
        qdd : ndarray, shape (..., 7)
            Joint accelerations, rad/s^2.

        Returns
        -------
        ndarray, shape (..., 7)
        """
        if "known" not in self._arrays:  # once: a control tick calls this
            self._arrays["known"] = (self.reflected_inertia - paper_armature(), self.with_joint_friction(None))
        extra, reducer = self._arrays["known"]
        return extra * np.asarray(qdd) + reducer.torque(qd)

    def summary(self) -> dict:
        """The set as ``metrics.json`` records it: name, source, file and the per-joint numbers."""
        return {"name": self.name, "source": self.source, "file": str(self.path),
                "reflected_inertia_kgm2": self.reflected_inertia.round(6).tolist(),
                "peak_torque_nm": self.peak_torque.tolist(), "max_speed_rad_s": self.max_speed.tolist()}


FIELD_LIMITS: dict[str, tuple[float, float]] = {
    "rotor_inertia": (0.0, 1.0), "gear_ratio": (0.0, 1e4), "peak_torque": (0.0, 1e5), "continuous_torque": (0.0, 1e5),
    "stall_torque": (0.0, 1e5), "max_speed": (1e-3, 1e4), "coulomb": (0.0, 1e4), "viscous": (0.0, 1e4),
}
"""(lowest, highest) of each numeric field, orders of magnitude beyond any drive (an exoskeleton's: a rotor of 1e-5
kg m^2, N = 30-160, 50-300 N m, 5-20 rad/s); beyond them the arithmetic, not the drive, decides (an N of 1e200
overflows N^2). Zero is allowed only for the friction terms."""
MAX_REFLECTED_INERTIA = 100.0
"""The largest reflected inertia J_rotor N^2 a joint takes, kg m^2: thirty times the leg's heaviest joint (the hip,
3 kg m^2), where no drive of the envelope moves the joint any more (100 kg m^2 behind 110 N m: 1 rad/s^2, and the
digital design's tracking error on the paper's movement rises from 0.2 to 23 deg). The field bounds alone let
1 kg m^2 x 1e4^2 through, which leaves M(q) singular to working precision."""


def _number(where: str, key: str, value, lo: float, lo_open: bool, hi: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ExoPinError(f"{where}: {key}: expected a finite number, got {shown(value)}", option="--actuators")
    if value < lo or (lo_open and value == lo) or (hi is not None and value > hi):
        bound = f"{'>' if lo_open else '>='} {lo:g}" + (f" and <= {hi:g}" if hi is not None else "")
        raise ExoPinError(f"{where}: {key}: must be {bound}, got {shown(value)}", option="--actuators")
    return float(value)


def _drive(where: str, joint: str, entry) -> Drive:
    if not isinstance(entry, dict):
        raise ExoPinError(f"{where}: joints: {joint}: expected a mapping of {', '.join(DRIVE_FIELDS)}", option="--actuators")
    unknown = sorted(set(entry) - set(DRIVE_FIELDS) - {"motor", "reducer", "note"}, key=str)
    if unknown:
        raise ExoPinError(f"{where}: joints: {joint}: unknown field {shown(unknown[0])}; fields: {', '.join(DRIVE_FIELDS)}",
                          option="--actuators")
    missing = [k for k, (_, required) in DRIVE_FIELDS.items() if required and k not in entry]
    if missing:
        raise ExoPinError(f"{where}: joints: {joint}: missing {', '.join(missing)}", option="--actuators")
    at = f"{where}: joints: {joint}"
    values = {k: _number(at, k, entry[k], FIELD_LIMITS[k][0], k not in ("coulomb", "viscous"), FIELD_LIMITS[k][1])
              for k in DRIVE_FIELDS if k in entry and k != "efficiency"}
    values.setdefault("stall_torque", values["peak_torque"])
    if values["continuous_torque"] > values["peak_torque"]:
        raise ExoPinError(f"{at}: continuous_torque {values['continuous_torque']:g} exceeds peak_torque "
                          f"{values['peak_torque']:g}", option="--actuators")
    reflected = values["rotor_inertia"] * values["gear_ratio"] * values["gear_ratio"]
    if not 0.0 < reflected <= MAX_REFLECTED_INERTIA:
        raise ExoPinError(f"{at}: rotor_inertia x gear_ratio^2 = {reflected:.3g} kg m^2 of reflected inertia; the model "
                          f"takes (0, {MAX_REFLECTED_INERTIA:g}] (a drive of this set moves no joint beyond it)",
                          option="--actuators")
    eff = entry.get("efficiency")
    eff = None if eff is None else _number(at, "efficiency", eff, 0.0, True, 1.0)
    return Drive(joint=joint, efficiency=eff, motor=str(entry.get("motor", ""))[:200],
                 reducer=str(entry.get("reducer", ""))[:200], **values)


def read_actuator_file(path: str | Path) -> ActuatorSet:
    """An actuator set from YAML: ``name``, ``source`` and ``joints`` (one mapping per joint name).

    Parameters
    ----------
    path : str or Path
        The YAML file.

    Returns
    -------
    ActuatorSet

    Raises
    ------
    ExoPinError
        A missing or unreadable file, one that is not a regular file or is larger than
        :data:`ACTUATOR_MAX_BYTES`, YAML that is not valid or has aliases that expand to more than 10,000 values, a joint
        missing or unknown, a field missing, unknown or outside :data:`FIELD_LIMITS`, or a reflected
        inertia above :data:`MAX_REFLECTED_INERTIA` (each message names the file, joint and field).
    """
    path = Path(path)
    where = f"--actuators: {path}"
    if not path.exists() and not path.is_symlink():
        raise ExoPinError(f"{where}: no such file (give default, none or a YAML actuator set)", option="--actuators",
                          file=path)
    doc = read_yaml(path, "--actuators", max_bytes=ACTUATOR_MAX_BYTES)  # a regular file, bounded; no expanding aliases
    if not isinstance(doc, dict) or not isinstance(doc.get("joints"), dict):
        raise ExoPinError(f"{where}: expected a mapping with 'joints' (one entry per joint: {', '.join(JOINT_NAMES)})",
                          option="--actuators", file=path)
    joints = doc["joints"]
    unknown = sorted(set(joints) - set(JOINT_NAMES), key=str)
    if unknown:
        raise ExoPinError(f"{where}: unknown joint {shown(unknown[0])}; joints: {', '.join(JOINT_NAMES)}",
                          option="--actuators", file=path)
    missing = [j for j in JOINT_NAMES if j not in joints]
    if missing:
        raise ExoPinError(f"{where}: no drive for {', '.join(missing)} (every joint needs one)", option="--actuators",
                          file=path)
    drives = tuple(_drive(where, j, joints[j]) for j in JOINT_NAMES)
    return ActuatorSet(name=str(doc.get("name", path.stem))[:200], source=str(doc.get("source", ""))[:2000],
                       drives=drives, path=path.resolve())


def load_actuators(spec: str | Path | ActuatorSet | None) -> ActuatorSet | None:
    """``--actuators``: ``"default"`` (the shipped set), ``"none"`` or None (the paper's leg), or a YAML path.

    Parameters
    ----------
    spec : str, Path, ActuatorSet or None
        What was given.

    Returns
    -------
    ActuatorSet or None
        None for the paper's leg.

    Raises
    ------
    ExoPinError
        A file that is not a valid actuator set (:func:`read_actuator_file`).
    """
    if spec is None or isinstance(spec, ActuatorSet):
        return spec
    if str(spec) == "none":
        return None
    if str(spec) == "default":
        return read_actuator_file(ACTUATOR_DIR / "default.yaml")
    return read_actuator_file(spec)
