"""The learned models on walking they never saw: the issue-24 tables of docs/results.md.

    python benchmarks/unseen_walking.py --output unseen                 # the shipped networks on cgm23_spont
    python benchmarks/unseen_walking.py --output unseen --loco          # and the leave-one-class-out check

Part 1, ``cgm23_spont`` (another laboratory's normative walking, CGM 2.3, which no training set is
built from): every shipped network's NMSE on the ``cgm23_spont`` evaluation set (``exo-pin evalsets``'
store of it, the held-out subjects 65 in / 195 lb and 72 in / 155 lb), and the tracking of
``walking:cgm23_spont`` (5 s, each subject's leg, 1 kHz, the paper's continuous setting) by the hybrid
with each network beside ``ctc`` and ``pd_gravity``: exactly what ``exo-pin track`` runs.

Part 2, ``--loco``: each network family trained on one speed class and scored on the other. The
training store is the shipped recipes' (:data:`exo_pin.training.recipes.TRAINING_SET`) with the
normative walking family held to one class (``normative_speed_range`` of a quarter of the classes'
gap about it); each family is trained with its recipe's options at a shorter budget
(:data:`LOCO_BUDGET`; the full recipes, ``--full``, would take two hours per class here), then scored (NMSE and
tracking) on both classes' mean walking and on ``cgm23_spont``. The seen class is the control: the
gap between the seen and the unseen class is what leaving the class out costs.

Every stage resumes: the stores and trainings are exo_pin's own resumable stages, and each
tracking run's metrics are kept in ``OUTPUT/runs/*.json``. Writes ``results.json`` and ``results.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
from pathlib import Path

from exo_pin.sampling import Sampling

SUBJECTS = ((65.0, 195.0), (72.0, 155.0))
NETWORKS = ("paper", "wide", "lagrangian")
SECONDS = 5.0
LOCO_RANGES = {"slow": (-0.25, 0.25), "fast": (0.75, 1.25)}
"""The normative family's speed fractions (0 slow, 1 fast) when trained on one class."""
LOCO_BUDGET = {"paper": {"epochs": 10, "lm_time_limit_s": 150.0},
               "wide": {"epochs": 25},
               "lagrangian": {"epochs": 16, "time_limit_s": 300.0}}
"""Each family's recipe options changed for the check (about 4-15 minutes of training each here)."""
LARGE = (0, 1, 3, 5)
"""The joints that carry walking's torque (hip adduction, hip flexion, knee flexion, ankle dorsiflexion):
the small ones' NMSE divides by a variance a hundred times smaller and would decide every "worst joint"."""


def track(job: tuple) -> dict:
    """One closed-loop run: (subject (in, lb), motion spec, controller, network or None, network label)."""
    (h, w), motion, controller, network, label = job
    from exo_pin.controllers import make_controller
    from exo_pin.leg.model import load_subject
    from exo_pin.leg.subject import Subject
    from exo_pin.motion.spec import reference_from_spec
    from exo_pin.networks import resolve
    from exo_pin.sim.simulator import Plant, simulate

    subject = Subject.from_imperial(h, w)
    robot = load_subject(subject, geometry=False)
    opts = {"net": resolve(network)} if controller == "hybrid" else {}
    ctl = make_controller(controller, robot, **opts)
    res = simulate(ctl, Plant(robot), reference_from_spec(motion, 1000.0, subject=subject), sampling=Sampling(scheme="implicit"))
    m = res.metrics()
    keep = ("max_abs_error_deg", "rms_error_deg", "peak_abs_torque_nm", "reference_ideal_peak_nm", "diverged",
            "feedback_rms_share")
    return {"subject": f"{h:g}:{w:g}", "motion": motion, "controller": controller, "network": label,
            **{k: m[k] for k in keep if k in m}}


def cached_runs(jobs: list[tuple], folder: Path) -> list[dict]:
    """Every job's metrics, from ``folder`` where a previous (interrupted) run left them."""
    from tqdm import tqdm

    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for job in tqdm(jobs, desc="tracking", unit="run"):
        (h, w), motion, controller, _, label = job
        path = folder / f"{h:g}_{w:g}_{motion.replace(':', '_')}_{controller}_{label}.json"
        if path.exists():
            out.append(json.loads(path.read_text()))
            continue
        row = track(job)
        from exo_pin.util.writing import write_json

        write_json(path, row)
        out.append(row)
    return out


