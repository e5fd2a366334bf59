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

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..controllers import make_controller, network_for
from ..errors import ExoPinError
from ..leg.model import Robot, load_subject
from ..leg.subject import DEFAULT_HEIGHT_IN, DEFAULT_WEIGHT_LB, Subject
from ..motion.movements import DEFAULT_SPEED_DEG_S, paper_motion
from ..paper import TABLE2_HEIGHTS_IN, TABLE2_WEIGHTS_LB
from ..sampling import Sampling
from ..sim.simulator import Plant, simulate
from ..util.report import markdown_table
from ..util.writing import write_text

__all__ = ["one_way", "two_way", "tracking_errors", "anova_tables", "format_one_way", "format_two_way", "summary_table",
           "anova_report", "write_report", "DEFAULT_FIXED_HEIGHT_IN", "DEFAULT_FIXED_WEIGHT_LB"]

# Our choices, not the paper's (it prints neither the speed, DEFAULT_SPEED_DEG_S of motions, nor
# the subject held fixed in Tables 4-5):
DEFAULT_FIXED_HEIGHT_IN = DEFAULT_HEIGHT_IN
"""Height held fixed in Table 4 (the nearest level is used): the default subject's."""
DEFAULT_FIXED_WEIGHT_LB = DEFAULT_WEIGHT_LB
"""Weight held fixed in Table 5 (the nearest level is used): the default subject's."""


def one_way(groups: list[np.ndarray]) -> dict:
    """One-way ANOVA table (Tables 4-5), sums of squares computed here, F and p by scipy's ``f_oneway``.

    Parameters
    ----------
    groups : list of array_like
        The observations of each group (flattened).

    Returns
    -------
    dict
        ``columns`` (SS, df, MS, F, p), ``error`` (SS, df, MS) and ``total`` (SS, df).

    Raises
    ------
    ExoPinError
        Fewer than two groups, or a group of fewer than two observations.
    """
    from scipy.stats import f_oneway

    groups = [np.asarray(g, dtype=float).ravel() for g in groups]
    if len(groups) < 2 or any(g.size < 2 for g in groups):
        raise ExoPinError("one_way: need at least two groups of at least two observations")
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
    """Two-way ANOVA with interaction (statsmodels' ``anova_lm`` on an OLS fit, type II sums of squares).

    Parameters
    ----------
    values : array_like
        The observations.
    a, b : array_like
        Each observation's level of the two factors.
    names : tuple of str
        The factors' names in the table.

    Returns
    -------
    dict
        Per source (``names[0]``, ``names[1]``, their interaction ``A x B``, ``error``): SS, df, MS
        and, but for the error, F and p.
    """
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


def tracking_errors(robots: Sequence[Robot], controller: str = "hybrid", mode: str = "simultaneous",
                    speed_deg_s: float = DEFAULT_SPEED_DEG_S, sampling: Sampling | None = None,
                    progress: bool = True, net=None) -> list[np.ndarray]:
    """Signed tracking errors of ``controller`` on each robot's subject: the observations of Tables 4-5.

    Parameters
    ----------
    robots : sequence of Robot
        One model per subject (``robot.subject``), the controller's and the plant's.
    controller : str
        A name of :data:`exo_pin.controllers.CONTROLLERS`.
    mode, speed_deg_s : str, float
        Fig 10's movement and its joint speed (:func:`exo_pin.motion.movements.paper_motion`).
    sampling : Sampling, optional
        The loop (:class:`exo_pin.sampling.Sampling`; default the paper's: 1 kHz, continuous, ``implicit``).
    progress : bool
        Show a progress bar on stderr.
    net : InverseDynamicsModel, str or Path, optional
        The hybrid's network (:func:`exo_pin.controllers.network_for`; default the shipped ``lagrangian``).

    Returns
    -------
    list of ndarray
        Per robot, ``(samples, 7)`` errors q_ref - q, deg.

    Raises
    ------
    RuntimeError
        A run diverged (the study needs every subject's run).
    """
    from tqdm import tqdm

    sampling = Sampling.of(sampling)
    net = network_for([controller], net)
    traj = paper_motion(mode, speed_deg_s, sampling.rate_hz)
    out = []
    for robot in tqdm(robots, desc=f"anova {controller}", unit="subject", disable=not progress, leave=False):
        ctl = make_controller(controller, robot, sampling=sampling, net=net)
        res = simulate(ctl, Plant(robot), traj, sampling)
        if res.diverged:
            raise RuntimeError(f"anova: {controller} diverged for {robot.subject}: {res.message}")
        out.append(np.degrees(res.error))
    return out


