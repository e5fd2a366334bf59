"""Regenerate docs/results.md (and docs/comparison/) by running every command it shows.

    python docs/build_results.py --work /tmp/exo_pin_results

Each section of the page is the output of the commands printed above it, run here in order in
``--work`` (the training set takes about 2 GB and a few minutes); nothing in the page is typed by
hand except the prose, and the prose's numbers are computed from the same outputs. About an hour
on 2 cores (33 minutes at commit 1658322 with ``--no-lm-adam``, before the Lagrangian section's
23). ``--reuse`` keeps stores that already exist in ``--work`` (for iterating on the page, not for
publishing it); ``--only lagrangian`` rebuilds that section alone and splices it into the page.
"""

from __future__ import annotations

import argparse
import json
import math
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

TRAIN_STORE = ("generate --grid paper --gait normative:40 --gait random:20 --states 2000000 --downsample 10 "
               "--output train.zarr")
NETWORKS = {"paper": "paper", "wide": "wide", "paper-grid": "exo_pin/pretrained/paper-grid"}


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
    from exo_pin.studies.bench import machine_info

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
    from exo_pin.util.report import markdown_table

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


def section_networks(r: Runner, lm_adam: bool) -> tuple[str, dict]:
    from exo_pin.networks.checkpoint import PRETRAINED_DIR
    from exo_pin.training.recipes import RECIPES
    from exo_pin.training.run import metrics_table

    r.exo(TRAIN_STORE, creates="train.zarr")
    r.exo("evalsets --output evalsets", creates="evalsets")
    scores, cmds = {}, []
    for name, net in NETWORKS.items():
        norm = " --normaliser train.zarr" if name == "paper-grid" else ""  # it predates the recorded normaliser
        net_arg = str(PRETRAINED_DIR / "paper-grid") if name == "paper-grid" else net
        cmd = f"evaluate --network {net_arg} --test train.zarr --eval evalsets{norm} --output net_{name}.json"
        r.exo(cmd)
        cmds.append("exo-pin " + cmd.replace(net_arg, net))
        scores[name] = json.loads((r.work / f"net_{name}.json").read_text())["metrics"]
    metas = {n: json.loads((PRETRAINED_DIR / n / "model.json").read_text()) for n in RECIPES}
    var = metas["paper"]["nmse_normaliser"]["torque_variance"]
    timing = []
    for meta in metas.values():
        sec = meta["reproduce"]["seconds"]
        timing.append([f"`{meta['reproduce']['command']}`", f"{sec['generate_s'] / 60:.1f}", f"{sec['evalsets_s'] / 60:.1f}",
                       f"{sec['train_s'] / 60:.1f}", f"{sec['total_s'] / 60:.1f}", meta["architecture"]["n_parameters"],
                       meta["history"]["stop_reason"]])
    from exo_pin.util.report import markdown_table

    text = ("## Networks\n\nThe two shipped networks, both trained on one store (Table 2's grid, 40 normative and 20 "
            "random gait motions per subject, 2,000,000 random states, tenfold downsample), each made by one command; "
            "the wall times below were measured on this machine when the shipped files were made (they are in each "
            "`model.json`, `reproduce.seconds`; a second recipe in the same `--work` reuses the store, so its generate "
            "stage is short):\n\n"
            + fence(*(f"exo-pin reproduce {n} --work work/" for n in RECIPES)) + "\n"
            + markdown_table(["command", "generate (min)", "evalsets (min)", "train (min)", "total (min)", "weights",
                              "stopped"], timing) + "\n\n"
            "Scored here on the store's test split and on the held-out sets (subjects 65 in / 195 lb and 72 in / 155 lb; "
            "normative and random gait with seeds the training never saw; the two real walking classes), 200,000 rows "
            "each at most:\n\n" + fence("exo-pin " + TRAIN_STORE, "exo-pin evalsets --output evalsets", *cmds)
            + "\nNMSE is each joint's MSE over the variance of that joint's torque on the paper grid's test split ("
            + ", ".join(f"{v:.3g}" for v in var) + " N^2 m^2 for joints 1-7): one normaliser per joint for every set.\n\n")
    for name in NETWORKS:
        text += (f"**{name}** ({'shipped' if name in RECIPES else 'the earlier paper-grid-only network'}), NMSE:\n\n"
                 + metrics_table(scores[name], "nmse") + "\n\nRMSE, N m:\n\n" + metrics_table(scores[name], "rmse_nm")
                 + "\n\n")
    if lm_adam:
        out = r.run([sys.executable, str(ROOT / "benchmarks" / "compare_lm_adam.py"), "--data", "paper.zarr",
                     "--budget", "300"], "python benchmarks/compare_lm_adam.py --data paper.zarr --budget 300")
        text += ("**LM on the paper's downsample against Adam on the full set**, from the same initialisation and "
                 "scalers, 300 s each, NMSE (by each set's own variance) on 100,000 test rows of the paper grid:\n\n"
                 + fence("python benchmarks/compare_lm_adam.py --data paper.zarr --budget 300") + "\n" + out.strip() + "\n")
    return text, scores


WALK_SUBJECTS = ((65, 195), (72, 155))
WALK_MOTIONS = ("walking:slow", "walking:fast", "normative:1000", "normative:1001", "normative:1002")
WALK_RUNS = (("hybrid", "paper"), ("hybrid", "wide"), ("pd_gravity", None))


def track_metrics(r: Runner, folder: str, subjects, motions, runs) -> dict:
    """``metrics.json`` of ``exo-pin track`` for every subject, motion and (controller, network) of ``runs``,
    run in ``folder/H_W/MOTION/NAME``: ``{(h, w, motion): {name: metrics}}``."""
    out = {}
    for h, w in subjects:
        for motion in motions:
            m = {}
            for ctl, net in runs:
                name = f"{ctl}_{net}" if net else ctl
                o = f"{folder}/{h}_{w}/{motion.replace(':', '_')}/{name}"
                r.exo(f"track --controller {ctl} {'--network ' + net + ' ' if net else ''}--trajectory {motion} "
                      f"--height-in {h} --weight-lb {w} --output {o}", creates=o)
                m[name] = json.loads((r.work / o / "metrics.json").read_text())
            out[(h, w, motion)] = m
    return out


def section_walking(r: Runner) -> tuple[str, list[dict]]:
    """The hybrid on walking: the real classes and three normative motions, both held-out subjects."""
    from exo_pin.util.report import markdown_table

    rows, records = [], []
    shown = ("for S in 65:195 72:155; do for M in walking:slow walking:fast normative:1000 normative:1001 "
             "normative:1002; do\n  exo-pin track --controller hybrid --network paper --trajectory $M "
             "--height-in ${S%:*} --weight-lb ${S#*:} --output walk/$S/$M/hybrid_paper\n"
             "  exo-pin track --controller hybrid --network wide ... --output walk/$S/$M/hybrid_wide\n"
             "  exo-pin track --controller pd_gravity ... --output walk/$S/$M/pd_gravity\ndone; done")
    for (h, w, motion), m in track_metrics(r, "walk", WALK_SUBJECTS, WALK_MOTIONS, WALK_RUNS).items():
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


BASELINE_SUBJECTS = ((66, 185), (73, 225))
BASELINE_MOTIONS = ("walking:slow", "walking:fast", "gait:1")
GAIT_SWEEP = tuple(f"gait:{k}" for k in range(6))


def section_baselines_walking(r: Runner) -> tuple[str, dict]:
    """Every controller on the two real walking classes and a gait motion, two subjects off the grid;
    adaptive and sliding mode on more gait seeds."""
    from exo_pin.controllers import CONTROLLERS
    from exo_pin.util.report import markdown_table

    def worst(out):
        m = json.loads((r.work / out / "metrics.json").read_text())
        return f"diverged at {m['duration_s']:.3g} s" if m["diverged"] else m["max_abs_error_deg"], m

    rows, summary = [], {"max": {}, "diverged": []}
    for h, w in BASELINE_SUBJECTS:
        for motion in BASELINE_MOTIONS:
            for ctl in CONTROLLERS:
                out = f"base/{h}_{w}/{motion.replace(':', '_')}/{ctl}"
                r.exo(f"track --controller {ctl} --trajectory {motion} --height-in {h} --weight-lb {w} --output {out}",
                      creates=out)
                err, m = worst(out)
                if isinstance(err, str):
                    summary["diverged"].append(f"{ctl} on {motion} ({h}/{w}): {err}")
                    rows.append([f"{h} / {w}", motion, ctl, err] + [""] * 6)
                    continue
                summary["max"][ctl] = max(summary["max"].get(ctl, 0.0), max(err))
                rows.append([f"{h} / {w}", motion, ctl, *err])
    sweep_rows = []
    for h, w in BASELINE_SUBJECTS:
        for motion in GAIT_SWEEP:
            row = [f"{h} / {w}", motion]
            for ctl in ("adaptive", "smc", "ctc", "lqr"):
                out = f"base/{h}_{w}/sweep_{motion.replace(':', '_')}/{ctl}"
                r.exo(f"track --controller {ctl} --trajectory {motion}:5 --height-in {h} --weight-lb {w} --output {out}",
                      creates=out)
                err, _ = worst(out)
                row.append(err if isinstance(err, str) else max(err))
            sweep_rows.append(row)
    shown = ("for S in 66:185 73:225; do for M in walking:slow walking:fast gait:1; do for C in "
             + " ".join(CONTROLLERS) + "; do\n  exo-pin track --controller $C --trajectory $M --height-in ${S%:*} "
             "--weight-lb ${S#*:} --output base/$S/$M/$C\ndone; done; done")
    sweep = ("for S in 66:185 73:225; do for K in 0 1 2 3 4 5; do for C in adaptive smc ctc lqr; do\n"
             "  exo-pin track --controller $C --trajectory gait:$K:5 --height-in ${S%:*} --weight-lb ${S#*:} "
             "--output base/$S/sweep_gait_$K/$C\ndone; done; done")
    mx = summary["max"]
    text = ("## Every controller on walking\n\nThe two real speed classes (`walking:slow`, `walking:fast`: the "
            "normative curves at each class's stride period, 5 s, scaled to the subject's leg) and a random gait-speed "
            "motion (`gait:1`, 10 s, up to 480 deg/s), for two subjects off Table 2's grid; every controller with the "
            "comparison's common tuning, 1 kHz, implicit scheme, nominal plant. Maximum |error| per joint, deg:\n\n"
            + fence(shown) + "\n"
            + markdown_table(["subject (in / lb)", "motion", "controller", *[f"joint {j}" for j in range(1, 8)]], rows)
            + "\n\n"
            + ("No run diverged. " if not summary["diverged"] else "Diverged: " + "; ".join(summary["diverged"]) + ". ")
            + "Worst joint over the six runs: " + ", ".join(f"`{c}` {v:.3g} deg" for c, v in mx.items()) + ".\n\n"
            "Adaptive control, sliding mode, CTC and LQR on six random gait motions (5 s each; `gait:4` and `gait:5` "
            "reach 800 deg/s and 23,000 deg/s^2, running rather than walking), worst joint's maximum |error|, deg:\n\n"
            + fence(sweep) + "\n"
            + markdown_table(["subject (in / lb)", "motion", "adaptive", "smc", "ctc", "lqr"], sweep_rows) + "\n")
    return text, summary


