"""Joint friction: Stribeck + Coulomb + viscous, the paper's eqs (41)-(43) and Figure 4.

.. math::

    T(\\omega) = \\sqrt{2e}\\,(T_{brk} - T_C)\\, e^{-(\\omega/\\omega_{St})^2}\\,\\frac{\\omega}{\\omega_{St}}
               + T_C \\tanh(\\omega/\\omega_{Coul}) + f\\,\\omega,
    \\qquad \\omega_{St} = \\sqrt{2}\\,\\omega_{brk}, \\quad \\omega_{Coul} = \\omega_{brk}/10.

The paper gives parameters only for its demonstration curve (Fig 4: T_peak = 100 N m,
T_C = 0.1 T_peak, T_brk = 0.15 T_peak, f = 5 N m s/rad, omega_brk = 0.01 rad/s; held in
``exo_pin.paper.FIG4_FRICTION``, used by :func:`paper_demo_friction`). For the
leg, ``urdf/leg.yaml`` applies the same ratios to a per-joint torque scale. Note that
omega_Coul = omega_brk / 10 makes the tanh very steep at zero speed: a stiff term for any
explicit integrator, which :meth:`StribeckFriction.dtorque_dv` exposes to implicit ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError
from ..paper import FIG4_FRICTION
from ..util.resources import leg_table
from ..util.writing import save_figure

__all__ = ["StribeckFriction", "leg_friction", "paper_demo_friction", "plot_figure4"]

_SQRT_2E = math.sqrt(2.0 * math.e)


@dataclass(frozen=True, eq=False)
class StribeckFriction:
    """Per-joint friction parameters of eq (41), vectorised over joints and batches.

    All four are kept as read-only arrays of one shape ``(n,)`` (scalars broadcast).

    Parameters
    ----------
    breakaway_torque : array_like
        T_brk per joint, N m.
    coulomb_torque : array_like
        T_C per joint, N m.
    viscous : array_like
        f per joint, N m s/rad.
    breakaway_velocity : array_like
        omega_brk per joint, rad/s.

    Raises
    ------
    ExoPinError
        (a ``ValueError``) Negative or non-finite values, arrays that are not one-dimensional,
        or a non-positive breakaway velocity.
    """

    breakaway_torque: NDArray[np.float64]
    coulomb_torque: NDArray[np.float64]
    viscous: NDArray[np.float64]
    breakaway_velocity: NDArray[np.float64]

    def __post_init__(self) -> None:
        arrays = np.broadcast_arrays(
            *(np.atleast_1d(np.asarray(getattr(self, k), dtype=float))
              for k in ("breakaway_torque", "coulomb_torque", "viscous", "breakaway_velocity"))
        )
        for key, arr in zip(("breakaway_torque", "coulomb_torque", "viscous", "breakaway_velocity"), arrays):
            if arr.ndim != 1 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise ExoPinError(f"{key}: must be a 1-D array of finite values >= 0, got {arr!r}")
            arr = arr.copy()
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        if np.any(self.breakaway_velocity <= 0):
            raise ExoPinError(f"breakaway_velocity: must be > 0, got {self.breakaway_velocity!r}")
        packed = np.stack([self.breakaway_torque, self.coulomb_torque, self.viscous, self.breakaway_velocity])
        packed.setflags(write=False)
        object.__setattr__(self, "packed", packed)

    packed: NDArray[np.float64] = field(init=False, repr=False)
    """The four parameters as one (4, n) array, T_brk, T_C, f, omega_brk: what the compiled ticks read
    (:mod:`exo_pin.controllers.kernels`)."""

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.breakaway_torque.shape[0])

    @property
    def stribeck_velocity(self) -> NDArray[np.float64]:
        """omega_St = sqrt(2) omega_brk, eq (42)."""
        return math.sqrt(2.0) * self.breakaway_velocity

    @property
    def coulomb_velocity(self) -> NDArray[np.float64]:
        """omega_Coul = omega_brk / 10, eq (43)."""
        return self.breakaway_velocity / 10.0

    def torque(self, v: ArrayLike) -> NDArray[np.float64]:
        """Friction torque, eq (41), for joint velocities ``v`` of shape ``(..., n)``, N m.

        The torque opposes motion when subtracted from the drive torque (eq 38 adds it to
        the torque the joint needs).
        """
        v = np.asarray(v, dtype=float)
        x = v / self.stribeck_velocity
        return (
            _SQRT_2E * (self.breakaway_torque - self.coulomb_torque) * np.exp(-x * x) * x
            + self.coulomb_torque * np.tanh(v / self.coulomb_velocity)
            + self.viscous * v
        )

    def dtorque_dv(self, v: ArrayLike) -> NDArray[np.float64]:
        """Derivative of :meth:`torque` with respect to each joint's own velocity (diagonal)."""
        v = np.asarray(v, dtype=float)
        x = v / self.stribeck_velocity
        t = np.tanh(v / self.coulomb_velocity)  # sech^2 = 1 - tanh^2, without cosh's overflow
        return (
            _SQRT_2E * (self.breakaway_torque - self.coulomb_torque) * np.exp(-x * x) * (1.0 - 2.0 * x * x)
            / self.stribeck_velocity
            + self.coulomb_torque / self.coulomb_velocity * (1.0 - t * t)
            + self.viscous
        )

    def scaled(self, factor: float) -> StribeckFriction:
        """All torques and the viscous coefficient multiplied by ``factor`` (e.g. 0 to disable)."""
        return StribeckFriction(
            self.breakaway_torque * factor, self.coulomb_torque * factor, self.viscous * factor, self.breakaway_velocity
        )