def evalsets(folder: Path, names: tuple[str, ...]) -> dict[str, str]:
    """The held-out stores ``names`` (``exo-pin evalsets``' configurations), generated or resumed in ``folder``."""
    from exo_pin.dataset.evalsets import evalset_configs
    from exo_pin.dataset.run import generate

    configs = evalset_configs()
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for name in names:
        generate(configs[name], folder / f"{name}.zarr", progress=True)
        out[name] = str(folder / f"{name}.zarr")
    return out


def nmse(model, stores: dict[str, str], normaliser: str | None = None) -> dict[str, list[float]]:
    from exo_pin.training.run import evaluate_checkpoint

    ev = evaluate_checkpoint(model, stores, normaliser=normaliser)
    return {name: [m["nmse"][f"tau{j}"] for j in range(1, 8)] for name, m in ev["metrics"].items()}


def shipped_part(out: Path) -> dict:
    sets = evalsets(out / "evalsets", ("walking_slow", "walking_fast", "cgm23_spont"))
    scores = {net: nmse(net, sets) for net in NETWORKS}
    jobs = [(s, f"walking:cgm23_spont:{SECONDS:g}", "hybrid", net, net) for s in SUBJECTS for net in NETWORKS]
    jobs += [(s, f"walking:cgm23_spont:{SECONDS:g}", c, None, "-") for s in SUBJECTS for c in ("ctc", "pd_gravity")]
    return {"nmse": scores, "runs": cached_runs(jobs, out / "runs")}


def baseline_jobs() -> list[tuple]:
    """CTC and pd_gravity on both classes' mean walking, beside the leave-one-class-out rows (no training)."""
    return [(s, f"walking:{m}:{SECONDS:g}", c, None, "-") for s in SUBJECTS for m in LOCO_RANGES for c in ("ctc", "pd_gravity")]


def loco_part(out: Path, full: bool = False) -> dict:
    from exo_pin.dataset.run import generate
    from exo_pin.training.recipes import RECIPES, TRAINING_SET
    from exo_pin.training.run import run_training

    sets = evalsets(out / "evalsets", ("walking_slow", "walking_fast", "cgm23_spont"))
    budget = {net: {} for net in NETWORKS} if full else LOCO_BUDGET
    result: dict = {"budget": budget, "ranges": LOCO_RANGES, "train_minutes": {}, "nmse": {}}
    jobs = []
    for cls, rng in LOCO_RANGES.items():
        store = out / f"train_{cls}.zarr"
        t0 = time.perf_counter()
        generate(dataclasses.replace(TRAINING_SET, normative_speed_range=rng), store, progress=True)
        result["train_minutes"][f"generate_{cls}"] = (time.perf_counter() - t0) / 60
        for net in NETWORKS:
            model = out / f"model_{net}_{cls}"
            opts = dataclasses.replace(RECIPES[net].options, **budget[net])
            run_training(store, model, opts)
            result["train_minutes"][f"{net}_{cls}"] = training_record(model)
            result["nmse"][f"{net}_{cls}"] = nmse(model, sets)
            for s in SUBJECTS:
                for motion_cls in ("slow", "fast", "cgm23_spont"):
                    jobs.append((s, f"walking:{motion_cls}:{SECONDS:g}", "hybrid", str(model), f"{net}_{cls}"))
    result["runs"] = cached_runs(jobs + baseline_jobs(), out / "runs")
    return result


def training_record(model: Path) -> dict:
    """The training's epochs, minutes and stop reason, from the checkpoint's sidecar (a rerun keeps them)."""
    h = json.loads((model / "model.json").read_text())["history"]
    return {"epochs": len(h["train"]), "minutes": h["seconds"][-1] / 60 if h["seconds"] else 0.0,
            "stopped": h.get("stop_reason") or "epochs"}


