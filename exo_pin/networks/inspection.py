"""A structured model's learned terms beside Pinocchio's: ``exo-pin inspect``.

For a model that gives M, gravity and friction as separate terms (``separates_terms``: the
Lagrangian model), :func:`compare_with_model` evaluates them along a motion beside the subject's
Pinocchio model, :func:`plot_comparison` draws them and :func:`inspect_network` writes
``inspect.json`` and the figures. Pinocchio is imported only when a comparison runs.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import torch

from ..errors import ExoPinError
from ..features import subject_row
from ..util.writing import save_figure, write_text
from .base import InverseDynamicsModel

__all__ = ["compare_with_model", "plot_comparison", "inspect_network"]


def compare_with_model(net: InverseDynamicsModel, robot, trajectory, stride: int = 10) -> dict:
    """The learned M, gravity and friction beside Pinocchio's for ``robot`` (its subject) along
    ``trajectory`` (every ``stride``-th sample): M's eigenvalues, the gravity torques, and the
    friction curves over +-2 rad/s.

    Parameters
    ----------
    net : InverseDynamicsModel
        A model whose ``separates_terms`` is true (not changed: a float64 copy is evaluated).
    robot : Robot
        The subject's Pinocchio model (it must carry its subject).
    trajectory : Trajectory
        The motion the terms are compared along.
    stride : int, optional
        Every n-th sample of ``trajectory``.

    Returns
    -------
    dict
        Arrays (``t``, ``eig_model``/``eig_learned`` (n_samples, n), ``gravity_*``, ``v``,
        ``friction_*``) and a ``summary`` of scalar errors (M's relative Frobenius error, each
        joint's gravity RMS error, the learned and the model's eqs 41-43 parameters).

    Raises
    ------
    ExoPinError
        A model without separate terms, or a robot without its subject.
    """
    import pinocchio as pin

    from ..leg.dynamics import mass_matrix

    if not net.separates_terms:
        raise ExoPinError(f"network: this {net.kind} network is not a Lagrangian model (its M, "
                          "gravity and friction are not separate terms); train one with `exo-pin train --model lagrangian`")
    if robot.subject is None:
        raise ExoPinError("inspect: the robot has no subject (height and mass are the model's inputs)")
    q = trajectory.q[::stride]
    n = q.shape[0]
    data = robot.model.createData()
    sub = torch.as_tensor(subject_row(robot.subject)[None]).expand(n, -1)
    net = copy.deepcopy(net).double()  # the caller's network keeps its dtype
    with torch.no_grad():
        t = net.terms(torch.as_tensor(q), torch.zeros(n, net.n, dtype=torch.float64),
                               torch.zeros(n, net.n, dtype=torch.float64), sub)
    M_hat, g_hat = t["M"].numpy(), t["dV_dq"].numpy()
    M = np.array([mass_matrix(robot.model, data, x) for x in q])
    g = np.array([pin.computeGeneralizedGravity(robot.model, data, x).copy() for x in q])
    v = np.linspace(-2.0, 2.0, 801)
    with torch.no_grad():
        f_hat = net.friction(torch.as_tensor(np.repeat(v[:, None], net.n, axis=1))).numpy()
    f = robot.friction.torque(np.repeat(v[:, None], net.n, axis=1)) if robot.friction is not None else np.zeros_like(f_hat)
    rel = np.linalg.norm(M_hat - M, axis=(1, 2)) / np.linalg.norm(M, axis=(1, 2))
    learned = {k: x.detach().double().numpy().tolist() for k, x in net.friction_parameters().items()}
    fr = robot.friction
    model_fr = None if fr is None else {"breakaway_torque": fr.breakaway_torque.tolist(),
                                        "coulomb_torque": fr.coulomb_torque.tolist(), "viscous": fr.viscous.tolist(),
                                        "breakaway_velocity": fr.breakaway_velocity.tolist()}
    return {"t": trajectory.t[::stride], "eig_model": np.linalg.eigvalsh(M), "eig_learned": np.linalg.eigvalsh(M_hat),
            "gravity_model": g, "gravity_learned": g_hat, "v": v, "friction_model": f, "friction_learned": f_hat,
            "summary": {"mass_matrix_relative_error": {"median": float(np.median(rel)), "max": float(rel.max())},
                        "gravity_rms_error_nm": np.sqrt(((g_hat - g) ** 2).mean(axis=0)).tolist(),
                        "gravity_rms_nm": np.sqrt((g ** 2).mean(axis=0)).tolist(),
                        "friction_learned": learned, "friction_model": model_fr}}


def plot_comparison(result: dict, output) -> list[str]:
    """Three figures of :func:`compare_with_model`'s result into the folder ``output``: M's
    eigenvalues, the gravity torques, the friction curves (learned dashed, Pinocchio's solid).

    Parameters
    ----------
    result : dict
        :func:`compare_with_model`'s result.
    output : str or Path
        The folder (created).

    Returns
    -------
    list of str
        The figures' file names, in ``output``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    t, n = result["t"], result["eig_model"].shape[1]

    fig, ax = plt.subplots(figsize=(9, 5))
    for j in range(n):
        line, = ax.plot(t, result["eig_model"][:, j], lw=1.0)
        ax.plot(t, result["eig_learned"][:, j], "--", lw=1.0, color=line.get_color())
    ax.set_yscale("log")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("eigenvalues of M (kg m^2)")
    ax.set_title("M along the motion: Pinocchio (solid), learned (dashed)")
    fig.tight_layout()
    save_figure(fig, out / "mass_matrix_eigenvalues.png", dpi=110)
    plt.close(fig)
    written.append("mass_matrix_eigenvalues.png")
    for key, ylabel, name, x, xlabel in (
            ("gravity", "G{} (N m)", "gravity_torques.png", t, "t (s)"),
            ("friction", "friction{} (N m)", "friction_curves.png", result["v"], "joint velocity (rad/s)")):
        fig, axes = plt.subplots(n, 1, figsize=(8, 11), sharex=True)
        for j, a in enumerate(axes):
            a.plot(x, result[f"{key}_model"][:, j], lw=1.0, label="Pinocchio / eqs 41-43")
            a.plot(x, result[f"{key}_learned"][:, j], "--", lw=1.0, label="learned")
            a.set_ylabel(ylabel.format(j + 1))
        axes[0].legend(fontsize=8)
        axes[-1].set_xlabel(xlabel)
        fig.tight_layout()
        save_figure(fig, out / name, dpi=110)
        plt.close(fig)
        written.append(name)
    return written


def inspect_network(net: InverseDynamicsModel, robot, trajectory, output: str | Path, labels: dict | None = None) -> dict:
    """:func:`compare_with_model` and :func:`plot_comparison` into ``output``, with ``inspect.json``.

    Parameters
    ----------
    net : InverseDynamicsModel
        A model whose ``separates_terms`` is true.
    robot : Robot
        The subject's Pinocchio model (it must carry its subject).
    trajectory : Trajectory
        The motion the terms are compared along.
    output : str or Path
        The folder to write ``inspect.json`` and the three figures into.
    labels : dict, optional
        Entries put first in ``inspect.json`` (the command line: network, subject, trajectory).

    Returns
    -------
    dict
        What ``inspect.json`` holds: ``labels``, the comparison's summary and ``figures``.

    Raises
    ------
    ExoPinError
        A model without separate terms, or a robot without its subject.
    """
    result = compare_with_model(net, robot, trajectory)
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    figs = plot_comparison(result, out)
    summary = {**(labels or {}), **result["summary"], "figures": figs}
    write_text(out / "inspect.json", json.dumps(summary, indent=2))
    return summary
