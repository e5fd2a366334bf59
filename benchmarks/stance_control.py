"""Every controller with the leg on the ground (issue 36): docs/results.md, section "Stance control".

    python benchmarks/stance_control.py [FOLDER] [--seconds S] [--quick]

Runs, each as `exo-pin track` would (the same library calls; the CLI's defaults: `paper` coefficients, the shipped
network, 1 kHz, the implicit scheme, or `--digital` with the default drives):

* the motions: the built-in walking (`walking:slow`, `walking:fast`, S seconds, `--stance`: the normative stance) for
  both held-out subjects (65 in / 195 lb and 72 in / 155 lb), and OpenSim's walking trial in FOLDER (default
  ``../shared/gait/opensim``: `subject01_walk_IK.mot` with its ground reaction, `--grf`) for its own subject
  (1.80 m, 72.6 kg, `winter` with the model's hip centre: its ground reaction sits under that subject's foot only);
* every controller with each `--grf-sensing` (none, insole with the 50 Hz residual observer, exact), continuous
  (no drives) and digital (the default drives); then `--human-share 0.5` with the insole; then, for the hybrid,
  what each known term buys (the insole's wrench, the IMU's pelvis, the observer, alone and together).

Per run: the worst joint's maximum error (deg), the torque's peak and RMS over the motion's own inverse dynamics
with the load (per joint, over the joints whose ideal peak passes 1 N m), and with drives the time at the envelope
and the largest unmet torque per joint. `--quick`: one held-out subject, 2 s walks (a smoke run).
"""

from __future__ import annotations

import argparse
import os
import sys
from functools import partial
from pathlib import Path

import numpy as np

from exo_pin.leg.subject import HELD_OUT_SUBJECTS, Subject

CONTROLLERS = ("ctc", "mrctc", "smc", "adaptive", "lqr", "hybrid", "pd", "pd_gravity")
SENSING = ("none", "insole", "exact")
JOINTS = ("hip add", "hip flex", "hip rot", "knee", "knee rot", "ankle", "ankle inv")
TERMS = (("none", "none", 0.0, ()), ("IMU pelvis", "insole", 0.0, ("pelvis",)),
         ("insole wrench", "insole", 0.0, ("wrench",)), ("wrench + pelvis", "insole", 0.0, ("wrench", "pelvis")),
         ("observer", "none", 50.0, ()), ("pelvis + observer", "insole", 50.0, ("pelvis",)),
         ("wrench + pelvis + observer (insole)", "insole", 50.0, ("wrench", "pelvis")), ("exact", "exact", 0.0, ()))


def motions(folder: Path, seconds: float, quick: bool) -> list[tuple[str, Subject, str, dict]]:
    """(label, subject, reference spec, load spec) of every motion."""
    held = HELD_OUT_SUBJECTS[:1] if quick else HELD_OUT_SUBJECTS
    out = [(f"walking:{c} {h:g} in/{w:g} lb", Subject.from_imperial(h, w), f"walking:{c}:{seconds:g}", {"stance": c})
           for h, w in held for c in ("slow", "fast")]
    ik = folder / "subject01_walk_IK.mot"
    if ik.exists():
        out.append(("OpenSim walk (its subject)", Subject(height_m=1.80, mass_kg=72.6), str(ik),
                    {"grf": folder / "subject01_walk_grf.xml", "model": folder / "subject01.osim"}))
    return out