def section_adaptive_long(r: Runner) -> str:
    """Adaptive control on 60 s of walking under the robustness scenarios, with its estimate."""
    parts, cmds = [], []
    for h, w in BASELINE_SUBJECTS:
        out = f"adaptive60_{h}_{w}"
        cmd = (f"compare --controllers adaptive --modes walking --walking-seconds 60 --height-in {h} --weight-lb {w} "
               f"--no-plots --output {out}")
        r.exo(cmd, creates=out)
        cmds.append("exo-pin " + cmd)
        sec = report_sections((r.work / out / "report.md").read_text())
        for head in sec:
            if head.lower().startswith("robustness, walking"):
                parts.append(f"### {h} in / {w} lb: {head[len('Robustness, '):]}\n\n{sec[head]}")
    return ("## Adaptive control on 60 s of walking\n\nThe robustness scenarios (plant mass +-20 %, sensor noise 1e-4 rad "
            "and 1e-3 rad/s, torque limits, held-out subjects) on 60 s of each walking class; under each table, the "
            "estimate's relative distance from the plant's parameters and whether it stayed a physically consistent "
            "body (its time series: `param_error` and `mass_hat*` in each run's `timeseries.csv`):\n\n"
            + fence(*cmds) + "\n" + "\n".join(parts))


def section_comparison(r: Runner) -> tuple[str, dict]:
    out = DOCS / "comparison"
    if not (r.reuse and (out / "results.json").exists() and r._log("exo-pin compare --output docs/comparison").exists()):
        shutil.rmtree(out, ignore_errors=True)
        r.run(EXO + ["compare", "--output", str(out), "--no-progress"], "exo-pin compare --output docs/comparison", cwd=ROOT)
    shutil.rmtree(out / "runs", ignore_errors=True)  # per-run time series: 80 MB, not committed
    sections = report_sections((out / "report.md").read_text())
    results = json.loads((out / "results.json").read_text())
    return sections, results


def hybrid_networks_text(r: Runner, results: dict) -> tuple[str, dict]:
    """The hybrid's Tables 6-7 rows with each shipped network and paper-grid (main before them); also
    returns each network's comparison runs (the default's are ``results``'s)."""
    from exo_pin.networks.checkpoint import DEFAULT_NETWORK, PRETRAINED_DIR, SHIPPED
    from exo_pin.paper import TABLES_6_7
    from exo_pin.util.report import markdown_table

    rows, cmds = [], []
    names = (*SHIPPED, "paper-grid")
    runs = {DEFAULT_NETWORK: results["runs"]}
    for name in names:
        if name == DEFAULT_NETWORK:
            continue
        net = str(PRETRAINED_DIR / name) if name == "paper-grid" else name
        cmd = (f"compare --controllers hybrid --modes sequential,simultaneous --network {net} --no-robustness --no-plots "
               f"--output cmp_{name}")
        r.exo(cmd, creates=f"cmp_{name}")
        cmds.append("exo-pin " + cmd.replace(str(PRETRAINED_DIR), "exo_pin/pretrained"))
        runs[name] = json.loads((r.work / f"cmp_{name}" / "results.json").read_text())["runs"]
    worse = []
    for mode, (label, paper) in TABLES_6_7.items():
        base = runs["paper-grid"][mode]["hybrid"]["max_abs_error_deg"]
        for name in names:
            ours = runs[name][mode]["hybrid"]["max_abs_error_deg"]
            rows.append([label, name, *ours])
            if name != "paper-grid":
                worse += [f"{name} on {label} joint {j + 1} ({o:.3g} against {b:.3g})"
                          for j, (o, b) in enumerate(zip(ours, base)) if o > b * 1.0001]
        rows.append([label, "paper (printed)", *paper["hybrid"]])
    text = ("### The hybrid with each network\n\nThe hybrid's maximum |error| (deg) on Fig 10's movements with each "
            f"shipped network ({DEFAULT_NETWORK}, the default: the comparison above) and the paper-grid network that main "
            "shipped before them:\n\n" + fence(*cmds) + "\n"
            + markdown_table(["table", "network", *[f"joint {j}" for j in range(1, 8)]], rows) + "\n\n"
            + ("Worse than the paper-grid network: " + "; ".join(worse) + ".\n" if worse else
               "No shipped network is worse than the paper-grid network on any joint.\n"))
    return text, runs


def comparison_text(sections: dict, results: dict) -> str:
    from exo_pin.networks.checkpoint import DEFAULT_NETWORK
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
    walk = [h for h in sections if h.lower().startswith("walking")]
    body = "".join(f"### {h}\n\n{sections[h]}\n" for h in heads)
    body += "".join(f"### {h}\n\n{sections[h]}\n" for h in walk)
    return ("## Tables 6 and 7\n\n" + fence("exo-pin compare --output docs/comparison")
            + "\nDefault subject, both movements at 100 deg/s (the paper does not say which speed), and the normative "
              "walking curves of the slow and the fast class (5 s each), 1 kHz, implicit scheme, one plant for all, "
              f"the hybrid with the default shipped network ({DEFAULT_NETWORK}). The folder (report, results.json, "
              "figures) is committed "
              "without its per-run time series.\n\n" + "\n".join(lines) + "\n\n" + body)


LAG_MOTIONS = ("walking:slow", "walking:fast", "normative:1000", "normative:1001", "normative:1002", "gait:1000",
               "gait:1001", "gait:1002")
LAG_RUNS = (("hybrid", "lagrangian"), ("hybrid", "paper"), ("hybrid", "wide"), ("pd_gravity", None))
SLOW_STORE = "generate --grid paper --states 500000 --states-max-speed 100 --downsample 10 --output slow.zarr"
EXTRAP_TRAIN = ("--epochs 1000 --time-limit {t} --lr 3e-3 --batch-size 2048 --family-weight states=0.5 "
                "--eval evalsets --no-progress")
HIP_KNEE = ("tau2", "tau4")  # hip and knee flexion (docs/conventions.md)


