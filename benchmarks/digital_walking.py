"""Every controller on walking in the digital setting beside the paper's: the issue-23 table of docs/results.md.

    python benchmarks/digital_walking.py --output digital_walking

For each held-out subject, each motion and each controller: the paper's continuous setting (no
actuators, implicit scheme, the common tuning) at 1 kHz, and the digital setting (the default
actuators, the firmware loop of exo_pin.sampling with its defaults, every controller designed for it)
at each of ``--rates``: exactly what ``exo-pin track`` runs without and with ``--digital``. Writes
``results.json`` (every run's metrics) and ``results.md`` (the worst joint's maximum |error|, the
peak torque over the motion's own inverse-dynamics peak, and digital over continuous error).
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from exo_pin.sampling import Sampling

MOTIONS = ("walking:slow:4", "walking:fast:4", "normative:1000:4", "normative:1001:4", "normative:1002:4", "random:1:4")
CONTROLLERS = ("hybrid", "ctc", "mrctc", "smc", "adaptive", "lqr", "pd", "pd_gravity")


def one(job: tuple) -> dict:
    """One run: (subject (in, lb), motion, controller, setting ('continuous' or a rate in Hz))."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    from exo_pin.controllers import make_controller
    from exo_pin.leg.model import load_subject
    from exo_pin.leg.subject import Subject
    from exo_pin.motion.spec import reference_from_spec
    from exo_pin.networks import resolve
    from exo_pin.sampling import DigitalLoop
    from exo_pin.sim.simulator import Plant, simulate

    (h, w), motion, name, setting, actuators = job
    subject = Subject.from_imperial(h, w)
    digital = None if setting == "continuous" else DigitalLoop()
    rate = 1000.0 if digital is None else float(setting)
    robot = load_subject(subject, geometry=False, actuators=actuators if digital is not None else None)
    opts = {"net": resolve("lagrangian")} if name == "hybrid" else {}
    ctl = make_controller(name, robot, sampling=Sampling(rate, digital), **opts)
    traj = reference_from_spec(motion, rate, subject=subject)
    res = simulate(ctl, Plant(robot), traj, sampling=Sampling(rate, digital, scheme="implicit" if digital is None else "zoh"))
    m = res.metrics()
    keep = ("max_abs_error_deg", "rms_error_deg", "peak_abs_torque_nm", "reference_ideal_peak_nm", "diverged", "message",
            "velocity_estimate_rms_error_rad_s")
    return {"subject": f"{h:g}:{w:g}", "motion": motion, "controller": name, "setting": setting,
            **{k: m[k] for k in keep if k in m}}


def table(rows: list[dict], rates: list[str]) -> str:
    from exo_pin.util.report import markdown_table

    by = {(r["subject"], r["motion"], r["controller"], r["setting"]): r for r in rows}
    head = ["subject", "motion", "controller", "continuous (deg)"]
    for rate in rates:
        head += [f"digital {rate} Hz (deg)", f"peak / ideal {rate} Hz", f"digital / continuous {rate} Hz"]
    out = []
    for (s, mo, c, st), r in by.items():
        if st != "continuous":
            continue
        cont = max(r["max_abs_error_deg"])
        line = [s, mo, c, "diverged" if r["diverged"] else f"{cont:.4g}"]
        for rate in rates:
            d = by[(s, mo, c, rate)]
            err = max(d["max_abs_error_deg"])
            ratio = max(p / max(i, 1.0) for p, i in zip(d["peak_abs_torque_nm"], d["reference_ideal_peak_nm"]))
            line += ["diverged" if d["diverged"] else f"{err:.4g}", f"{ratio:.2f}",
                     "-" if d["diverged"] or r["diverged"] else f"{err / cont:.3g}"]
        out.append(line)
    return markdown_table(head, out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--output", required=True)
    ap.add_argument("--subjects", default="65:195,72:155", help="HEIGHT_IN:WEIGHT_LB pairs (default the held-out two)")
    ap.add_argument("--motions", default=",".join(MOTIONS))
    ap.add_argument("--controllers", default=",".join(CONTROLLERS))
    ap.add_argument("--rates", default="1000,500", help="the digital loop's rates, Hz")
    ap.add_argument("--actuators", default="default", help="the digital setting's actuator set (default, or a YAML file)")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    subjects = [tuple(float(x) for x in p.split(":")) for p in args.subjects.split(",")]
    rates = [r.strip() for r in args.rates.split(",")]
    jobs = [(s, m, c, st, args.actuators) for s in subjects for m in args.motions.split(",") for c in args.controllers.split(",")
            for st in ["continuous", *rates]]
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    with ProcessPoolExecutor(args.jobs) as pool:
        for i, r in enumerate(pool.map(one, jobs), 1):
            rows.append(r)
            err = "diverged" if r["diverged"] else f"{max(r['max_abs_error_deg']):.4g} deg"
            print(f"[{i}/{len(jobs)}] {r['subject']} {r['motion']} {r['controller']} {r['setting']}: {err}", flush=True)
    (out / "results.json").write_text(json.dumps(rows, indent=1))
    text = table(rows, rates)
    (out / "results.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