def run(motion: tuple, controller: str, sensing: str, digital: bool, share: float = 0.0,
        observer_hz: float | None = None, terms=("wrench", "pelvis")) -> dict:
    """One run, as `exo-pin track` makes it; the numbers of a table cell."""
    from exo_pin.cli.options import load_reference
    from exo_pin.controllers import make_controller, network_for
    from exo_pin.leg.model import load_subject
    from exo_pin.motion.walking import leg_length_m
    from exo_pin.sampling import DigitalLoop, Sampling
    from exo_pin.sim.sensing import load_aware
    from exo_pin.sim.simulator import Plant, simulate
    from exo_pin.stance.moments import trial_load
    from exo_pin.stance.walking_load import walking_stance

    _, subject, spec, how = motion
    sampling = Sampling(1000.0, DigitalLoop()) if digital else Sampling(1000.0)
    coefficients = "winter" if "grf" in how else "paper"
    robot = load_subject(subject, coefficients, geometry=False, actuators="default" if digital else None)
    traj = load_reference(spec, 1000.0, subject, check_limits=False, announce=False)
    if "grf" in how:
        _, load, _ = trial_load(robot, spec, how["grf"], how["model"], lowpass_hz=None)
    else:
        load = walking_stance(robot, traj, how["stance"], subject.mass_kg, leg_length_m(subject.height_m))
    plant = Plant(robot, load=load, human_share=share)
    ctl = make_controller(controller, robot, sampling=sampling, net=network_for((controller,), None))
    ctl = load_aware(ctl, plant, traj, 1000.0, sensing, observer_hz=observer_hz, terms=terms,
                     delay_ticks=sampling.delay_ticks)
    res = simulate(ctl, plant, traj, sampling)
    m = res.metrics()
    ideal, tau = res.tau_ideal, res.tau
    big = np.abs(ideal).max(axis=0) > 1.0
    rms = lambda x: np.sqrt(np.mean(x ** 2, axis=0))  # noqa: E731
    return {"err": max(m["max_abs_error_deg"]), "diverged": m["diverged"],
            "peak": np.where(big, np.abs(tau).max(axis=0) / np.maximum(np.abs(ideal).max(axis=0), 1e-9), np.nan),
            "rms": np.where(big, rms(tau) / np.maximum(rms(ideal), 1e-9), np.nan),
            "sat": np.array(m["saturated_s"]), "unmet": np.array(m["unmet_torque_nm"])}


def _pool(jobs: list) -> list:
    from exo_pin.studies.parallel import run_jobs

    return run_jobs(jobs, workers=min(2, os.cpu_count() or 1))


def _err(c: dict) -> str:
    return "diverged" if c["diverged"] else f"{c['err']:.2g}"


def _cell(c: dict, digital: bool) -> str:
    text = _err(c)
    if digital and not c["diverged"] and c["sat"].max() > 0:
        j = int(np.argmax(c["sat"]))
        text += f" ({JOINTS[j]} {c['sat'][j]:.2f} s, {c['unmet'].max():.0f} N m unmet)"
    return text


def sensing_tables(ms: list, digital: bool, share: float = 0.0) -> tuple[str, dict]:
    """One table: rows the controllers, a column per motion, each cell none / insole / exact."""
    keys = [(i, ctl, s) for i in range(len(ms)) for ctl in CONTROLLERS for s in SENSING]
    cells = dict(zip(keys, _pool([partial(run, ms[i], ctl, s, digital, share) for i, ctl, s in keys])))
    head = "| controller | " + " | ".join(m[0] for m in ms) + " |\n|---|" + "---|" * len(ms)
    rows = [f"| {ctl} | " + " | ".join(" / ".join(_cell(cells[(i, ctl, s)], digital) for s in SENSING)
                                       for i in range(len(ms))) + " |" for ctl in CONTROLLERS]
    return head + "\n" + "\n".join(rows), cells


def share_table(ms: list, digital: bool, base: dict) -> str:
    """The insole runs with the wearer's share 0.5 beside share 0: error and the longest time at the envelope."""
    keys = [(i, ctl) for i in range(len(ms)) for ctl in CONTROLLERS]
    half = dict(zip(keys, _pool([partial(run, ms[i], ctl, "insole", digital, 0.5) for i, ctl in keys])))
    head = "| controller | " + " | ".join(m[0] for m in ms) + " |\n|---|" + "---|" * len(ms)

    def cell(a: dict, b: dict) -> str:
        text = f"{_err(b)} (share 0: {_err(a)})"
        if digital:
            text += f"; at the envelope {b['sat'].max():.2f} s (share 0: {a['sat'].max():.2f} s)"
        return text
    rows = [f"| {ctl} | " + " | ".join(cell(base[(i, ctl, "insole")], half[(i, ctl)]) for i in range(len(ms))) + " |"
            for ctl in CONTROLLERS]
    return head + "\n" + "\n".join(rows)


def torque_table(ms: list, cells: dict, i: int) -> str:
    """Per joint, peak / RMS torque over the motion's own inverse dynamics with the load (insole, continuous)."""
    head = "| controller | " + " | ".join(JOINTS) + " |\n|---|" + "---|" * len(JOINTS)
    rows = []
    for ctl in CONTROLLERS:
        c = cells[(i, ctl, "insole")]
        rows.append(f"| {ctl} | " + " | ".join("-" if np.isnan(p) else f"{p:.2f} / {r:.2f}"
                                               for p, r in zip(c["peak"], c["rms"])) + " |")
    return f"{ms[i][0]}, `--grf-sensing insole`, continuous: peak / RMS ratio per joint\n\n" + head + "\n" + "\n".join(rows)