def worst(row: dict) -> float:
    return max(row["max_abs_error_deg"])


def span(a: float, b: float) -> str:
    return f"{a:.2g}" if f"{a:.2g}" == f"{b:.2g}" else f"{a:.2g}-{b:.2g}"


def large(nmse_row: list[float]) -> float:
    return max(nmse_row[j] for j in LARGE)


def markdown(res: dict) -> str:
    from exo_pin.util.report import markdown_table

    lines = []
    ship = res["shipped"]
    rows = []
    for net in NETWORKS:
        rows.append([net] + [f"{x:.4g}" for x in ship["nmse"][net]["cgm23_spont"]]
                    + [f"{large(ship['nmse'][net][k]):.4g}" for k in ("walking_slow", "walking_fast")])
    lines += ["NMSE per joint on `cgm23_spont`, and the worst of the four joints that carry walking's torque (q1, q2, "
              "q4, q6) on the training classes' mean walking:", "",
              markdown_table(["network"] + [f"q{j}" for j in range(1, 8)] + ["q1/q2/q4/q6, walking_slow",
                                                                          "q1/q2/q4/q6, walking_fast"], rows), ""]
    rows = []
    by = {(r["subject"], r["controller"], r["network"]): r for r in ship["runs"]}
    for s in SUBJECTS:
        key = f"{s[0]:g}:{s[1]:g}"
        ref = by[(key, "pd_gravity", "-")]
        for ctl, net in [("hybrid", n) for n in NETWORKS] + [("ctc", "-"), ("pd_gravity", "-")]:
            r = by[(key, ctl, net)]
            share = r.get("feedback_rms_share")
            peak = max(a / b for a, b in zip(r["peak_abs_torque_nm"], r["reference_ideal_peak_nm"]) if b > 1.0)
            rows.append([f"{s[0]:g} in / {s[1]:g} lb", ctl if net == "-" else f"hybrid ({net})",
                         f"{worst(r):.4g}", f"{worst(r) / worst(ref):.3g}",
                         "-" if share is None else f"{share[1]:.2f} / {share[3]:.2f}", f"{peak:.2f}",
                         "yes" if r["diverged"] else "no"])
    lines += [f"Tracking `walking:cgm23_spont:{SECONDS:g}` (each subject's leg, 1 kHz, implicit scheme, the paper's "
              "setting):", "",
              markdown_table(["subject", "controller", "max error (deg)", "/ pd_gravity", "PD share (hip / knee flexion)",
                              "peak / ideal", "diverged"], rows), ""]
    if "loco" in res:
        lo = res["loco"]
        rows = []
        by = {(r["subject"], r["motion"], r["network"]): r for r in lo["runs"]}
        for net in NETWORKS:
            for cls in LOCO_RANGES:
                other = next(c for c in LOCO_RANGES if c != cls)
                label = f"{net}_{cls}"
                n = lo["nmse"][label]
                err = {m: max(worst(by[(f"{h:g}:{w:g}", f"walking:{m}:{SECONDS:g}", label)]) for h, w in SUBJECTS)
                       for m in (cls, other, "cgm23_spont")}
                share = max(max(by[(f"{h:g}:{w:g}", f"walking:{other}:{SECONDS:g}", label)]["feedback_rms_share"][j]
                                for j in (1, 3)) for h, w in SUBJECTS)
                tr = lo["train_minutes"][label]
                rows.append([net, cls, f"{large(n['walking_' + cls]):.4g}", f"{large(n['walking_' + other]):.4g}",
                             f"{large(n['cgm23_spont']):.4g}", f"{err[cls]:.4g}", f"{err[other]:.4g}",
                             f"{err['cgm23_spont']:.4g}", f"{err[other] / err[cls]:.2f}", f"{share:.2f}",
                             f"{tr['minutes']:.1f} ({tr['epochs']} epochs; {tr['stopped']})"])
        lines += ["Leave one class out: the worst NMSE of q1, q2, q4 and q6, and the hybrid's worst maximum error (deg) "
                  "over both subjects, on the class trained on (seen), the other class (unseen) and `cgm23_spont`; "
                  "*unseen / seen* is the error's ratio, *PD share* the feedback's largest share of hip or knee flexion "
                  "torque on the unseen class:", "",
                  markdown_table(["network", "trained on", "NMSE seen", "NMSE unseen", "NMSE cgm23_spont",
                                  "error seen", "error unseen", "error cgm23_spont", "unseen / seen", "PD share unseen",
                                  "training"], rows), ""]
        from exo_pin.training.recipes import RECIPES

        short = [net for net in NETWORKS if lo["budget"].get(net)]

        def ratio(net, pick=min):
            shipped = max(worst(r) for r in ship["runs"] if r["network"] == net)
            return pick(max(worst(by[(f"{h:g}:{w:g}", f"walking:cgm23_spont:{SECONDS:g}", f"{net}_{c}")])
                            for h, w in SUBJECTS) for c in LOCO_RANGES) / shipped
        if short:
            lines += ["The budgets against the recipes': " + "; ".join(
                f"`{net}` {max(lo['train_minutes'][f'{net}_{c}']['epochs'] for c in LOCO_RANGES)} epochs here, its recipe "
                f"{RECIPES[net].options.epochs} epochs" + (f" or {RECIPES[net].options.time_limit_s:g} s"
                                                             if RECIPES[net].options.time_limit_s else "")
                for net in short) + ". Its hybrid's error on `cgm23_spont` against the shipped model's (which saw both "
                "classes): " + ", ".join(f"`{net}` {span(ratio(net), ratio(net, max))} times" for net in short)
                + ". A family far from its shipped accuracy measures under-training as much as a class left out; "
                "`--full` runs the recipes' own budgets.", ""]
        base = []
        for ctl in ("ctc", "pd_gravity"):
            runs = {(r["subject"], r["motion"]): r for r in lo["runs"] if r["controller"] == ctl}
            cells = [max(worst(runs[(f"{h:g}:{w:g}", f"walking:{m}:{SECONDS:g}")]) for h, w in SUBJECTS)
                     for m in LOCO_RANGES]
            cgm = max(worst(r) for r in res["shipped"]["runs"] if r["controller"] == ctl)
            base.append([ctl] + [f"{c:.4g}" for c in cells] + [f"{cgm:.4g}"])
        lines += ["Beside them, with no network (worst maximum error over both subjects, deg):", "",
                  markdown_table(["controller", "walking:slow", "walking:fast", "cgm23_spont"], base), ""]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--output", required=True)
    ap.add_argument("--loco", action="store_true", help="also the leave-one-class-out check (about 90 minutes here)")
    ap.add_argument("--full", action="store_true", help="the check at the recipes' own budgets (about 2 x 65 minutes of "
                    "training here; use another --output than a short run's)")
    ap.add_argument("--tables", action="store_true", help="rewrite results.md from OUTPUT/results.json only")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "2")
    out = Path(args.output)
    if args.tables:
        res = json.loads((out / "results.json").read_text())
        for label in (res.get("loco") or {}).get("train_minutes", {}):
            if not label.startswith("generate_"):
                res["loco"]["train_minutes"][label] = training_record(out / f"model_{label}")
        if "loco" in res:
            have = {(r["subject"], r["motion"], r["controller"]) for r in res["loco"]["runs"]}
            res["loco"]["runs"] += [r for r in cached_runs(baseline_jobs(), out / "runs")
                                    if (r["subject"], r["motion"], r["controller"]) not in have]
        from exo_pin.util.writing import write_json, write_text

        write_json(out / "results.json", res)
        write_text(out / "results.md", markdown(res))
        print(markdown(res))
        return
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    res = {"shipped": shipped_part(out)}
    if args.loco:
        res["loco"] = loco_part(out, args.full)
    res["minutes"] = (time.perf_counter() - t0) / 60
    from exo_pin.util.provenance import machine_info
    from exo_pin.util.writing import write_json, write_text

    res["machine"] = machine_info()
    write_json(out / "results.json", res)
    write_text(out / "results.md", markdown(res))
    print(markdown(res))


if __name__ == "__main__":
    main()
