"""Every controller on OpenSim's walking trial with the leg on the ground (issue 36, in progress).

    python benchmarks/stance_control.py [FOLDER] [--digital] [--human-share S]

FOLDER holds OpenSim's gait10dof18musc walking trial (default ``../shared/gait/opensim``). The plant carries the
trial's ground reaction and pelvis motion (`exo-pin track --grf`); each controller runs with each
``--grf-sensing`` (none, insole, exact), continuous without drives, or ``--digital`` with the default drives. Per
run: the worst joint's maximum error (deg), the largest peak torque over the motion's own inverse dynamics with the
load (over the joints whose ideal peak passes 1 N m), and with drives the time at the envelope and the largest
unmet torque. The subject is the trial's (72.6 kg, 1.80 m, `winter` with the model's hip centre).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from exo_pin.cli import main as exo_pin

CONTROLLERS = ("ctc", "mrctc", "smc", "adaptive", "lqr", "hybrid", "pd", "pd_gravity")
SENSING = ("none", "insole", "exact")


def run(folder: Path, out: Path, controller: str, sensing: str, digital: bool, share: float) -> dict:
    argv = ["track", "--controller", controller, "--trajectory", str(folder / "subject01_walk_IK.mot"), "--grf",
            str(folder / "subject01_walk_grf.xml"), "--model", str(folder / "subject01.osim"), "--height-m", "1.80",
            "--mass-kg", "72.6", "--coefficients", "winter", "--limits", "warn", "--grf-sensing", sensing,
            "--human-share", str(share), "--output", str(out)] + (["--digital"] if digital else [])
    exo_pin(argv)
    return json.loads((out / "metrics.json").read_text())


def cell(m: dict) -> str:
    if m["diverged"]:
        return "diverged"
    ratio = max(p / i for p, i in zip(m["peak_abs_torque_nm"], m["reference_ideal_peak_nm"]) if i > 1.0)
    text = f"{max(m['max_abs_error_deg']):.3g} deg, x{ratio:.2f}"
    if "saturated_s" in m:
        text += f", {max(m['saturated_s']):.2f} s at the envelope, {max(m['unmet_torque_nm']):.0f} N m unmet"
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", default=str(Path(__file__).resolve().parents[2] / "shared/gait/opensim"))
    ap.add_argument("--digital", action="store_true")
    ap.add_argument("--human-share", type=float, default=0.0)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for ctl in CONTROLLERS:
            cells = [cell(run(Path(args.folder), Path(tmp) / f"{ctl}_{s}", ctl, s, args.digital, args.human_share))
                     for s in SENSING]
            rows.append(f"| {ctl} | " + " | ".join(cells) + " |")
    setting = "digital, default drives" if args.digital else "continuous, no drives"
    print(f"OpenSim walking under stance, {setting}, wearer's share {args.human_share:g}: worst maximum error, "
          "peak torque over the motion's own (with the load)\n")
    print("| controller | " + " | ".join(f"sensing {s}" for s in SENSING) + " |\n|---|" + "---|" * len(SENSING))
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