def section_lagrangian(r: Runner, extrap_seconds: int = 480, scores: dict | None = None,
                       network_runs: dict | None = None) -> tuple[str, dict]:
    """Issue 14's must-show: the Lagrangian model's NMSE beside the wide MLP's, its extrapolation beyond the
    training speeds, the hybrid with it on walking, its Tables 6-7 rows, and its tick (bench).

    ``scores``, ``network_runs``: the full build's :func:`section_networks` scores and
    :func:`hybrid_networks_text` comparison runs; this section then uses their store, evaluation
    sets, wide scores, Tables 6-7 runs and the build's bench. None when it is built alone (``--only``).
    """
    from exo_pin.networks.checkpoint import PRETRAINED_DIR
    from exo_pin.paper import TABLES_6_7
    from exo_pin.training.run import metrics_table
    from exo_pin.util.report import markdown_table

    out: dict = {}
    alone = scores is None
    if alone:
        r.exo(TRAIN_STORE, creates="train.zarr")
        r.exo("evalsets --output evalsets", creates="evalsets")
    scores = {} if alone else {"wide": scores["wide"]}
    for name in ("lagrangian", "wide") if alone else ("lagrangian",):
        r.exo(f"evaluate --network {name} --test train.zarr --eval evalsets --output net_{name}.json")
        scores[name] = json.loads((r.work / f"net_{name}.json").read_text())["metrics"]
    metas = {n: json.loads((PRETRAINED_DIR / n / "model.json").read_text()) for n in ("lagrangian", "wide")}
    sets = [k for k in scores["lagrangian"] if k != "test"]
    over = [(k, j, v) for k in sets for j, v in scores["lagrangian"][k]["nmse"].items() if v > 0.01]
    out["nmse_over_0.01"] = over
    text = ("## The Lagrangian model\n\nBeyond the paper (`exo_pin.networks.lagrangian`, guide: *The Lagrangian model*): one "
            "softplus trunk over (sin q, cos q, subject) gives the Cholesky factor of M and a potential V; the torque is "
            "the Euler-Lagrange equation with learned eqs 41-43 friction. Shipped as `--network lagrangian`, made by\n\n"
            + fence("exo-pin reproduce lagrangian --work work/") + "\n"
            + markdown_table(["network", "weights", "train (min)", "reproduce total (min)", "stopped"],
                             [[n, m["architecture"]["n_parameters"], f"{m['reproduce']['seconds']['train_s'] / 60:.1f}",
                               f"{m['reproduce']['seconds']['total_s'] / 60:.1f}", m["history"]["stop_reason"]]
                              for n, m in metas.items()]) + "\n\n"
            "### NMSE beside the wide MLP\n\nSame store, same held-out sets, about the same training wall time (above); "
            "NMSE as in *Networks* (each joint's MSE over its torque variance on the paper grid's test split):\n\n"
            + fence("exo-pin evaluate --network lagrangian --test train.zarr --eval evalsets --output net_lagrangian.json",
                    "exo-pin evaluate --network wide --test train.zarr --eval evalsets --output net_wide.json") + "\n"
            "**lagrangian**, NMSE:\n\n" + metrics_table(scores["lagrangian"], "nmse") + "\n\n"
            "**wide**, NMSE:\n\n" + metrics_table(scores["wide"], "nmse") + "\n\n"
            + ("Every held-out set's NMSE is at most 0.01 on every joint.\n\n" if not over else
               f"Above 0.01 on {len(over)} of {sum(len(scores['lagrangian'][k]['nmse']) for k in sets)} (set, joint) "
               "pairs: " + ", ".join(f"{k} {j} {v:.3g}" for k, j, v in over) + ".\n\n"))
    # extrapolation: both trained on slow data only, the same wall time, scored on the gait sets
    r.exo(SLOW_STORE, creates="slow.zarr")
    ext = {}
    cmds = []
    for name in ("lagrangian", "wide"):
        cmd = (f"train --data slow.zarr --model {name} " + EXTRAP_TRAIN.format(t=extrap_seconds)
               + f" --output extrap_{name}")
        r.exo(cmd, creates=f"extrap_{name}")
        cmds.append("exo-pin " + cmd)
        meta = json.loads((r.work / f"extrap_{name}" / "model.json").read_text())
        ext[name] = {"metrics": json.loads((r.work / f"extrap_{name}" / "metrics.json").read_text()),
                     "seconds": meta["train_seconds"], "epochs": len(meta["history"]["train"])}
    gait = [k for k in ext["lagrangian"]["metrics"] if k not in ("test", "paper")]
    erows, ratios = [], []
    for k in ["paper", *gait]:
        for j in HIP_KNEE:
            a, b = ext["lagrangian"]["metrics"][k]["nmse"][j], ext["wide"]["metrics"][k]["nmse"][j]
            erows.append([k, {"tau2": "hip flexion", "tau4": "knee flexion"}[j], a, b, a / b])
            if k in gait:
                ratios.append(a / b)
    out["extrapolation_ratio_max"] = max(ratios)
    out["extrapolation_ratio_min"] = min(ratios)
    hit = sum(x <= 1 / 3 for x in ratios)
    text += ("### Extrapolation beyond the training speeds\n\nBoth models trained only on data with joint speeds up to "
             "100 deg/s (Table 2's grid, whose speeds stop there, and 500,000 random states with speeds capped at "
             f"100 deg/s), each for the same {extrap_seconds} s of wall time (the cosine schedule anneals over that "
             "budget), then scored on the gait sets, whose speeds reach several hundred deg/s:\n\n"
             + fence("exo-pin " + SLOW_STORE, *cmds) + "\n"
             + markdown_table(["set", "joint", "NMSE, lagrangian", "NMSE, wide", "lagrangian / wide"], erows) + "\n\n"
             f"Trained for {ext['lagrangian']['seconds']:.0f} s ({ext['lagrangian']['epochs']} epochs) and "
             f"{ext['wide']['seconds']:.0f} s ({ext['wide']['epochs']} epochs). On the gait sets' hip and knee flexion the "
             f"Lagrangian model's NMSE is {min(ratios):.2g}-{max(ratios):.2g} of the MLP's; at most a third on {hit} of "
             f"{len(ratios)} (set, joint) pairs.\n\nAll joints, lagrangian:\n\n"
             + metrics_table(ext["lagrangian"]["metrics"], "nmse") + "\n\nAll joints, wide:\n\n"
             + metrics_table(ext["wide"]["metrics"], "nmse") + "\n\n")
    # the hybrid on walking with each shipped network
    shown = ("for S in 65:195 72:155; do for M in " + " ".join(LAG_MOTIONS) + "; do\n"
             "  exo-pin track --controller hybrid --network lagrangian --trajectory $M --height-in ${S%:*} "
             "--weight-lb ${S#*:} --output lag/$S/$M/hybrid_lagrangian\n"
             "  exo-pin track --controller hybrid --network paper ... --output lag/$S/$M/hybrid_paper  # and wide\n"
             "  exo-pin track --controller pd_gravity ... --output lag/$S/$M/pd_gravity\ndone; done")
    hrows, records = [], []
    for (h, w, motion), m in track_metrics(r, "lag", WALK_SUBJECTS, LAG_MOTIONS, LAG_RUNS).items():
        worst = {k: max(v["max_abs_error_deg"]) for k, v in m.items()}
        share = {k: (v["feedback_rms_share"][1], v["feedback_rms_share"][3]) for k, v in m.items() if k != "pd_gravity"}
        records.append({"subject": f"{h} in / {w} lb", "motion": motion, "worst": worst, "share": share})
        hrows.append([f"{h} in / {w} lb", motion, *(f"{share[f'hybrid_{n}'][0]:.2f} / {share[f'hybrid_{n}'][1]:.2f}"
                                                     for n in ("lagrangian", "paper", "wide")),
                      worst["hybrid_lagrangian"], worst["hybrid_paper"], worst["hybrid_wide"], worst["pd_gravity"],
                      worst["hybrid_lagrangian"] / worst["pd_gravity"]])
    nets = ("lagrangian", "paper", "wide")
    share_max = {n: max(max(x["share"][f"hybrid_{n}"]) for x in records) for n in nets}
    ratio_max = {n: max(x["worst"][f"hybrid_{n}"] / x["worst"]["pd_gravity"] for x in records) for n in nets}
    worst_all = {n: max(x["worst"][f"hybrid_{n}"] for x in records) for n in nets}
    wins = {n: sum(x["worst"][f"hybrid_{n}"] == min(x["worst"][f"hybrid_{k}"] for k in nets) for x in records)
            for n in nets}
    out.update(share_max=share_max, ratio_max=ratio_max, worst_all=worst_all, wins=wins)
    text += ("### The hybrid on walking with each network\n\nThe two real speed classes, three normative and three "
             "random gait motions (seeds the training never saw), both held-out subjects, 1 kHz, implicit scheme, PD Kp "
             "3000, Kv 250. *PD share*: RMS of the feedback torque over RMS of the total torque, hip / knee flexion; "
             "*max error*: the worst joint's maximum |error|, deg.\n\n" + fence(shown) + "\n"
             + markdown_table(["subject", "motion", "PD share, lagrangian", "PD share, paper", "PD share, wide",
                               "max error, lagrangian", "paper", "wide", "pd_gravity", "lagrangian / pd_gravity"], hrows)
             + "\n\nWorst case over the 16 runs, per network:\n\n"
             + markdown_table(["network", "PD share (hip, knee flexion), at most", "max error / pd_gravity's, at most",
                               "max error (deg), at most", "runs where it is the lowest of the three"],
                              [[n, share_max[n], ratio_max[n], worst_all[n], wins[n]] for n in nets]) + "\n\n")
    # Tables 6-7 with the lagrangian network beside the paper network
    tab = {} if alone else {k: network_runs[k] for k in ("lagrangian", "paper")}
    tcmds = []
    for name in ("lagrangian", "paper") if alone else ():
        cmd = (f"compare --controllers hybrid --modes sequential,simultaneous --network {name} --no-robustness "
               f"--no-plots --output cmp_lag_{name}")
        r.exo(cmd, creates=f"cmp_lag_{name}")
        tcmds.append("exo-pin " + cmd)
        tab[name] = json.loads((r.work / f"cmp_lag_{name}" / "results.json").read_text())["runs"]
    trows, worse = [], []
    for mode, (label, paper) in TABLES_6_7.items():
        a, b = tab["lagrangian"][mode]["hybrid"]["max_abs_error_deg"], tab["paper"][mode]["hybrid"]["max_abs_error_deg"]
        trows += [[label, "lagrangian", *a], [label, "paper network", *b], [label, "paper (printed)", *paper["hybrid"]]]
        worse += [f"{label} joint {j + 1} ({x:.3g} against {y:.3g})" for j, (x, y) in enumerate(zip(a, b)) if x > y]
    out["tables_worse"] = worse
    text += ("### Tables 6 and 7 with the Lagrangian network\n\nThe hybrid's maximum |error| (deg) on Fig 10's "
             "movements, default subject" + (":\n\n" + fence(*tcmds) + "\n" if tcmds else
                                              " (the runs of *The hybrid with each network*, above):\n\n")
             + markdown_table(["table", "network", *[f"joint {j}" for j in range(1, 8)]], trows) + "\n\n"
             + ("Worse than the paper network's hybrid on: " + "; ".join(worse) + ".\n\n" if worse else
                "No worse than the paper network's hybrid on any joint of either table.\n\n"))
    # the control tick
    if alone:
        r.exo("bench --output bench", creates="bench")
    res = json.loads((r.work / "bench" / "bench.json").read_text())
    out["tick_ratio"] = res["ratios"]["hybrid_lagrangian_tick_over_ctc_tick"]
    text += lagrangian_tick_text(res)
    return text, out


