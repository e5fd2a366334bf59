"""Robustness to the subject, as the paper's ANOVA (section 5, Tables 4-5), and a two-way table.

Observations are the per-sample signed tracking errors (deg) of one joint, grouped by the
subject's weight at a fixed height (Table 4) or by height at a fixed weight (Table 5), as the
paper does. One-way tables: sums of squares computed here, F and p from ``scipy.stats.f_oneway``
(the test checks the two agree). Two-way (height x weight, with interaction): statsmodels'
``anova_lm`` on an OLS fit, the maintained implementation of the factorial table (type II sums
of squares), rather than our own algebra. The paper's groups are six (df = 5) although Table 2
has 11 weights and 5 heights; we use Table 2's levels.

Caveat the paper does not state: consecutive samples of one run are strongly autocorrelated,
so they are not independent observations and the p-values are far too small if anything
differs; the F statistic is still a fair measure of how much the subject explains.
"""

from __future__ import annotations

import numpy as np

from .controllers import make_controller
from .model import load_subject
from .motions import paper_motion
from .simulate import Plant, simulate
from .subject import Subject

__all__ = ["one_way", "two_way", "tracking_errors", "anova_tables", "format_one_way", "format_two_way", "summary_table"]


def one_way(groups: list[np.ndarray]) -> dict:
    """One-way ANOVA table (Tables 4-5): SS, df, MS for columns, error and total; F, p."""
    from scipy.stats import f_oneway

    groups = [np.asarray(g, dtype=float).ravel() for g in groups]
    if len(groups) < 2 or any(g.size < 2 for g in groups):
        raise ValueError("one_way: need at least two groups of at least two observations")
    allx = np.concatenate(groups)
    grand = allx.mean()
    ss_b = float(sum(g.size * (g.mean() - grand) ** 2 for g in groups))
    ss_w = float(sum(((g - g.mean()) ** 2).sum() for g in groups))
    df_b, df_w = len(groups) - 1, allx.size - len(groups)
    ms_b, ms_w = ss_b / df_b, ss_w / df_w
    res = f_oneway(*groups)
    return {"columns": {"SS": ss_b, "df": df_b, "MS": ms_b, "F": float(res.statistic), "p": float(res.pvalue)},
            "error": {"SS": ss_w, "df": df_w, "MS": ms_w}, "total": {"SS": ss_b + ss_w, "df": allx.size - 1}}


def two_way(values: np.ndarray, a: np.ndarray, b: np.ndarray, names: tuple[str, str] = ("height", "weight")) -> dict:
    """Two-way ANOVA with interaction of ``values`` on factors ``a`` and ``b`` (statsmodels, type II)."""
    import pandas as pd
    import statsmodels.api as sm
    from statsmodels.formula.api import ols

    df = pd.DataFrame({"y": np.asarray(values, dtype=float), "A": np.asarray(a), "B": np.asarray(b)})
    fit = ols("y ~ C(A) * C(B)", data=df).fit()
    table = sm.stats.anova_lm(fit, typ=2)
    label = {"C(A)": names[0], "C(B)": names[1], "C(A):C(B)": f"{names[0]} x {names[1]}", "Residual": "error"}
    out = {}
    for idx, row in table.iterrows():
        r = {"SS": float(row["sum_sq"]), "df": int(row["df"]), "MS": float(row["sum_sq"] / row["df"])}
        if idx != "Residual":
            r["F"], r["p"] = float(row["F"]), float(row["PR(>F)"])
        out[label[idx]] = r
    return out


def tracking_errors(subjects: list[Subject], controller: str = "hybrid", mode: str = "simultaneous",
                    speed_deg_s: float = 100.0, control_rate_hz: float = 1000.0, coefficients: str = "paper",
                    progress: bool = True) -> list[np.ndarray]:
    """Signed tracking errors (deg), ``(samples, 7)``, of ``controller`` for each subject."""
    from tqdm import tqdm

    traj = paper_motion(mode, speed_deg_s, control_rate_hz)
    out = []
    for s in tqdm(subjects, desc=f"anova {controller}", unit="subject", disable=not progress, leave=False):
        robot = load_subject(s, coefficients, geometry=False)
        res = simulate(make_controller(controller, robot), Plant(robot), traj, control_rate_hz=control_rate_hz)
        if res.diverged:
            raise RuntimeError(f"anova: {controller} diverged for {s}: {res.message}")
        out.append(np.degrees(res.error))
    return out


