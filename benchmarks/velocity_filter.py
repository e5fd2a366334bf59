"""The velocity estimate's corner against tracking error and torque: the sweep behind DEFAULT_VELOCITY_FILTER_HZ.

    python benchmarks/velocity_filter.py --corners 100,200,300,400,inf

Default subject, the default actuators, ``walking:fast`` (3 s), the digital loop at 1 kHz with its
defaults but the corner, every controller designed for that loop. Prints, per corner and controller,
the worst joint's maximum |error| (deg) and the largest peak torque over the motion's own
inverse-dynamics peak (joints under 1 N m counted against 1 N m).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from exo_pin.sampling import Sampling


def main() -> None:
    from exo_pin.controllers import make_controller
    from exo_pin.leg.model import load_subject
    from exo_pin.motion.spec import reference_from_spec
    from exo_pin.networks import resolve
    from exo_pin.sampling import DigitalLoop
    from exo_pin.sim.simulator import Plant, simulate
    from exo_pin.util.report import markdown_table

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--corners", default="100,200,300,400,inf", help="Hz, comma-separated (inf: unfiltered)")
    ap.add_argument("--controllers", default="ctc,hybrid,adaptive,pd_gravity")
    ap.add_argument("--trajectory", default="walking:fast:3")
    args = ap.parse_args()
    robot = load_subject(geometry=False, actuators="default")
    traj = reference_from_spec(args.trajectory, 1000.0, subject=robot.subject)
    net = resolve("lagrangian")
    rows = []
    for text in args.corners.split(","):
        corner = math.inf if text.strip() == "inf" else float(text)
        loop = DigitalLoop(velocity_filter_hz=corner)
        row = [text.strip()]
        for name in args.controllers.split(","):
            ctl = make_controller(name, robot, sampling=Sampling(digital=loop), **({"net": net} if name == "hybrid" else {}))
            m = simulate(ctl, Plant(robot), traj, sampling=Sampling(digital=loop, scheme="zoh")).metrics()
            ratio = max(np.array(m["peak_abs_torque_nm"]) / np.maximum(1.0, m["reference_ideal_peak_nm"]))
            row.append(f"{max(m['max_abs_error_deg']):.3f} / {ratio:.2f}")
        rows.append(row)
        print(f"corner {text}: done", flush=True)
    print(markdown_table(["corner (Hz)"] + [f"{c}: max error (deg) / peak over ideal" for c in args.controllers.split(",")],
                         rows))


if __name__ == "__main__":
    main()