def lagrangian_tick_text(res: dict) -> str:
    """The Lagrangian section's *The control tick*, from one bench run."""
    t, ra = res["per_tick_us"], res["ratios"]
    return ("### The control tick\n\n" + fence("exo-pin bench --output bench") + "\n"
            f"In that one run (*Benchmarks*), the hybrid's tick with the Lagrangian network cost "
            f"{t['hybrid_lagrangian_tick']:.3g} us, {ra['hybrid_lagrangian_tick_over_rnea']:.1f} RNEAs (one forward "
            "directional derivative along qd and one reverse pass for the Euler-Lagrange torque), against the CTC "
            f"tick's {t['ctc_tick']:.3g} us: {ra['hybrid_lagrangian_tick_over_ctc_tick']:.2f} times (with the paper "
            f"network {ra['hybrid_tick_over_ctc_tick']:.2f}).\n")


RECORDING_CONTROLLERS = ("ctc", "hybrid", "mrctc", "smc", "adaptive", "lqr", "pd", "pd_gravity")


def section_recordings(r: Runner) -> tuple[str, str]:
    """Position-only files read back: derivative accuracy, CTC's torque against the motion's, and
    every controller on walking written at 200 and 30 Hz (issue 20). Returns (section, README line)."""
    import math

    import pinocchio as pin

    import exo_pin
    from exo_pin.motion.files import read_csv, write_csv
    from exo_pin.motion.trajectory import Trajectory
    from exo_pin.motion.walking import leg_length_m, walking_motion
    from exo_pin.util.report import markdown_table

    sys.path.insert(0, str(ROOT))
    from tests.test_recordings import MOTIONS, NOISE_DEG, RATES  # the suite's analytic motions, one definition

    robot = exo_pin.load_subject(exo_pin.Subject.from_imperial(70, 170))
    data = robot.model.createData()

    def ideal_peak(q, qd, qdd):
        return np.abs([pin.rnea(robot.model, data, a, b, c) + robot.friction.torque(b) for a, b, c in zip(q, qd, qdd)]).max(0)

    def rel(est, truth):
        return float((np.sqrt(np.mean((est - truth) ** 2, 0)) / np.sqrt(np.mean(truth ** 2, 0))).max())

    folder = r.work / "recordings"
    folder.mkdir(exist_ok=True)
    rows = []
    for motion, (fn, duration) in MOTIONS.items():
        fine = np.arange(int(duration * 1000) + 1) / 1000.0
        analytic = ideal_peak(*fn(fine))
        for rate in RATES:
            t = np.arange(int(round(duration * rate)) + 1) / rate
            q, qd, qdd = fn(t)
            for noisy in (False, True):
                measured = q + (math.radians(NOISE_DEG) * np.random.default_rng(0).standard_normal(q.shape) if noisy else 0)
                name = f"{motion}_{rate}hz{'_noise' if noisy else ''}"
                path = write_csv(Trajectory(t, measured, qd, qdd), folder / f"{name}.csv", derivatives=False)
                read = read_csv(path, progress=False)
                row = [motion, rate, f"{NOISE_DEG:g}" if noisy else "0", rel(read.qd, qd), rel(read.qdd, qdd)]
                if motion != "recording_60s" or rate <= 100:
                    out = f"recordings/runs/{name}/ctc"
                    r.exo(f"track --controller ctc --trajectory recordings/{name}.csv --output {out}", creates=out)
                    m = json.loads((r.work / out / "metrics.json").read_text())
                    ratio = np.array(m["peak_abs_torque_nm"]) / analytic
                    carrying = analytic >= 0.2 * analytic.max()
                    row += [f"{ratio.min():.3f} .. {ratio.max():.3f}", f"{ratio[carrying].max():.3f}",
                            float(np.abs(np.array(m["peak_abs_torque_nm"]) - analytic).max())]
                else:
                    row += ["not run (60,000 ticks)", "", ""]
                rows.append(row)
    table = markdown_table(["motion", "file rate (Hz)", "noise (deg)", "qd error", "qdd error",
                            "CTC peak / analytic peak, joints", "on the joints carrying the motion",
                            "largest excess (N m)"], rows)
    walk_rows, diffs = [], {200: 0.0, 30: 0.0}
    leg = leg_length_m(robot.subject.height_m)

    def worst_ratio(peak, analytic):
        return float((peak / np.maximum(analytic, 0.05 * analytic.max())).max())

    for cls in ("slow", "fast"):
        motion = walking_motion(cls, 6.0, leg_m=leg)
        analytic = ideal_peak(motion.q, motion.qd, motion.qdd)
        builtin = {}
        for ctl in RECORDING_CONTROLLERS:
            out = f"recordings/runs/walking_{cls}_builtin/{ctl}"
            r.exo(f"track --controller {ctl} --trajectory walking:{cls}:6 --output {out}", creates=out)
            builtin[ctl] = np.array(json.loads((r.work / out / "metrics.json").read_text())["peak_abs_torque_nm"])
        for rate in (200, 30):
            name = f"walking_{cls}_{rate}hz"
            write_csv(motion.resample(rate), folder / f"{name}.csv", derivatives=False)
            for ctl in RECORDING_CONTROLLERS:
                out = f"recordings/runs/{name}/{ctl}"
                r.exo(f"track --controller {ctl} --trajectory recordings/{name}.csv --output {out}", creates=out)
                m = json.loads((r.work / out / "metrics.json").read_text())
                peak = np.array(m["peak_abs_torque_nm"])
                diffs[rate] = max(diffs[rate], float(np.abs(peak - builtin[ctl]).max()))
                walk_rows.append([f"walking:{cls}", rate, ctl, max(m["max_abs_error_deg"]), peak[1],
                                  m["reference_ideal_peak_nm"][1], analytic[1], worst_ratio(peak, analytic),
                                  worst_ratio(builtin[ctl], analytic), float(np.abs(peak - builtin[ctl]).max())])
    walk_table = markdown_table(["motion", "file rate (Hz)", "controller", "worst max error (deg)",
                                 "peak hip flexion torque (N m)", "reference_ideal_peak_nm, hip flexion",
                                 "the motion's own, hip flexion", "worst joint's peak / the motion's",
                                 "the same, built-in reference", "largest peak difference from it (N m)"], walk_rows)
    exact = [row for row in rows if row[2] == "0" and row[6]]
    noisy = [row for row in rows if row[2] != "0" and row[6]]
    summary = (f"- Position-only recordings (30-1000 Hz): CTC's peak torque within "
               f"{100 * max(abs(float(x) - 1) for row in exact for x in row[5].split(' .. ')):.1f} % of the motion's own "
               f"inverse dynamics on exact files; with {NOISE_DEG:g} deg of noise within "
               f"{100 * max(float(row[6]) - 1 for row in noisy):.0f} % on the joints carrying the motion; walking written at "
               f"200 Hz gives every controller the torque peaks of the built-in reference to {diffs[200]:.2g} N m "
               "(before issue 20: 781 N m of hip flexion against the motion's 73).")
    shown = ("# recordings/MOTION_RATEhz[_noise].csv (t,q1..q7): written by section_recordings in docs/build_results.py\n"
             "for F in recordings/[!w]*.csv; do\n"
             "  exo-pin track --controller ctc --trajectory $F --output recordings/runs/$(basename ${F%.csv})/ctc\ndone")
    return ("## Recordings\n\nPosition-only files (`t,q1..q7`), as motion capture and inverse kinematics write them, read "
            "back by `exo_pin.motion.files.read_csv`: positions, velocities and accelerations from one quintic spline per "
            "joint, cross-validated over the whole record ([conventions](conventions.md#trajectories)). The files are "
            "the test suite's analytic motions (`tests/test_recordings.py`: sums of sines at 0.9, 1.8 and 2.7 Hz, a "
            "minimum-jerk movement between rests, a 60 s recording), sampled at each rate, exact or with "
            f"{NOISE_DEG:g} deg of white noise (seed 0). *qd error*, *qdd error*: RMS of the derived minus the analytic "
            "over the record, relative to the analytic RMS, worst joint. *CTC peak / analytic peak*: `exo-pin track "
            "--controller ctc` on the file, each joint's `peak_abs_torque_nm` over the analytic motion's own inverse "
            "dynamics (Pinocchio RNEA + friction at 1 kHz); *carrying the motion*: joints whose analytic peak is at least "
            "a fifth of the largest.\n\n" + fence(shown) + "\n" + table + "\n\n"
            "Exact files: every joint within 10 % of the motion's torque at every rate. With noise, the accelerations carry "
            "an absolute noise floor of about a newton-metre: the joints carrying the motion stay within about 10 % and "
            "the small joints (a few N m) go higher in relative terms; the last column says by how much in N m.\n\n"
            "Normative walking (the shipped Schwartz classes, 6 s, the default subject's leg) written positions only at "
            "200 and 30 Hz and tracked by every controller. Before this reader (issue 20) CTC commanded 781 N m of hip "
            "flexion on a free-speed file whose inverse dynamics peak at 73, and 13,750 N m on a faster one. *Worst joint's "
            "peak / the motion's*: the largest ratio over joints of `peak_abs_torque_nm` to the analytic motion's peak "
            "(joints under 5 % of the largest peak are held against 5 % of it); beside it the same controller on the "
            "built-in reference (`--trajectory walking:CLASS:6`, no file), and the largest difference of a joint's peak "
            "torque between the two:\n\n"
            + fence("for C in " + " ".join(RECORDING_CONTROLLERS) + "; do\n"
                    "  for F in recordings/walking_*.csv; do\n"
                    "    exo-pin track --controller $C --trajectory $F --output recordings/runs/$(basename ${F%.csv})/$C\n"
                    "  done\n"
                    "  for W in slow fast; do\n"
                    "    exo-pin track --controller $C --trajectory walking:$W:6 \\\n"
                    "      --output recordings/runs/walking_${W}_builtin/$C\n"
                    "  done\ndone")
            + "\n" + walk_table + "\n\n"
            f"At 200 Hz the file gives every controller the built-in reference's torque peaks to {diffs[200]:.2g} N m. At "
            f"30 Hz they differ by up to {diffs[30]:.2g} N m: the walking data's fastest content (ankle push-off) is barely "
            "sampled there, the curve's accelerations at the record's two ends are extrapolated, and the controllers that "
            "react to those (`mrctc`'s start-up transient, the PD's error on the ankle) do; `reference_ideal_peak_nm` still "
            "matches the motion's own. The excess of `mrctc`, `pd` and `pd_gravity` over the motion's torque on the "
            "built-in reference is theirs, not the file's.\n"), summary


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