def terms_table(ms: list) -> str:
    """The hybrid with each combination of known terms: worst error and the largest peak ratio."""
    keys = [(i, k) for i in range(len(ms)) for k in range(len(TERMS))]
    cells = dict(zip(keys, _pool([partial(run, ms[i], "hybrid", TERMS[k][1], False, 0.0, TERMS[k][2], TERMS[k][3])
                                  for i, k in keys])))
    head = "| known terms | " + " | ".join(m[0] for m in ms) + " |\n|---|" + "---|" * len(ms)
    rows = [f"| {TERMS[k][0]} | " + " | ".join(f"{_err(cells[(i, k)])} deg, x{np.nanmax(cells[(i, k)]['peak']):.2f}"
                                                for i in range(len(ms))) + " |" for k in range(len(TERMS))]
    return head + "\n" + "\n".join(rows)


def tick_table() -> str:
    """The known terms' tick beside the controller's own and one RNEA, timed side by side in this process (the leg,
    :mod:`exo_pin.studies.stance_bench`; ``bench.json`` holds the same cases)."""
    import pinocchio as pin

    from exo_pin.controllers import make_controller, network_for
    from exo_pin.controllers.base import Reference
    from exo_pin.leg.model import load_subject
    from exo_pin.studies.bench import time_us
    from exo_pin.studies.stance_bench import stance_tick_cases

    leg = load_subject(geometry=False)
    net = network_for(("hybrid",), None)
    q, v = leg.neutral() + 0.01, np.full(leg.nv, 0.05)
    ref, data = Reference(leg.neutral(), np.zeros(leg.nv), np.zeros(leg.nv)), leg.create_data()
    alone = {name: make_controller(name, leg, net=net) for name in ("ctc", "hybrid")}
    cases = {"rnea": lambda: pin.rnea(leg.model, data, q, v, v),
             **{f"{n}_tick": (lambda c=c: c.compute(0.0, q, v, ref)) for n, c in alone.items()},
             **stance_tick_cases(leg, {n: make_controller(n, leg, net=net) for n in ("ctc", "hybrid")})}
    t = {name: time_us(fn) for name, fn in cases.items()}
    rows = [f"| {n} | {t[f'{n}_tick']:.2f} | {t[f'{n}_stance_tick']:.2f} | "
            f"{(t[f'{n}_stance_tick'] - t[f'{n}_tick']) / t['rnea']:.1f} |" for n in ("ctc", "hybrid")]
    return (f"One RNEA: {t['rnea']:.2f} us.\n\n| controller | tick alone (us) | with the insole's terms and the observer (us) "
            "| extra, in RNEAs |\n|---|---|---|---|\n" + "\n".join(rows))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", default=str(Path(__file__).resolve().parents[2] / "shared/gait/opensim"))
    ap.add_argument("--seconds", type=float, default=4.0, help="length of the walking runs (default 4 s)")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    ms = motions(Path(args.folder), 2.0 if args.quick else args.seconds, args.quick)
    print("### Continuous (no drives): worst joint's maximum error, deg, sensing none / insole / exact\n")
    continuous, cells = sensing_tables(ms, False)
    print(continuous + "\n", flush=True)
    print("### Digital (the default drives, 1 kHz): worst maximum error, deg, none / insole / exact; where a drive "
          "saturates, the joint longest at its envelope and the largest unmet torque\n")
    digital, dcells = sensing_tables(ms, True)
    print(digital + "\n", flush=True)
    print("### The wearer's share 0.5 (`--human-share 0.5`, insole): continuous\n")
    print(share_table(ms, False, cells) + "\n", flush=True)
    print("### The wearer's share 0.5, digital\n")
    print(share_table(ms, True, dcells) + "\n", flush=True)
    print("### Torques against the motion's own inverse dynamics with the load\n")
    for i in range(len(ms)):
        print(torque_table(ms, cells, i) + "\n", flush=True)
    print("### What each known term buys the hybrid (continuous): worst maximum error, largest peak ratio\n")
    print(terms_table(ms) + "\n", flush=True)
    print("### The stance tick (compute and advance, the leg under a steady stance load)\n")
    print(tick_table(), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