def anova_tables(heights_in=TABLE2_HEIGHTS_IN, weights_lb=TABLE2_WEIGHTS_LB,
                 fixed_height_in: float = DEFAULT_FIXED_HEIGHT_IN, fixed_weight_lb: float = DEFAULT_FIXED_WEIGHT_LB,
                 coefficients: str | Path = "paper", **kwargs) -> dict:
    """Tables 4 and 5 per joint, and the two-way table over the full heights x weights grid.

    Parameters
    ----------
    heights_in, weights_lb : sequence of float
        The levels, in and lb (default Table 2's).
    fixed_height_in : float
        Table 4's height (weights vary), in; the nearest level is used.
    fixed_weight_lb : float
        Table 5's weight (heights vary), lb; the nearest level is used.
    coefficients : str or Path
        The anthropometric coefficient set; each subject's model is rendered once with it.
    **kwargs
        Passed to :func:`tracking_errors` (``controller``, ``mode``, ``speed_deg_s``, ``net``, ...).

    Returns
    -------
    dict
        The levels used, ``samples_per_group``, ``table4_weight`` and ``table5_height`` (a
        :func:`one_way` table per joint), ``two_way`` (a :func:`two_way` table per joint) and
        each subject's maximum |error| per joint.
    """
    heights_in, weights_lb = list(heights_in), list(weights_lb)
    grid = [(h, w) for h in heights_in for w in weights_lb]
    robots = [load_subject(Subject.from_imperial(h, w), coefficients, geometry=False) for h, w in grid]
    errs = dict(zip(grid, tracking_errors(robots, **kwargs)))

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


_HEAD = ["Source", "SS", "df", "MS", "F", "Prob>F"]
"""The columns of the paper's ANOVA tables (Tables 4-5, MATLAB's ``anova1`` layout)."""
DIGITS = 6
"""Significant digits of the ANOVA tables: MATLAB's ``anova1`` table, as Tables 4-5 print (1.73913e-67)."""


def format_one_way(t: dict, joint: int) -> str:
    """One joint's one-way table in the paper's layout (Tables 4-5: Source, SS, df, MS, F, Prob>F).

    Parameters
    ----------
    t : dict
        A :func:`one_way` table.
    joint : int
        The joint's number, 1-7.

    Returns
    -------
    str
        The table in Markdown, under ``Joint N:``.
    """
    c, e, tot = t["columns"], t["error"], t["total"]
    rows = [["Columns", c["SS"], c["df"], c["MS"], c["F"], c["p"]],
            ["Error", e["SS"], e["df"], e["MS"], None, None],
            ["Total", tot["SS"], tot["df"], None, None, None]]
    return "\n".join([f"Joint {joint}:", "", markdown_table(_HEAD, rows, DIGITS), ""])


def format_two_way(t: dict, joint: int) -> str:
    """One joint's two-way table (height, weight, their interaction, error).

    Parameters
    ----------
    t : dict
        A :func:`two_way` table.
    joint : int
        The joint's number, 1-7.

    Returns
    -------
    str
        The table in Markdown, under ``Joint N:``.
    """
    rows = [[src, r["SS"], r["df"], r["MS"], r.get("F"), r.get("p")] for src, r in t.items()]
    return "\n".join([f"Joint {joint}:", "", markdown_table(_HEAD, rows, DIGITS), ""])