TICK_LIMITS = {"ctc_tick": 2.0, "hybrid_tick": 2.0, "hybrid_lagrangian_tick": 10.0}
"""Issue 25's bounds on a controller's tick, in RNEAs of the same run; every other controller's: 4."""


def tick_claim(res: dict, grid: tuple[float, int] | None = None) -> tuple[str, str]:
    """The paper's timing question answered from one bench run: (the results page's text, the README's line).
    ``grid``: the wall time (s) and rows of ``generate --grid paper`` run beside it."""
    from exo_pin.util.report import markdown_table

    t, ra = res["per_tick_us"], res["ratios"]
    ticks = [k for k in t if k.endswith("_tick")]
    rows = [[k, t[k], ra[f"{k}_over_rnea"], TICK_LIMITS.get(k, 4.0),
             "yes" if ra[f"{k}_over_rnea"] <= TICK_LIMITS.get(k, 4.0) else "**no**"] for k in ticks]
    crossover = [int(b) for b, x in ra["rnea_in_parallel_over_best_network"].items() if x > 1]
    big = max(ra["rnea_in_parallel_over_best_network"], key=lambda b: int(b))
    cheaper = "cheaper" if t["hybrid_tick"] < t["ctc_tick"] else "dearer"
    by = max(t["ctc_tick"], t["hybrid_tick"]) / min(t["ctc_tick"], t["hybrid_tick"])
    th = res.get("throughput", {})
    gen = (f"- Data generation (`generate`, every core) ran at {th['datagen_samples_per_s']:,.0f} samples/s, "
           f"{th['datagen_over_floor']:.2f} of its floor ({th['floor_samples_per_s']:,.0f} samples/s: one "
           "`rneaInParallel` and one `abaInParallel` a sample on the same cores), in the same run.\n"
           if "datagen_over_floor" in th else "")
    if grid and "floor_samples_per_s" in th:
        secs, n_rows = grid
        gen += (f"- The whole grid of Table 2, `exo-pin generate --grid paper`: {secs:.0f} s for {n_rows:,} rows "
                f"({n_rows / secs:,.0f} samples/s, {n_rows / secs / th['floor_samples_per_s']:.2f} of the floor above; "
                "writing its 2.4 GB store included).\n")
    model_based = [k for k in ticks if not k.startswith("hybrid")]
    text = (
        "Every controller's tick, compiled (its arithmetic in one numba call, the dynamics in Pinocchio's C++), "
        "against `pin.rnea` in the same process:\n\n"
        + markdown_table(["tick", "us", "RNEAs", "bound", "within"], rows) + "\n\n"
        f"- **Per tick, the paper's question.** The hybrid with the paper's network costs {ra['hybrid_tick_over_rnea']:.2f} "
        f"RNEAs, the computed torque tick {ra['ctc_tick_over_rnea']:.2f}: the hybrid is {cheaper}, "
        f"{by:.2f} times, against a CTC tick that now costs what its RNEA does plus the "
        "friction of eqs 41-43. The network alone (fused) costs "
        f"{ra['fast_numba_over_rnea']:.2f} RNEAs: on a CPU a 23-21-14-7-7 network is about as dear as the Newton-Euler "
        "recursion it replaces, so the paper's saving is not there to have per tick. The wide network's hybrid costs "
        f"{ra['hybrid_wide_tick_over_rnea']:.1f} RNEAs and the Lagrangian model's (the default) "
        f"{ra['hybrid_lagrangian_tick_over_rnea']:.1f}: dearer than CTC, "
        f"{t['hybrid_lagrangian_tick'] / t['ctc_tick']:.1f} times, and still {t['hybrid_lagrangian_tick']:.3g} us, "
        "a few per cent of a 1 kHz period.\n"
        f"- **Batched, where the network wins.** Per sample the best batched network beats `rneaInParallel` from "
        f"B = {min(crossover) if crossover else 'never'} up; at B = {big} it is "
        f"{ra['rnea_in_parallel_over_best_network'][big]:.1f} times faster. That serves data generation and Monte "
        "Carlo studies, not one robot's control loop, which needs one sample per tick.\n" + gen)
    line = (f"- `exo-pin bench`: per tick, the hybrid with the paper network costs {ra['hybrid_tick_over_rnea']:.2f} "
            f"RNEAs and CTC {ra['ctc_tick_over_rnea']:.2f} (the hybrid {by:.2f} times {cheaper}); "
            f"the default Lagrangian hybrid {ra['hybrid_lagrangian_tick_over_rnea']:.1f}, the wide network's "
            f"{ra['hybrid_wide_tick_over_rnea']:.1f}; every model-based controller within "
            f"{max(ra[f'{k}_over_rnea'] for k in model_based):.1f} RNEAs. Batched, the network wins per sample from "
            f"B = {min(crossover) if crossover else 'never'} (at B = {big}, {ra['rnea_in_parallel_over_best_network'][big]:.1f} "
            "times)." + (f" Data generation runs at {th['datagen_over_floor']:.2f} of its floor" if gen else "")
            + (f" (the paper grid, {grid[1]:,} rows, in {grid[0]:.0f} s)." if gen and grid else "." if gen else ""))
    return text, line


def section_bench(r: Runner) -> tuple[str, str]:
    r.exo("bench --output bench", creates="bench")
    md = (r.work / "bench" / "bench.md").read_text()
    res = json.loads((r.work / "bench" / "bench.json").read_text())
    cmd = "generate --grid paper --output paper.zarr"  # the Training set's store, its time (with --reuse, its log's)
    if "exo-pin " + cmd not in r.seconds:  # not yet run by this build
        r.exo(cmd, creates="paper.zarr")
    import zarr

    rows = dict(zarr.open_group(str(r.work / "paper.zarr"), mode="r").attrs)["summary"]["rows"]
    text, line = tick_claim(res, (r.seconds["exo-pin " + cmd], rows))
    return ("## Benchmarks\n\n" + fence("exo-pin bench --output bench", "exo-pin " + cmd) + "\n" + md.strip() + "\n\n"
            + text, line)


