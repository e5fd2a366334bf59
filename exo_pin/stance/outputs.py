"""A trial's joint moments on disk (``exo-pin moments``): the moments as CSV and as OpenSim's inverse dynamics
``.sto``, a JSON summary, a figure against the normative bands, and the drives against the trial.

* ``moments.csv``: ``t``, ``tau1`` .. ``tau7`` (N m, the leg's joint order and torque signs);
* ``moments.sto``: OpenSim's Inverse Dynamics layout (``inDegrees=no``, one ``<joint>_moment`` column per exo
  joint), which OpenSim and :func:`exo_pin.motion.labfiles.storage_table` read;
* ``moments.json``: the subject, the coefficient set, the filter, the pelvis, the files; per phase (trial,
  stance, swing) and joint the peak and RMS torque and peak power; the share of each full gait cycle where the
  sagittal torques lie within one SD of Schwartz 2008's free-speed band (:mod:`exo_pin.stance.normative`); and
  the drives' verdict where an actuator set is given (:mod:`exo_pin.stance.envelope`);
* ``moments.png``: the sagittal torques per kg over each full gait cycle on the normative bands (over time, with
  stance shaded, where the trial holds no full cycle), and the hip's adduction torque;
* ``drives.csv``, ``drives.png``: the demand against each drive's envelope (with an actuator set): the joint's
  torque plus the drive's own reflected rotor inertia times the acceleration and its reducer friction.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..util.resources import JOINT_NAMES
from ..util.writing import save_figure, write_json, write_text
from .moments import TrialMoments
from .normative import SAGITTAL, band_share, gait_cycles, normative_bands

__all__ = ["write_moments", "moments_csv"]


def moments_csv(result: TrialMoments) -> str:
    """``moments.csv``'s text: ``t``, ``tau1`` .. ``tau7``.

    Parameters
    ----------
    result : TrialMoments

    Returns
    -------
    str
    """
    header = ",".join(["t", *(f"tau{i + 1}" for i in range(len(JOINT_NAMES)))])
    rows = np.column_stack([result.t, result.tau])
    return "\n".join([header, *(",".join(f"{x:.9g}" for x in row) for row in rows)]) + "\n"


def _figure(result: TrialMoments, mass_kg: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bands = normative_bands("Free")
    cycles = gait_cycles(result.t, result.stance)
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    panels = [*SAGITTAL.items(), ("hip_adduction", (None, 0))]
    for ax, (joint, (_, i)) in zip(axes.flat, panels):
        tau = result.tau[:, i] / mass_kg
        if cycles:
            for k, (a, b) in enumerate(cycles):
                keep = (result.t >= a) & (result.t <= b)
                ax.plot(100 * (result.t[keep] - a) / (b - a), tau[keep], color="C0", label="trial" if k == 0 else None)
            if joint in bands:
                band = bands[joint]
                ax.fill_between(band.cycle_pct, band.mean - band.sd, band.mean + band.sd, color="0.8",
                                label="Schwartz 2008, free speed, +-1 SD")
                ax.plot(band.cycle_pct, band.mean, color="0.4", linewidth=0.8)
            ax.set_xlabel("% of the gait cycle (heel strike to heel strike)")
        else:
            ax.plot(result.t, tau, color="C0", label="trial")
            ax.fill_between(result.t, 0, 1, where=result.stance, transform=ax.get_xaxis_transform(), color="C1",
                            alpha=0.12, label="stance")
            ax.set_xlabel("t, s (no full gait cycle: no normative band)")
        ax.axhline(0.0, color="k", linewidth=0.5)
        ax.set_title(f"{joint} torque")
        ax.set_ylabel("N m / kg")
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def write_moments(result: TrialMoments, folder: str | Path, robot, actuators=None, extra: dict | None = None) -> list[Path]:
    """Write the module docstring's files into ``folder`` (created).

    Parameters
    ----------
    result : TrialMoments
        :func:`exo_pin.stance.moments.trial_moments`'s.
    folder : str or Path
        The output folder.
    robot : Robot
        The leg the moments are of (its subject and coefficient set go into ``moments.json``).
    actuators : ActuatorSet, optional
        The drives to judge against the trial (``drives.csv``, ``drives.png``); None: no drives.
    extra : dict, optional
        More entries for ``moments.json``.

    Returns
    -------
    list of Path
        The files written.
    """
    from ..motion.labfiles import write_mot

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    mass = robot.subject.mass_kg
    written = [write_text(folder / "moments.csv", moments_csv(result)),
               write_mot(result.t, result.tau, folder / "moments.sto", names=[f"{j}_moment" for j in JOINT_NAMES],
                         in_degrees=False)]
    summary = result.summary()
    for phase in summary["phases"].values():
        for key in ("peak_abs_torque_nm", "rms_torque_nm", "peak_abs_power_w"):
            phase[key] = dict(zip(JOINT_NAMES, phase[key]))
    doc = {"subject": {"height_m": robot.subject.height_m, "mass_kg": mass},
           "coefficients": str(robot.anthropometry.coefficients),
           **result.about, "stance_threshold_n": 20.0, **summary,
           "normative": band_share(result.t, result.tau, result.stance, mass)}
    if actuators is not None:
        from ..leg.actuators import paper_armature
        from .envelope import drive_demand, plot_drive_demand

        # what the drive delivers: the joint's torque and its own reflected inertia and reducer friction
        own = actuators.known_terms(result.qd, result.qdd) + paper_armature() * result.qdd
        if np.any(robot.model.armature):  # a leg loaded with rotor inertia already holds part of it
            own = own - robot.model.armature * result.qdd
        demand = drive_demand(result.t, result.tau + own, result.qd, actuators)
        rows = demand.table()
        keys = list(rows[0]) if rows else []
        lines = [",".join(keys)] + [",".join(str(r[k]) for k in keys) for r in rows]
        written.append(write_text(folder / "drives.csv", "\n".join(lines) + "\n"))
        plot_drive_demand(demand, folder / "drives.png")
        written.append(folder / "drives.png")
        doc["drives"] = {"actuators": actuators.name, "demand": "the joint torque plus the drive's own reflected "
                         "rotor inertia times the acceleration and its reducer friction", **demand.summary()}
    doc.update(extra or {})
    written.append(write_json(folder / "moments.json", doc))
    _figure(result, mass, folder / "moments.png")
    written.append(folder / "moments.png")
    return written