def summary_table(t: dict) -> str:
    """One row per joint: F, p and eta^2 (share of the variance the factor explains) of Tables 4 and 5,
    and F of the two-way table's three effects with the interaction's p.

    Parameters
    ----------
    t : dict
        :func:`anova_tables`' result.

    Returns
    -------
    str
        A Markdown table.
    """
    head = ["joint", "T4 weight F", "T4 p", "T4 eta^2", "T5 height F", "T5 p", "T5 eta^2", "2-way height F", "weight F",
            "height x weight F", "interaction p"]
    rows = []
    for j, (a, b, c) in enumerate(zip(t["table4_weight"], t["table5_height"], t["two_way"])):
        eta = [x["columns"]["SS"] / x["total"]["SS"] if x["total"]["SS"] > 0 else 0.0 for x in (a, b)]
        rows.append([j + 1, a["columns"]["F"], a["columns"]["p"], eta[0], b["columns"]["F"], b["columns"]["p"], eta[1],
                     c["height"]["F"], c["weight"]["F"], c["height x weight"]["F"], c["height x weight"]["p"]])
    return markdown_table(head, rows, DIGITS)


def anova_report(t: dict, controller: str = "hybrid", mode: str = "simultaneous",
                 speed_deg_s: float = DEFAULT_SPEED_DEG_S) -> str:
    """The Markdown report of :func:`anova_tables`' result: what ``exo-pin anova`` prints and writes to ``anova.md``.

    Parameters
    ----------
    t : dict
        :func:`anova_tables`' result.
    controller, mode : str
        The controller and the movement ``t`` was computed with (for the title).
    speed_deg_s : float
        The movement's joint speed, deg/s (for the title).

    Returns
    -------
    str
        The summary, Table 4 (one-way across weights), Table 5 (one-way across heights) and the
        two-way table, per joint.
    """
    weights, heights = t["weights_lb"], t["heights_in"]
    lines = [f"# ANOVA of the {controller} controller's tracking error ({mode}, {speed_deg_s:g} deg/s)", "",
             f"Observations: signed per-sample errors (deg), {t['samples_per_group']} per subject. See exo_pin.studies.anova "
             "for the caveat on autocorrelated samples.", "",
             "## Summary (F statistics and p-values per joint)", "", summary_table(t), "",
             f"## Table 4: across weights {', '.join(f'{w:g}' for w in weights)} lb at {t['fixed_height_in']:g} in", ""]
    lines += [format_one_way(x, j + 1) for j, x in enumerate(t["table4_weight"])]
    lines += [f"## Table 5: across heights {', '.join(f'{h:g}' for h in heights)} in at {t['fixed_weight_lb']:g} lb",
              ""]
    lines += [format_one_way(x, j + 1) for j, x in enumerate(t["table5_height"])]
    lines += ["## Two-way: height x weight with interaction (statsmodels, type II)", ""]
    lines += [format_two_way(x, j + 1) for j, x in enumerate(t["two_way"])]
    return "\n".join(lines)


def write_report(t: dict, output: str | Path, controller: str = "hybrid", mode: str = "simultaneous",
                 speed_deg_s: float = DEFAULT_SPEED_DEG_S) -> str:
    """Write ``anova.json`` (``t``) and ``anova.md`` (:func:`anova_report`) into a folder.

    Parameters
    ----------
    t : dict
        :func:`anova_tables`' result.
    output : str or Path
        The folder.
    controller, mode : str
        The controller and the movement ``t`` was computed with.
    speed_deg_s : float
        The movement's joint speed, deg/s.

    Returns
    -------
    str
        The report's text.
    """
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "anova.json", json.dumps(t, indent=1))
    text = anova_report(t, controller, mode, speed_deg_s)
    write_text(out / "anova.md", text)
    return text