def write_readme_summary(r: Runner, comparison: dict, scores: dict, walk: list[dict], base: dict) -> None:
    """The README's "Results in short", between its markers, from the same outputs."""
    import zarr

    from exo_pin.networks.checkpoint import PRETRAINED_DIR
    from exo_pin.paper import TABLES_6_7

    s = dict(zarr.open_group(str(r.work / "paper.zarr"), mode="r").attrs)["summary"]
    secs = r.seconds.get("exo-pin generate --grid paper --output paper.zarr")

    def span(name, sets):
        vals = [v for k in sets for v in scores[name][k]["nmse"].values()]
        return f"{min(vals):.2g}-{max(vals):.2g}"

    gait_sets = [k for k in scores["wide"] if k not in ("test", "paper")]
    runs = comparison["runs"]
    rows = []
    for mode, (label, paper) in TABLES_6_7.items():
        ours = runs[mode]["hybrid"]["max_abs_error_deg"]
        pdg = runs[mode]["pd_gravity"]["max_abs_error_deg"]
        n_ok = sum(o <= p for o, p in zip(ours, paper["hybrid"]))
        factor = min(p / o for o, p in zip(ours, pdg) if o > 0)
        rows.append(f"{label}: at or below the paper's hybrid row on {n_ok} of 7 joints, at least "
                    f"{factor:.1f} times below `pd_gravity` on every joint")
    demo_s = r.seconds.get("exo-pin demo --output demo")
    minutes = {n: json.loads((PRETRAINED_DIR / n / "model.json").read_text())["reproduce"]["seconds"]["total_s"] / 60
               for n in ("paper", "wide")}
    share = {n: max(max(x["pd_share_hip_knee"][f"hybrid_{n}"]) for x in walk) for n in ("paper", "wide")}
    ratio = {n: max(x["worst_max_error_deg"][f"hybrid_{n}"] / x["worst_max_error_deg"]["pd_gravity"] for x in walk)
             for n in ("paper", "wide")}
    text = "\n".join([
        f"- `exo-pin generate --grid paper --output paper.zarr`: {s['rows']:,} rows (the paper: "
        f"{s['paper_samples']:,})" + (f" in {secs / 60:.0f} minutes" if secs else "")
        + f"; CTC labels track within {max(s['max_tracking_error_deg']):.2g} deg on every run.",
        f"- `exo-pin reproduce paper` / `wide`: {minutes['paper']:.0f} and {minutes['wide']:.0f} minutes from nothing "
        "to a shipped network.",
        f"- `exo-pin evaluate` (NMSE per joint, by the paper grid's torque variance; joint 7 included): the wide network "
        f"{span('wide', ['paper'])} on the paper movements of two held-out subjects and {span('wide', gait_sets)} on the "
        f"gait sets; the paper network {span('paper', ['paper'])} and {span('paper', gait_sets)}.",
        f"- The hybrid on walking (two real speed classes and three normative motions, two held-out subjects): the PD "
        f"supplies at most {share['wide']:.2f} (wide network) and {share['paper']:.2f} (paper network) of the hip and knee "
        f"flexion torque; the maximum error is at most {ratio['wide']:.2f} and {ratio['paper']:.2f} of `pd_gravity`'s.",
        "- `exo-pin compare`, maximum error of the hybrid: " + "; ".join(rows) + ".",
        "- Every controller on the two real walking classes and `gait:1`, subjects 66 in / 185 lb and 73 in / 225 lb: "
        + ("no run diverged" if not base["diverged"] else f"{len(base['diverged'])} runs diverged")
        + "; worst joint's maximum error " + ", ".join(f"`{c}` {v:.2g} deg" for c, v in base["max"].items()) + ".",
        f"- `exo-pin demo`: {demo_s / 60:.1f} minutes here." if demo_s else "",
    ]).strip()
    readme = (ROOT / "README.md").read_text()
    a, z = "<!-- results-summary -->", "<!-- /results-summary -->"
    head, rest = readme.split(a, 1)
    tail = rest.split(z, 1)[1]
    (ROOT / "README.md").write_text(f"{head}{a}\n{text}\n{z}{tail}", encoding="utf-8")


def lagrangian_summary(out: dict) -> str:
    """The README's line on the Lagrangian model, from :func:`section_lagrangian`'s outputs."""
    n = out["wins"]
    return (f"- The Lagrangian model (`--network lagrangian`, beyond the paper): NMSE above 0.01 on "
            f"{len(out['nmse_over_0.01'])} (set, joint) pairs of the held-out sets; trained to 100 deg/s only, its gait "
            f"NMSE on hip and knee flexion is {out['extrapolation_ratio_min']:.2g}-{out['extrapolation_ratio_max']:.2g} of "
            f"the wide MLP's; the hybrid with it on walking: PD share at most {out['share_max']['lagrangian']:.2f}, "
            f"maximum error at most {out['ratio_max']['lagrangian']:.2f} of `pd_gravity`'s, lowest of the three networks "
            f"in {n['lagrangian']} of {sum(n.values())} runs (its tick: the bench line below).")


DIGITAL = "python benchmarks/digital_walking.py --output digital_walking"
VFILTER = "python benchmarks/velocity_filter.py"


def section_digital(r: Runner) -> tuple[str, str]:
    """Every controller on walking in the digital setting beside the paper's (issue 23); and its README line."""
    out = r.work / "digital_walking"
    if not (r.reuse and (out / "results.json").exists()):
        r.run([sys.executable, str(ROOT / "benchmarks" / "digital_walking.py"), "--output", str(out)], DIGITAL)
    rows = json.loads((out / "results.json").read_text())
    table = (out / "results.md").read_text()
    sweep_file = r.work / "velocity_filter.md"
    if not (r.reuse and sweep_file.exists()):
        printed = r.run([sys.executable, str(ROOT / "benchmarks" / "velocity_filter.py")], VFILTER)
        sweep_file.write_text(printed[printed.index("| corner"):])
    sweep = sweep_file.read_text()
    worst: dict = {}
    for x in rows:
        key = (x["controller"], x["setting"])
        err = math.inf if x["diverged"] else max(x["max_abs_error_deg"])
        worst.setdefault(key, []).append((err, x["motion"], x["subject"]))
    names = list(dict.fromkeys(x["controller"] for x in rows))
    settings = list(dict.fromkeys(x["setting"] for x in rows))
    diverged = [f"{x['controller']} on {x['motion']} ({x['subject']}, {x['setting']})" for x in rows if x["diverged"]]

    def worst_over(name, setting, skip=()):
        vals = [e for e, mo, _ in worst[(name, setting)] if not any(mo.startswith(k) for k in skip)]
        return max(vals)

    lines = []
    for setting in settings:
        cells = ", ".join(f"`{n}` " + (f"{e:.3g}" if (e := worst_over(n, setting)) < math.inf else "stopped")
                          for n in names)
        walk = ", ".join(f"`{n}` {worst_over(n, setting, ('random',)):.3g}" for n in names)
        lines.append(f"- {setting if setting == 'continuous' else setting + ' Hz, digital'}: worst joint's maximum "
                     f"error over every run {cells} deg; without the random gait motion {walk} deg.")
    text = ("## The digital loop\n\n"
            "Beyond the paper (issue 23): the held-out subjects (65 in / 195 lb, 72 in / 155 lb) on the two real walking "
            "classes, three normative-family motions and one random gait motion (4 s each), every controller, in the "
            "paper's continuous setting at 1 kHz (`exo-pin track` without flags) and in the digital setting "
            "(`exo-pin track --digital`: the default actuators, the loop sampled with a zero-order hold, one tick of "
            "delay, 17-bit encoders, the velocity from the encoder through a 200 Hz low-pass, every controller designed "
            "for it; docs/guide.md, actuators and the digital loop) at 1 kHz and at 500 Hz. *peak / ideal* is the "
            "largest ratio over the joints of the run's peak torque to the motion's own inverse-dynamics peak (with the "
            "drives' inertia and friction), joints whose ideal peak is under 1 N m counted against 1 N m; "
            "*digital / continuous* is the price of going digital, the worst joint's error in the digital setting over "
            "that in the paper's.\n\n" + fence(DIGITAL) + "\n" + table.strip() + "\n\n" + "\n".join(lines) + "\n\n"
            + ("No run diverged.\n" if not diverged else f"{len(diverged)} runs stopped (diverged), by motion: " + "; ".join(
                f"`{mo}` {sum(x['motion'] == mo for x in rows if x['diverged'])} of "
                f"{sum(x['motion'] == mo and x['setting'] != 'continuous' for x in rows)} digital runs"
                for mo in dict.fromkeys(x["motion"] for x in rows if x["diverged"])) + ".\n")
            + "\nThe velocity estimate's corner (default 200 Hz), on the default subject's fast walking at 1 kHz, the "
            "other parts at their defaults, each controller designed for the loop of that corner:\n\n" + fence(VFILTER)
            + "\n" + sweep.strip() + "\n")
    from exo_pin.leg.actuators import load_actuators

    peak = float(load_actuators("default").peak_torque.max())
    stopped = sorted({x["motion"] for x in rows if x["diverged"]})
    demand = {mo: max(max(x["reference_ideal_peak_nm"]) for x in rows if x["motion"] == mo and x["setting"] != "continuous")
              for mo in stopped}
    if stopped:
        text += ("\nEvery run that stopped is on " + ", ".join(f"`{mo}`" for mo in stopped) + ": its own inverse dynamics "
                 "with the drives asks up to " + ", ".join(f"{demand[mo]:.0f} N m" for mo in stopped) + f" of a joint whose "
                 f"drive gives {peak:.0f} N m, so every controller saturates and the error runs past 1 rad; the random gait "
                 "family's speeds (up to 8 rad/s) are beyond what this exoskeleton's drive class delivers.\n")
    summary = ("- The digital loop (the default actuators, 1 kHz sampled, one tick late, 17-bit encoders, filtered "
               "velocity; gains designed for it), held-out subjects on walking: worst joint's maximum error "
               + ", ".join(f"`{n}` {worst_over(n, '1000', ('random',)):.2g}" for n in names)
               + " deg without the random gait motion; " + (
                   f"{len(diverged)} of {len(rows)} runs stopped, all on " + ", ".join(stopped) + f", which asks up to "
                   f"{max(demand.values()):.0f} N m of the drive's {peak:.0f}" if diverged else "no run diverged") + ".")
    return text, summary


UNSEEN = "python benchmarks/unseen_walking.py --output unseen --loco"


