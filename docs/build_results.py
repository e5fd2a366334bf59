"""Regenerate docs/results.md (and docs/comparison/) by running every command it shows.

    python docs/build_results.py --work /tmp/exo_pin_results

Each section of the page is the output of the commands printed above it, run here in order in
``--work`` (the training set takes about 2 GB and a few minutes); nothing in the page is typed by
hand except the prose, and the prose's numbers are computed from the same outputs. About 20
minutes on 2 cores, 10 with ``--no-lm-adam``. ``--reuse`` keeps stores that
already exist in ``--work`` (for iterating on the page, not for publishing it).
"""

from __future__ import annotations

import argparse
import json
import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
EXO = [sys.executable, "-m", "exo_pin.cli"]
QUIET = {"generate", "compare", "anova", "bench", "demo"}  # the subcommands that take --no-progress

HELD_OUT = {
    "subject_65_195": "generate --heights-in 65 --weights-lb 195 --output ho_65_195.zarr",
    "subject_72_155": "generate --heights-in 72 --weights-lb 155 --output ho_72_155.zarr",
    "speeds_15_45_85": "generate --speeds-deg-s 15,45,85 --heights-in 70 --weights-lb 170 --output ho_speeds.zarr",
    "gait": "generate --modes '' --gait-motions 6 --seed 1000 --heights-in 60,70 --weights-lb 150,200 "
            "--output ho_gait.zarr",
}