def anova_tables(heights_in, weights_lb, fixed_height_in: float = 70.0, fixed_weight_lb: float = 170.0,
                 **kwargs) -> dict:
    """Tables 4 (weights at ``fixed_height_in``) and 5 (heights at ``fixed_weight_lb``) per joint, and the
    two-way table over the full heights x weights grid, per joint."""
    heights_in, weights_lb = list(heights_in), list(weights_lb)
    grid = [(h, w) for h in heights_in for w in weights_lb]
    errs = dict(zip(grid, tracking_errors([Subject.from_imperial(h, w) for h, w in grid], **kwargs)))

    def nearest(levels, x):
        return min(levels, key=lambda v: abs(v - x))

    h0, w0 = nearest(heights_in, fixed_height_in), nearest(weights_lb, fixed_weight_lb)
    n_j = next(iter(errs.values())).shape[1]
    table4 = [one_way([errs[(h0, w)][:, j] for w in weights_lb]) for j in range(n_j)]
    table5 = [one_way([errs[(h, w0)][:, j] for h in heights_in]) for j in range(n_j)]
    n = next(iter(errs.values())).shape[0]
    a = np.repeat([h for h, _ in grid], n)
    b = np.repeat([w for _, w in grid], n)
    two = [two_way(np.concatenate([errs[k][:, j] for k in grid]), a, b) for j in range(n_j)]
    return {"fixed_height_in": h0, "fixed_weight_lb": w0, "heights_in": heights_in, "weights_lb": weights_lb,
            "samples_per_group": n, "table4_weight": table4, "table5_height": table5, "two_way": two,
            "group_max_abs_error_deg": {f"{h:g}in_{w:g}lb": np.abs(e).max(axis=0).tolist() for (h, w), e in errs.items()}}


def _g(x: float) -> str:
    return f"{x:.6g}"


def format_one_way(t: dict, joint: int) -> str:
    """One joint's one-way table in the paper's layout (Source, SS, df, MS, F, Prob>F)."""
    c, e, tot = t["columns"], t["error"], t["total"]
    return "\n".join([
        f"Joint {joint}:", "", "| Source | SS | df | MS | F | Prob>F |", "|---|---|---|---|---|---|",
        f"| Columns | {_g(c['SS'])} | {c['df']} | {_g(c['MS'])} | {_g(c['F'])} | {_g(c['p'])} |",
        f"| Error | {_g(e['SS'])} | {e['df']} | {_g(e['MS'])} | | |",
        f"| Total | {_g(tot['SS'])} | {tot['df']} | | | |", ""])


def format_two_way(t: dict, joint: int) -> str:
    """One joint's two-way table."""
    lines = [f"Joint {joint}:", "", "| Source | SS | df | MS | F | Prob>F |", "|---|---|---|---|---|---|"]
    for src, r in t.items():
        lines.append(f"| {src} | {_g(r['SS'])} | {r['df']} | {_g(r['MS'])} | {_g(r['F']) if 'F' in r else ''} | "
                     f"{_g(r['p']) if 'p' in r else ''} |")
    return "\n".join(lines + [""])


def summary_table(t: dict) -> str:
    """One row per joint: F, p and eta^2 (share of the variance the factor explains) of Tables 4 and 5,
    and F of the two-way table's three effects with the interaction's p."""
    head = ["joint", "T4 weight F", "T4 p", "T4 eta^2", "T5 height F", "T5 p", "T5 eta^2", "2-way height F", "weight F",
            "height x weight F", "interaction p"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for j, (a, b, c) in enumerate(zip(t["table4_weight"], t["table5_height"], t["two_way"])):
        eta = [x["columns"]["SS"] / x["total"]["SS"] if x["total"]["SS"] > 0 else 0.0 for x in (a, b)]
        row = [j + 1, a["columns"]["F"], a["columns"]["p"], eta[0], b["columns"]["F"], b["columns"]["p"], eta[1],
               c["height"]["F"],
               c["weight"]["F"], c["height x weight"]["F"], c["height x weight"]["p"]]
        lines.append("| " + " | ".join(_g(x) if isinstance(x, float) else str(x) for x in row) + " |")
    return "\n".join(lines)