def leg_friction() -> StribeckFriction:
    """The leg's documented per-joint friction (``urdf/leg.yaml``).

    Each joint's T_C, T_brk and f are the paper's Fig 4 ratios times that joint's torque
    scale ``friction_torque_scale`` (about a tenth of its effort limit for the default subject).

    Returns
    -------
    StribeckFriction
        Seven joints, in :data:`~exo_pin.util.resources.JOINT_NAMES` order.
    """
    table = leg_table()
    r = table["friction_ratios"]
    scale = np.array([j["friction_torque_scale"] for j in table["joints"]], dtype=float)
    return StribeckFriction(
        breakaway_torque=r["breakaway"] * scale,
        coulomb_torque=r["coulomb"] * scale,
        viscous=r["viscous_per_rad_s"] * scale,
        breakaway_velocity=np.full_like(scale, r["breakaway_velocity"]),
    )


def paper_demo_friction() -> StribeckFriction:
    """The single-joint demonstration values printed under the paper's Figure 4 (``FIG4_FRICTION`` of
    :mod:`exo_pin.paper`): T_brk = 0.15 T_peak, T_C = 0.1 T_peak with T_peak = 100 N m, f = 5 N m s/rad,
    omega_brk = 0.01 rad/s.

    Returns
    -------
    StribeckFriction
        One joint.
    """
    p = FIG4_FRICTION
    t_peak = p["peak_torque_nm"]
    return StribeckFriction(
        breakaway_torque=np.array([p["breakaway_fraction"] * t_peak]),
        coulomb_torque=np.array([p["coulomb_fraction"] * t_peak]),
        viscous=np.array([p["viscous_nm_s_per_rad"]]),
        breakaway_velocity=np.array([p["breakaway_velocity_rad_s"]]),
    )


def plot_figure4(path: str | Path, friction: StribeckFriction | None = None,
                 sweep: float = FIG4_FRICTION["sweep_rad_s"]) -> Path:
    """Plot the paper's Figure 4 (friction torque against speed, eq 41) to a PNG.

    Two panels: the paper's sweep range (+-``sweep`` rad/s, default Fig 4's "omega = 100 rad/s"),
    where the viscous term dominates, and a zoom to +-10 omega_brk, where the Stribeck peak and
    the breakaway point (omega_brk, T_brk + f omega_brk) show.

    Parameters
    ----------
    path : str or Path
        The PNG to write (its folder is created).
    friction : StribeckFriction, optional
        The friction to plot (its first joint); default :func:`paper_demo_friction`.
    sweep : float, optional
        Half-width of the first panel, rad/s.

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fr = friction or paper_demo_friction()
    j = 0
    wb = float(fr.breakaway_velocity[j])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for ax, half in zip(axes, (sweep, 10 * wb)):
        w = np.linspace(-half, half, 4001)
        tau = fr.torque(w[:, None])[:, j]
        ax.plot(w, tau, lw=1.8, label="eq (41): Stribeck + Coulomb + viscous")
        ax.plot(w, fr.viscous[j] * w, "--", lw=1, label="viscous only")
        ax.set_xlabel("angular velocity ω (rad/s)")
        ax.set_ylabel("friction torque T (N m)")
        ax.grid(alpha=0.3)
    tb = float(fr.torque(np.array([[wb]]))[0, j])
    axes[1].plot([wb, -wb], [tb, -tb], "o", color="C3", label=f"breakaway (±{wb:g} rad/s, ±{tb:.3g} N m)")
    axes[0].set_title(f"Figure 4: sweep ±{sweep:g} rad/s")
    axes[1].set_title("zoom near zero speed")
    axes[1].legend(fontsize=8, loc="lower right")
    fig.suptitle(
        f"T_brk = {fr.breakaway_torque[j]:g} N m, T_C = {fr.coulomb_torque[j]:g} N m, "
        f"f = {fr.viscous[j]:g} N m s/rad, ω_brk = {wb:g} rad/s"
    )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, dpi=120)
    plt.close(fig)
    return path