def section_unseen(r: Runner) -> tuple[str, str]:
    """The shipped networks on walking they never saw (issue 24): cgm23_spont and the leave-one-class-out check."""
    out = r.work / "unseen"
    if not (r.reuse and (out / "results.json").exists()):
        r.run([sys.executable, str(ROOT / "benchmarks" / "unseen_walking.py"), "--output", str(out), "--loco"], UNSEEN)
    res = json.loads((out / "results.json").read_text())
    table = (out / "results.md").read_text()
    runs = res["shipped"]["runs"]

    def worst_of(ctl, net="-"):
        return max(max(x["max_abs_error_deg"]) for x in runs if x["controller"] == ctl and x["network"] == net)

    nets = ("paper", "wide", "lagrangian")
    err = {n: worst_of("hybrid", n) for n in nets}
    share = {n: max(max(x["feedback_rms_share"][1], x["feedback_rms_share"][3]) for x in runs
                    if x["controller"] == "hybrid" and x["network"] == n) for n in nets}
    nmse = {n: max(res["shipped"]["nmse"][n]["cgm23_spont"][j] for j in (0, 1, 3, 5)) for n in nets}
    best = min(nets, key=err.get)
    lo = res.get("loco")
    loco_line = ""
    if lo:
        gap = {}
        for n in nets:
            for cls in ("slow", "fast"):
                other = "fast" if cls == "slow" else "slow"
                label = f"{n}_{cls}"
                e = {m: max(max(x["max_abs_error_deg"]) for x in lo["runs"] if x["network"] == label
                            and x["motion"].startswith(f"walking:{m}:")) for m in (cls, other)}
                gap.setdefault(n, []).append(e[other] / e[cls])
        epochs = {n: max(lo["train_minutes"][f"{n}_{c}"]["epochs"] for c in ("slow", "fast")) for n in nets}
        loco_line = (" Trained on one speed class (a shorter budget than the recipes': " + ", ".join(
            f"`{n}` {epochs[n]} epochs" for n in nets) + "), the hybrid's error on the other class is " + ", ".join(
            f"{min(g):.2g}-{max(g):.2g} times that on the class it saw (`{n}`)" for n, g in gap.items())
            + "; the Lagrangian family's two epochs leave it far from its shipped accuracy, so its row says little.")
    text = ("## Walking no network saw\n\n"
            "Beyond the paper (issue 24). `cgm23_spont` is another laboratory's normative walking (the Conventional Gait "
            "Model 2.3's adults at spontaneous speed; `exo_pin/data/gait/README.md`), which no training set, recipe or "
            "fitted family is built from (`exo-pin train` refuses a store of it): its tibial rotation sits 17 deg "
            "external where the training curves sit near zero. The NMSE is `exo-pin evaluate` on the `cgm23_spont` "
            "evaluation set (`exo-pin evalsets`, the held-out subjects 65 in / 195 lb and 72 in / 155 lb), divided by "
            "the paper grid's torque variance; the tracking is `exo-pin track --trajectory walking:cgm23_spont:5` for "
            "each subject in the paper's setting. *PD share* is the RMS of the feedback torque over the RMS of the total "
            "(hip and knee flexion); *peak / ideal* the largest ratio over the joints (ideal peaks above 1 N m) of the "
            "run's peak torque to the motion's own inverse-dynamics peak.\n\n"
            "The leave-one-class-out check trains each family on the shipped recipes' store with the normative walking "
            "family held to one speed class (a quarter of the classes' gap about it: speed fractions -0.25..0.25 for "
            "`slow`, 0.75..1.25 for `fast`; the paper grid, the random family and the states as shipped), each with its "
            "recipe's options at a shorter budget (`benchmarks/unseen_walking.py`, `LOCO_BUDGET`: the full recipes, "
            "`--loco --full`, take two hours per class here), then scores it on both classes' mean walking and on "
            "`cgm23_spont`. The class it trained on is the control.\n\n" + fence(UNSEEN) + "\n" + table.strip() + "\n")
    summary = ("- Walking no network saw (`cgm23_spont`, another laboratory's gait, two held-out subjects): the hybrid's "
               "worst maximum error " + ", ".join(f"`{n}` {err[n]:.2g}" for n in nets) + f" deg beside `ctc` "
               f"{worst_of('ctc'):.2g} and `pd_gravity` {worst_of('pd_gravity'):.2g}; the PD's share of hip and knee "
               "flexion torque at most " + ", ".join(f"{share[n]:.2f} (`{n}`)" for n in nets) + "; NMSE on the four joints "
               "that carry walking's torque at most " + ", ".join(f"{nmse[n]:.2g} (`{n}`)" for n in nets)
               + f". For walking use `{best}`: the lowest error and PD share on walking from a source it never saw."
               + loco_line)
    return text, summary

STANCE = "python benchmarks/stance_opensim.py ../shared/gait/opensim"
STANCE_TRIALS = {"walking": ("subject01_walk_IK.mot", "subject01_walk_grf.xml", "subject01.osim",
                             "--height-m 1.80 --mass-kg 72.6"),
                 "running": ("subject02_running_ik.mot", "External_Loads.xml", "subject02_scaled.osim",
                             "--height-m 1.83 --mass-kg 65.9")}


def _moments_cmd(name: str, out: str, subject: bool = True, g: str = "../shared/gait/opensim") -> str:
    """The trial with its lab's subject and scaled model, or (``subject`` False) the default subject with the
    coefficient set's lengths and the generic hip."""
    ik, grf, model, who = STANCE_TRIALS[name]
    lab = f"--model {g}/{model} {who} " if subject else ""
    return f"moments --trajectory {g}/{ik} --grf {g}/{grf} {lab}--output {out}"


def _markdown(lines: list[str]) -> str:
    """The benchmark's lines with blank lines around each table, its headings bold."""
    out: list[str] = []
    for line in lines:
        table = line.startswith("|")
        if out and (table != out[-1].startswith("|") or line.startswith(("walking:", "running:"))):
            out.append("")
        out.append(f"**{line}**" if line.startswith(("walking:", "running:")) else line)
    return "\n".join(out)


def _drives_text(doc: dict) -> str:
    joints = doc["drives"]["joints"]
    over = [j for j, v in joints.items() if v["exceeds"]]
    if not over:
        return "no joint exceeds the default drives"
    return "; ".join(f"`{j}` {joints[j]['peak_abs_torque_nm']:.0f} N m against {joints[j]['peak_torque_nm']:.0f} "
                     f"(+{joints[j]['peak_excess_percent']:.0f} %), beyond the torque-speed envelope "
                     f"{joints[j]['envelope_duration_s']:.2f} s ({joints[j]['envelope_percent_of_trial']:.0f} % of the "
                     f"trial), RMS {joints[j]['rms_torque_nm']:.0f} N m against the continuous "
                     f"{joints[j]['continuous_torque_nm']:.0f}" for j in over)


def section_stance(r: Runner) -> tuple[str, str]:
    """The stance leg against OpenSim (issue 35): both example trials, the pelvis's part, the normative bands, the
    drives."""
    table = r.run([sys.executable, *shlex.split(STANCE.replace("../shared", str(ROOT.parent / "shared")))[1:]], STANCE,
                  cwd=ROOT)
    docs = {}
    shared = str(ROOT.parent / "shared" / "gait" / "opensim")
    for name, subject in (("walking", True), ("running", True), ("default", False)):
        trial = "walking" if name == "default" else name
        r.run(EXO + shlex.split(_moments_cmd(trial, f"stance/{name}", subject, shared)),
              "exo-pin " + _moments_cmd(trial, f"stance/{name}", subject))
        if name != "default":
            docs[name] = json.loads((r.work / "stance" / name / "moments.json").read_text())
    default = json.loads((r.work / "stance" / "default" / "moments.json").read_text())
    figures = DOCS / "stance"
    figures.mkdir(exist_ok=True)
    for src, name in (("default/moments.png", "default_moments.png"), ("walking/drives.png", "walking_drives.png"),
                      ("running/drives.png", "running_drives.png")):
        shutil.copyfile(r.work / "stance" / src, figures / name)
    share = default["normative"]["share_within_1sd"]
    lines = [ln for ln in table.splitlines() if ln.startswith(("|", "walking", "running", "stance", "OpenSim"))]
    drives = "\n".join(f"- {name}: " + _drives_text(doc) for name, doc in docs.items())
    text = ("## Stance\n\n"
            "Beyond the paper (issue 35): the joint torques the exo's leg needs along a gait trial under its ground "
            "reaction and its pelvis's motion (`exo-pin moments`, `exo_pin.stance`), against OpenSim's own inverse "
            "dynamics on OpenSim's two example trials: gait10dof18musc walking (OpenSim's result "
            "`subject01_walk_ID.sto`) and Hamner's running (OpenSim's `InverseDynamicsTool` run by the benchmark on "
            "the scaled model and its external loads, 6 Hz, muscles excluded). Over stance (vertical ground reaction "
            "above 20 N), the RMS difference from OpenSim in % of OpenSim's stance peak (correlation); the `winter` "
            "coefficient set (`moments`' default) with its own segment lengths and with the scaled model's (`moments "
            "--model`'s default), the hip centre from the lab's model, the coordinates low-passed at 6 Hz as OpenSim's "
            "tool does, the leg without rotor inertia (the limb's moments, as OpenSim's). *Pelvis at its pose, still* "
            "holds the pelvis at each sample's measured pose with no acceleration: what the pelvis's motion does is the "
            "difference to the row below it. The issue's targets (walking, pelvis moving): at most 10 % on hip "
            "flexion and knee, 3 % on the ankle, correlation at least 0.95.\n\n"
            + fence(STANCE) + "\n" + _markdown(lines) + "\n\n"
            "The default subject (70 in, 170 lb; `winter`'s segment lengths, gait2392's generic hip centre scaled to its "
            "height) on the walking trial, its sagittal torques per kg over the trial's "
            "gait cycle against Schwartz 2008's free-speed band (children's and adolescents' moments per kg: a band "
            "for shape and size, not one subject's truth): the share of the cycle within one SD is "
            + ", ".join(f"{j} {100 * v[0]:.0f} %" for j, v in share.items()) + ".\n\n"
            + fence("exo-pin " + _moments_cmd("walking", "stance/default", subject=False)) + "\n"
            "The trials' moments (the lab model's segment lengths) against the default drives (`drives.csv`, "
            "`drives.png`; the demand is the joint torque plus the drive's own reflected inertia and reducer friction):"
            "\n\n"
            + fence(*("exo-pin " + _moments_cmd(n, f"stance/{n}") for n in STANCE_TRIALS)) + "\n" + drives + "\n\n"
            "![the default subject's moments on the normative bands](stance/default_moments.png)\n"
            "![walking against the default drives](stance/walking_drives.png)\n"
            "![running against the default drives](stance/running_drives.png)\n")
    summary = ""
    return text, summary