class Runner:
    """Runs commands in the work folder, records them (as the page shows them) and their wall time."""

    def __init__(self, work: Path, reuse: bool) -> None:
        self.work, self.reuse = work, reuse
        self.seconds: dict[str, float] = {}

    def exo(self, text: str, creates: str | None = None) -> str:
        """``exo-pin TEXT`` in the work folder; its stdout. With --reuse, skipped if ``creates`` exists."""
        label = "exo-pin " + text
        if creates and self.reuse and (self.work / creates).exists() and self._log(label).exists():
            print(f"build_results: reusing {creates}", file=sys.stderr)
            saved = json.loads(self._log(label).read_text())
            self.seconds[label] = saved["seconds"]
            return saved["stdout"]
        if creates:
            shutil.rmtree(self.work / creates, ignore_errors=True)
        quiet = ["--no-progress"] if text.split()[0] in QUIET else []
        return self.run(EXO + shlex.split(text) + quiet, label)

    def _log(self, label: str) -> Path:
        return self.work / "logs" / (re.sub(r"[^\w.-]+", "_", label)[:120] + ".json")

    def run(self, argv: list[str], label: str, cwd: Path | None = None) -> str:
        print(f"build_results: {label}", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        res = subprocess.run(argv, cwd=cwd or self.work, capture_output=True, text=True)
        self.seconds[label] = time.perf_counter() - t0
        if res.returncode != 0:
            sys.exit(f"build_results: `{label}` failed ({res.returncode}):\n{res.stdout[-2000:]}\n{res.stderr[-3000:]}")
        self._log(label).parent.mkdir(exist_ok=True)
        self._log(label).write_text(json.dumps({"seconds": self.seconds[label], "stdout": res.stdout}))
        return res.stdout


def fence(*commands: str) -> str:
    return "```\n" + "\n".join(commands) + "\n```\n"


def report_sections(md: str) -> dict[str, str]:
    """``## heading`` -> body of a Markdown report."""
    out, name = {}, None
    for line in md.splitlines():
        if line.startswith("## "):
            name = line[3:].strip()
            out[name] = []
        elif name is not None:
            out[name].append(line)
    return {k: "\n".join(v).strip() + "\n" for k, v in out.items()}


def machine() -> str:
    from exo_pin.bench import machine_info

    m = machine_info()
    return f"{m['cpu']}, {m['cores']} cores, Python {m['python']}"


def section_model(r: Runner) -> str:
    out = r.exo("demo --output demo", creates="demo")
    lines = out.splitlines()
    start = next(i for i, s in enumerate(lines) if s.startswith("subject "))
    stop = next(i for i, s in enumerate(lines) if s.startswith("ankle height")) + 1
    eig = next(s.strip() for s in lines if "smallest eigenvalue of M" in s)
    summary = json.loads((r.work / "demo" / "summary.json").read_text())
    return (
        "## The model\n\n" + fence("exo-pin demo --output demo")
        + "\nThe default subject's anthropometry (eqs 15-35, `paper` coefficients; inertias are principal "
          "moments about each COM in the link's axes, the long axis z for thigh and shank and x for the foot):\n\n"
        + fence(*lines[start:stop])
        + f"\nAnd the armature at Table 1's hip gimbal: {eig}. The whole demo took "
          f"{r.seconds['exo-pin demo --output demo']:.0f} s here; it wrote `demo/summary.json` "
          f"({len(summary)} entries) and the comparison below for this subject.\n"
    )


def section_training_set(r: Runner) -> str:
    cmd = "generate --grid paper --output paper.zarr"
    r.exo(cmd, creates="paper.zarr")
    import zarr

    root = zarr.open_group(str(r.work / "paper.zarr"), mode="r")
    s = dict(root.attrs)["summary"]
    secs = r.seconds.get("exo-pin " + cmd)
    size = sum(f.stat().st_size for f in (r.work / "paper.zarr").rglob("*") if f.is_file())
    from exo_pin.dataset.stats import correlation_table
    from exo_pin.report import markdown_table

    corr = np.array([[np.nan if v is None else v for v in row] for row in root.attrs["correlation"]], dtype=float)
    rows = [["rows", f"{s['rows']:,} (paper: {s['paper_samples']:,})"],
            ["wall time, whole grid" if secs else "wall time", f"{secs:.0f} s ({s['rows'] / secs:,.0f} samples/s)"
             if secs else "(reused store)"],
            ["CTC max tracking error over all runs, joints 1-7 (deg)",
             ", ".join(f"{v:.2g}" for v in s["max_tracking_error_deg"])],
            ["RMS of CTC labels minus ideal `rnea(q_d, qd_d, qdd_d) + f(qd_d)`, worst run (N m)",
             ", ".join(f"{v:.2g}" for v in s["labels_minus_ideal_rms_nm"])],
            ["diverged runs", s["diverged_runs"]],
            ["store on disk", f"{size / 1e9:.2f} GB"]]
    from exo_pin.features import LEG

    blocks = LEG.slices()
    acc = np.abs(corr[blocks["qdd"]]).max()
    j7 = np.abs(corr[blocks["subject"], LEG.nv - 1]).max()
    bench = r.run([sys.executable, "-m", "pytest", "benchmarks/test_bench_generate.py", "--benchmark-only", "-s", "-q",
                   "-p", "no:cacheprovider"], "python -m pytest benchmarks/test_bench_generate.py --benchmark-only -s",
                  cwd=ROOT)
    ratio = next((s.strip() for s in bench.splitlines() if s.strip().startswith("batched")), "(no ratio printed)")
    return (
        "## Training set\n\n" + fence("exo-pin " + cmd) + "\n" + markdown_table(["", ""], rows) + "\n\n"
        "The paper's correlation analysis (Pearson r of every input with every torque over the whole set, printed "
        f"by the same command): accelerations correlate weakly (|r| at most {acc:.2f}); joint 7's torque with height "
        f"and mass at most |r| = {j7:.3f}.\n\n" + correlation_table(corr) + "\n\n"
        "The batched loop (`RobotStack`, one `pin.rnea` and one `pin.aba` call for all subjects) against a per-sample "
        "Python loop over `pin.rnea`/`pin.aba`, one core, one process:\n\n"
        + fence("python -m pytest benchmarks/test_bench_generate.py --benchmark-only -s") + "\n" + ratio + "\n"
    )


def section_network(r: Runner, lm_adam: bool) -> str:
    from exo_pin.network import load_pretrained
    from exo_pin.training_run import metrics_table

    for cmd in HELD_OUT.values():
        r.exo(cmd, creates=cmd.split()[-1])
    evals = " ".join(f"--eval {n}={c.split()[-1]}" for n, c in HELD_OUT.items())
    cmd = f"evaluate --test paper.zarr {evals} --output network.json"
    r.exo(cmd)
    res = json.loads((r.work / "network.json").read_text())["metrics"]
    _, meta = load_pretrained()
    lineage = [step["command"] for step in meta["parent"]["lineage"]]
    test = res["test"]["nmse"]
    ok = [j for j, v in test.items() if v <= 0.005]
    gait = res["gait"]["nmse"]
    text = (
        "## Network\n\nThe shipped network (`exo_pin/pretrained`, `load_pretrained()`), scored on the paper grid's "
        "test split and on held-out sets (subjects that are not grid points, speeds that are not Table 2's, gait-family "
        "motions with other seeds), 200,000 rows each:\n\n"
        + fence(*("exo-pin " + c for c in HELD_OUT.values()), "exo-pin " + cmd)
        + "\nNormalised MSE (MSE over the variance of each set's own torques) per joint:\n\n"
        + metrics_table(res, "nmse") + "\n\nRMSE per joint, N m:\n\n" + metrics_table(res, "rmse_nm") + "\n\n"
        f"On the test split {len(ok)} of 7 joints are at or below NMSE 0.005 ({', '.join(ok) or 'none'}). The gait "
        f"family's NMSE ({min(gait.values()):.2g}-{max(gait.values()):.2g}) says the network, trained on Table 2's "
        "range-of-motion movements at up to 100 deg/s, does not predict gait-speed motions at all.\n\n"
        "It was trained by these commands (its `model.json` records each step's tensor SHA-256 and the data set's "
        f"configuration hash `{meta['trained_on']['config_sha256'][:16]}...`):\n\n"
        + fence(*lineage) + "\n"
    )
    if lm_adam:
        out = r.run([sys.executable, str(ROOT / "benchmarks" / "compare_lm_adam.py"), "--data", "paper.zarr",
                     "--budget", "300"], "python benchmarks/compare_lm_adam.py --data paper.zarr --budget 300")
        text += ("**LM on the paper's downsample against Adam on the full set**, from the same initialisation and "
                 "scalers, 300 s each, NMSE on 100,000 test rows:\n\n"
                 + fence("python benchmarks/compare_lm_adam.py --data paper.zarr --budget 300") + "\n" + out.strip() + "\n")
    return text


WALK_SUBJECTS = ((65, 195), (72, 155))
WALK_MOTIONS = ("walking:slow", "walking:fast", "normative:1000", "normative:1001", "normative:1002")
WALK_RUNS = (("hybrid", "paper"), ("hybrid", "wide"), ("pd_gravity", None))


def section_walking(r: Runner) -> tuple[str, list[dict]]:
    """The hybrid on walking: the real classes and three normative motions, both held-out subjects."""
    from exo_pin.report import markdown_table

    rows, records = [], []
    shown = ("for S in 65:195 72:155; do for M in walking:slow walking:fast normative:1000 normative:1001 "
             "normative:1002; do\n  exo-pin track --controller hybrid --network paper --trajectory $M "
             "--height-in ${S%:*} --weight-lb ${S#*:} --output walk/$S/$M/hybrid_paper\n"
             "  exo-pin track --controller hybrid --network wide ... --output walk/$S/$M/hybrid_wide\n"
             "  exo-pin track --controller pd_gravity ... --output walk/$S/$M/pd_gravity\ndone; done")
    for h, w in WALK_SUBJECTS:
        for motion in WALK_MOTIONS:
            m = {}
            for ctl, net in WALK_RUNS:
                name = f"{ctl}_{net}" if net else ctl
                out = f"walk/{h}_{w}/{motion.replace(':', '_')}/{name}"
                text = (f"track --controller {ctl} {'--network ' + net + ' ' if net else ''}--trajectory {motion} "
                        f"--height-in {h} --weight-lb {w} --output {out}")
                r.exo(text, creates=out)
                m[name] = json.loads((r.work / out / "metrics.json").read_text())
            worst = {k: max(v["max_abs_error_deg"]) for k, v in m.items()}
            share = {k: (v["feedback_rms_share"][1], v["feedback_rms_share"][3]) for k, v in m.items() if k != "pd_gravity"}
            records.append({"subject": f"{h} in / {w} lb", "motion": motion, "worst_max_error_deg": worst,
                            "pd_share_hip_knee": share})
            rows.append([f"{h} in / {w} lb", motion,
                         f"{share['hybrid_paper'][0]:.2f} / {share['hybrid_paper'][1]:.2f}",
                         f"{share['hybrid_wide'][0]:.2f} / {share['hybrid_wide'][1]:.2f}",
                         worst["hybrid_paper"], worst["hybrid_wide"], worst["pd_gravity"],
                         worst["hybrid_paper"] / worst["pd_gravity"], worst["hybrid_wide"] / worst["pd_gravity"]])
    table = markdown_table(["subject", "motion", "PD share, paper (hip / knee flexion)", "PD share, wide",
                            "max error, hybrid paper (deg)", "hybrid wide", "pd_gravity", "paper / pd_gravity",
                            "wide / pd_gravity"], rows)
    wide_share = max(max(x["pd_share_hip_knee"]["hybrid_wide"]) for x in records)
    paper_share = max(max(x["pd_share_hip_knee"]["hybrid_paper"]) for x in records)
    wide_ratio = max(x["worst_max_error_deg"]["hybrid_wide"] / x["worst_max_error_deg"]["pd_gravity"] for x in records)
    paper_ratio = max(x["worst_max_error_deg"]["hybrid_paper"] / x["worst_max_error_deg"]["pd_gravity"] for x in records)
    text = ("## The hybrid on walking\n\nThe two real speed classes and three normative-family motions (seeds the "
            "training never saw), scaled to each held-out subject's leg, 1 kHz, implicit scheme; the same PD (Kp 3000, "
            "Kv 250) with the shipped paper network, with the wide network, and with gravity compensation only "
            "(`pd_gravity`). *PD share* is the RMS of the feedback torque over the RMS of the total torque "
            "(`feedback_rms_share` in `metrics.json`); *max error* is the worst joint's maximum |error|.\n\n"
            + fence(shown) + "\n" + table + "\n\n"
            f"Worst case over the ten runs: the PD supplies at most {wide_share:.2f} of the hip and knee flexion torque "
            f"with the wide network and {paper_share:.2f} with the paper network; the hybrid's maximum error is at most "
            f"{wide_ratio:.2f} (wide) and {paper_ratio:.2f} (paper) of `pd_gravity`'s.\n")
    return text, records


def section_comparison(r: Runner) -> tuple[str, dict]:
    out = DOCS / "comparison"
    if not (r.reuse and (out / "results.json").exists() and r._log("exo-pin compare --output docs/comparison").exists()):
        shutil.rmtree(out, ignore_errors=True)
        r.run(EXO + ["compare", "--output", str(out), "--no-progress"], "exo-pin compare --output docs/comparison", cwd=ROOT)
    shutil.rmtree(out / "runs", ignore_errors=True)  # per-run time series: 80 MB, not committed
    sections = report_sections((out / "report.md").read_text())
    results = json.loads((out / "results.json").read_text())
    return sections, results


def comparison_text(sections: dict, results: dict) -> str:
    from exo_pin.paper import TABLES_6_7

    runs = results["runs"]
    lines = []
    for mode, (label, paper) in TABLES_6_7.items():
        ours = runs[mode]["hybrid"]["max_abs_error_deg"]
        pdg = runs[mode]["pd_gravity"]["max_abs_error_deg"]
        at_or_below = [j + 1 for j in range(7) if ours[j] <= paper["hybrid"][j]]
        better = [j + 1 for j in range(7) if ours[j] < pdg[j]]
        missed = [j for j in range(1, 8) if j not in at_or_below]
        lines.append(f"- {label} ({mode}): the hybrid's maximum error is at or below the paper's hybrid row on "
                     f"{len(at_or_below)} of 7 joints" + (f" (not on joint {', '.join(map(str, missed))})" if missed else "")
                     + f", and below `pd_gravity`'s on {len(better)} of 7.")
    heads = [h for h in sections if "Table 6" in h or "Table 7" in h]
    body = "".join(f"### {h}\n\n{sections[h]}\n" for h in heads)
    return ("## Tables 6 and 7\n\n" + fence("exo-pin compare --output docs/comparison")
            + "\nDefault subject, both movements at 100 deg/s (the paper does not say which speed), 1 kHz, implicit "
              "scheme, one plant for all. The folder (report, results.json, figures) is committed without its "
              "per-run time series.\n\n" + "\n".join(lines) + "\n\n" + body)


def section_anova(r: Runner) -> str:
    r.exo("anova --output anova", creates="anova")
    md = (r.work / "anova" / "anova.md").read_text()
    a = json.loads((r.work / "anova" / "anova.json").read_text())
    eta = [t["columns"]["SS"] / t["total"]["SS"] for key in ("table4_weight", "table5_height") for t in a[key]]
    p5 = [t["columns"]["p"] for t in a["table5_height"]]
    flat = [j + 1 for j, p in enumerate(p5) if p > 0.05]
    intro, rest = md.split("## ", 1)
    summary = "## " + rest.split("\n## ", 1)[0]
    return ("## ANOVA\n\n" + fence("exo-pin anova --output anova") + "\n" + intro.split("\n", 1)[1].strip() + "\n\n"
            + summary.replace("## ", "### ", 1).strip() + "\n\n"
            "The same command writes the per-joint Tables 4 and 5 and the two-way tables (`anova/anova.md`). The paper "
            "reports F = 0 and p = 1 on every joint; here the subject's size matters, as physics says it must, but little: "
            f"weight or height explains at most {100 * max(eta):.1f} % of the error's variance (eta^2), and height alone "
            f"at {a['fixed_weight_lb']:g} lb has no significant effect (p > 0.05) on joint(s) "
            f"{', '.join(map(str, flat)) or 'none'}. Consecutive samples of a run are autocorrelated, so the p-values are "
            "not to be taken literally (the paper's design, kept for comparison).\n")


def section_bench(r: Runner) -> str:
    r.exo("bench --output bench", creates="bench")
    md = (r.work / "bench" / "bench.md").read_text()
    res = json.loads((r.work / "bench" / "bench.json").read_text())
    t = res["per_tick_us"]
    ra = res["ratios"]
    big = max(ra["rnea_in_parallel_over_best_network"], key=lambda b: int(b))
    crossover = [int(b) for b, x in ra["rnea_in_parallel_over_best_network"].items() if x > 1]
    text = (
        f"- Per control tick the network does not reduce the computation on a CPU: the fused compiled network costs "
        f"{ra['fast_numba_over_rnea']:.2f} times a full `pin.rnea` ({t['fast_numba']:.3g} against {t['rnea']:.3g} us), "
        f"torch eager {ra['torch_eager_over_rnea']:.0f} times. The hybrid tick is {ra['hybrid_tick_over_ctc_tick']:.2f} "
        f"of our CTC tick, because the CTC tick also evaluates the Stribeck friction through numpy.\n"
        f"- Batched, the best network path beats `rneaInParallel` per sample from B = {min(crossover) if crossover else 'never'}"
        f" up; at B = {big} it is {ra['rnea_in_parallel_over_best_network'][big]:.1f} times faster. That serves data "
        "generation and Monte Carlo studies, not one robot's control loop, which needs one sample per tick.\n"
    )
    return "## Benchmarks\n\n" + fence("exo-pin bench --output bench") + "\n" + md.strip() + "\n\n" + text


def write_readme_summary(r: Runner, comparison: dict) -> None:
    """The README's "Results in short", between its markers, from the same outputs."""
    import zarr

    from exo_pin.paper import TABLES_6_7

    s = dict(zarr.open_group(str(r.work / "paper.zarr"), mode="r").attrs)["summary"]
    secs = r.seconds.get("exo-pin generate --grid paper --output paper.zarr")
    net = json.loads((r.work / "network.json").read_text())["metrics"]
    bench = json.loads((r.work / "bench" / "bench.json").read_text())["ratios"]
    test, gait = net["test"]["nmse"], net["gait"]["nmse"]
    held = [v for k, m in net.items() if k.startswith("subject_") for v in m["nmse"].values()]
    runs = comparison["runs"]
    rows = []
    for mode, (label, paper) in TABLES_6_7.items():
        ours = runs[mode]["hybrid"]["max_abs_error_deg"]
        pdg = runs[mode]["pd_gravity"]["max_abs_error_deg"]
        n_ok = sum(o <= p for o, p in zip(ours, paper["hybrid"]))
        factor = min(p / o for o, p in zip(ours, pdg) if o > 0)
        rows.append(f"{label}: at or below the paper's hybrid row on {n_ok} of 7 joints, at least "
                    f"{factor:.1f} times below `pd_gravity` on every joint")
    b = bench["rnea_in_parallel_over_best_network"]
    big = max(b, key=lambda k: int(k))
    demo_s = r.seconds.get("exo-pin demo --output demo")
    text = "\n".join([
        f"- `exo-pin generate --grid paper --output paper.zarr`: {s['rows']:,} rows (the paper: "
        f"{s['paper_samples']:,})" + (f" in {secs / 60:.0f} minutes" if secs else "")
        + f"; CTC labels track within {max(s['max_tracking_error_deg']):.2g} deg on every run.",
        f"- `exo-pin evaluate` (the shipped network): NMSE {min(test.values()):.2g}-{max(test.values()):.2g} per joint "
        f"on the grid's test split, {min(held):.2g}-{max(held):.2g} on two held-out subjects, "
        f"{min(gait.values()):.2g}-{max(gait.values()):.2g} on gait-speed motions it never saw.",
        "- `exo-pin compare`, maximum error of the hybrid: " + "; ".join(rows) + ".",
        f"- `exo-pin bench`: the hybrid's tick costs {bench['hybrid_tick_over_ctc_tick']:.2f} of a CTC tick; "
        f"one fused network call costs {bench['fast_numba_over_rnea']:.1f} `pin.rnea` calls; batched at "
        f"B = {big}, the network is {b[big]:.1f} times faster per sample than `rneaInParallel`.",
        f"- `exo-pin demo`: {demo_s / 60:.1f} minutes here." if demo_s else "",
    ]).strip()
    readme = (ROOT / "README.md").read_text()
    a, z = "<!-- results-summary -->", "<!-- /results-summary -->"
    head, rest = readme.split(a, 1)
    tail = rest.split(z, 1)[1]
    (ROOT / "README.md").write_text(f"{head}{a}\n{text}\n{z}{tail}", encoding="utf-8")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, required=True, help="scratch folder for stores and outputs")
    ap.add_argument("--reuse", action="store_true", help="keep stores that exist (not for publishing)")
    ap.add_argument("--no-lm-adam", action="store_true", help="skip the 10-minute LM against Adam comparison")
    args = ap.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    r = Runner(args.work.resolve(), args.reuse)
    t0 = time.perf_counter()
    parts = [section_model(r), section_training_set(r), section_network(r, not args.no_lm_adam)]
    sections, results = section_comparison(r)
    parts.append(comparison_text(sections, results))
    rob = next((h for h in sections if h.lower().startswith("robustness")), None)
    stab = next((h for h in sections if h.lower().startswith("stability")), None)
    if rob:
        parts.append("## Robustness\n\nFrom the same command, simultaneous movement: the worst joint's maximum |error|, "
                     "deg. The controllers keep the nominal model while the plant changes (mass +-20 %; sensor noise "
                     "1e-4 rad and 1e-3 rad/s; the URDF's torque limits; subjects that are not grid points):\n\n"
                     + sections[rob])
    if stab:
        parts.append("## Stability\n\nFrom the same command:\n\n" + sections[stab])
    parts += [section_anova(r), section_bench(r)]
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    head = ("# Results\n\nEvery number on this page was produced by the command shown above it, run by "
            f"`python docs/build_results.py` at commit `{commit}` on {machine()} "
            f"({(time.perf_counter() - t0) / 60:.0f} minutes in all). Absolute times on a shared machine are noisy; "
            "compare ratios measured in one run. Sections: " + ", ".join(
                f"[{p.splitlines()[0][3:]}](#{p.splitlines()[0][3:].lower().replace(' ', '-')})" for p in parts) + ".\n\n")
    (DOCS / "results.md").write_text(head + "\n".join(parts), encoding="utf-8")
    write_readme_summary(r, results)
    print(f"build_results: wrote {DOCS / 'results.md'}", file=sys.stderr)


if __name__ == "__main__":
    main()