STANCE_CONTROL = "python benchmarks/stance_control.py ../shared/gait/opensim"


def section_stance_control(r: Runner) -> tuple[str, str]:
    """Every controller with the leg on the ground (issue 36): the held-out subjects on the built-in stance walking and
    OpenSim's walking trial, each sensing, continuous and digital, the wearer's share, the torques, the known terms."""
    argv = shlex.split(STANCE_CONTROL.replace("../shared", str(ROOT.parent / "shared")))
    out = r.run([sys.executable, *argv[1:]], STANCE_CONTROL, cwd=ROOT)
    text = ("## Stance control\n\n"
            "Beyond the paper (issue 36). The plant carries a stance load: on the built-in walking "
            "(`exo-pin track --trajectory walking:CLASS --stance`) the normative stance of `exo_pin.stance.walking_load` "
            "(the ground reaction and centre of pressure of OpenSim's walking example per % of stance, scaled by the "
            "subject's weight and stride, the pelvis by Newton from both feet, Schwartz 2008's pelvis angles), on "
            "OpenSim's walking trial its own ground reaction and pelvis motion (`--grf`). The controllers know it through "
            "`--grf-sensing`: `none` (a disturbance for the feedback), `insole` (the default: an instrumented insole's "
            "normal force and centre of pressure, 100 Hz, 20 ms late, with noise, a pelvis IMU, and the 50 Hz residual "
            "observer on the encoders and the issued torque) or `exact` (the true load, no observer); the model-based "
            "controllers and the hybrid add the known terms, `pd` and `pd_gravity` do not. `--human-share 0.5`: the "
            "wearer's muscles supply half the motion's own torques, known to no controller. The trial runs on its own "
            "subject (its ground reaction lies under that subject's foot); the held-out subjects walk the built-in "
            "classes.\n\n" + fence(STANCE_CONTROL) + "\n\n" + out.strip() + "\n")
    return text, ""


def splice_section(md: str, text: str, before: str = "## ANOVA") -> str:
    """``md`` with its ``## `` section of ``text``'s title replaced by ``text`` (or inserted before ``before``)."""
    title = text.splitlines()[0]
    if title + "\n" in md:
        head, rest = md.split(title + "\n", 1)
        tail = rest.split("\n## ", 1)
        return head + text.rstrip() + "\n\n" + ("## " + tail[1] if len(tail) > 1 else "")
    head, rest = md.split(before + "\n", 1)
    name = title[3:]
    link = f"[{name}](#{name.lower().replace(' ', '-')})"
    first, body = head.split("\n", 1)
    body = body.replace("[ANOVA](#anova)", f"{link}, [ANOVA](#anova)", 1)
    return first + "\n" + body + text.rstrip() + "\n\n" + before + "\n" + rest


def write_readme_marked(marker: str, text: str) -> None:
    readme = (ROOT / "README.md").read_text()
    a, z = f"<!-- {marker} -->", f"<!-- /{marker} -->"
    head, rest = readme.split(a, 1)
    (ROOT / "README.md").write_text(f"{head}{a}\n{text}\n{z}{rest.split(z, 1)[1]}", encoding="utf-8")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, required=True, help="scratch folder for stores and outputs")
    ap.add_argument("--reuse", action="store_true", help="keep stores that exist (not for publishing)")
    ap.add_argument("--no-lm-adam", action="store_true", help="skip the 10-minute LM against Adam comparison")
    ap.add_argument("--only", choices=("lagrangian", "recordings", "digital", "unseen", "bench", "stance",
                                       "stance-control"),
                    help="rebuild one section and splice it into the page (and its README line)")
    ap.add_argument("--extrapolation-seconds", type=int, default=480, help="training budget of each extrapolation model")
    args = ap.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    r = Runner(args.work.resolve(), args.reuse)
    t0 = time.perf_counter()
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    if args.only in ("digital", "recordings", "unseen", "bench", "stance", "stance-control"):
        text, summary = {"digital": section_digital, "recordings": section_recordings, "unseen": section_unseen,
                         "bench": section_bench, "stance": section_stance,
                         "stance-control": section_stance_control}[args.only](r)
        if summary:
            write_readme_marked(f"{args.only}-summary", summary)
        argv = " ".join(a if a != str(args.work) else "DIR" for a in sys.argv[1:])
        text = text.replace("\n\n", f"\n\nThis section was rebuilt alone by `python docs/build_results.py {argv}` at "
                            f"commit `{commit}` ({(time.perf_counter() - t0) / 60:.0f} minutes).\n\n", 1)
        md = splice_section((DOCS / "results.md").read_text(), text)
        if args.only == "bench":  # the Lagrangian section's tick paragraph reads the same run
            res = json.loads((r.work / "bench" / "bench.json").read_text())
            md = re.sub(r"### The control tick\n.*?(?=\n## )", lambda _: lagrangian_tick_text(res), md, count=1,
                        flags=re.S)
        (DOCS / "results.md").write_text(md, encoding="utf-8")
        print(f"build_results: spliced the {text.splitlines()[0][3:]} section into {DOCS / 'results.md'}", file=sys.stderr)
        return
    if args.only == "lagrangian":
        text, out = section_lagrangian(r, args.extrapolation_seconds)
        argv = " ".join(a if a != str(args.work) else "DIR" for a in sys.argv[1:])
        text = text.replace("\n\n", f"\n\nThis section was rebuilt alone by `python docs/build_results.py {argv}` at "
                            f"commit `{commit}` ({(time.perf_counter() - t0) / 60:.0f} minutes; `--reuse` takes the "
                            "training store and evaluation sets that the full build made, same configuration hash).\n\n", 1)
        (DOCS / "results.md").write_text(splice_section((DOCS / "results.md").read_text(), text), encoding="utf-8")
        (args.work / "lagrangian.json").write_text(json.dumps(out, indent=2))
        write_readme_marked("lagrangian-summary", lagrangian_summary(out))
        print(f"build_results: spliced the Lagrangian section into {DOCS / 'results.md'}", file=sys.stderr)
        return
    networks, scores = section_networks(r, not args.no_lm_adam)
    parts = [section_model(r), section_training_set(r), networks]
    sections, results = section_comparison(r)
    networks_text, network_runs = hybrid_networks_text(r, results)
    parts.append(comparison_text(sections, results) + "\n" + networks_text)
    walking, walk_records = section_walking(r)
    parts.append(walking)
    baselines, base_summary = section_baselines_walking(r)
    parts += [baselines, section_adaptive_long(r)]
    stab = next((h for h in sections if h.lower().startswith("stability")), None)
    robs = [h for h in sections if h.lower().startswith("robustness")]
    if robs:
        parts.append("## Robustness\n\nFrom the same command: the worst joint's maximum |error|, deg, on the "
                     "simultaneous movement and on both walking classes. The controllers keep the nominal model while the "
                     "plant changes (mass +-20 %; sensor noise 1e-4 rad and 1e-3 rad/s; the URDF's torque limits; "
                     "subjects that are not grid points, walking scaled to their legs); a diverged entry reads "
                     "`diverged at T s`:\n\n" + "".join(f"### {h}\n\n{sections[h]}\n" for h in robs))
    if stab:
        parts.append("## Stability\n\nFrom the same command:\n\n" + sections[stab])
    bench, bench_summary = section_bench(r)
    lagrangian, lag_out = section_lagrangian(r, args.extrapolation_seconds, scores, network_runs)
    recordings, recordings_summary = section_recordings(r)
    digital, digital_summary = section_digital(r)
    unseen, unseen_summary = section_unseen(r)
    stance, _ = section_stance(r)
    stance_control, _ = section_stance_control(r)
    parts += [lagrangian, recordings, digital, unseen, stance, stance_control, section_anova(r), bench]
    head = ("# Results\n\nEvery number on this page was produced by the command shown above it, run by "
            f"`python docs/build_results.py` at commit `{commit}` on {machine()} "
            f"({(time.perf_counter() - t0) / 60:.0f} minutes in all). Absolute times on a shared machine are noisy; "
            "compare ratios measured in one run. Sections: " + ", ".join(
                f"[{p.splitlines()[0][3:]}](#{p.splitlines()[0][3:].lower().replace(' ', '-')})" for p in parts) + ".\n\n")
    (DOCS / "results.md").write_text(head + "\n".join(parts), encoding="utf-8")
    write_readme_summary(r, results, scores, walk_records, base_summary)
    write_readme_marked("lagrangian-summary", lagrangian_summary(lag_out))
    write_readme_marked("recordings-summary", recordings_summary)
    write_readme_marked("digital-summary", digital_summary)
    write_readme_marked("unseen-summary", unseen_summary)
    write_readme_marked("bench-summary", bench_summary)
    print(f"build_results: wrote {DOCS / 'results.md'}", file=sys.stderr)


if __name__ == "__main__":
    main()
