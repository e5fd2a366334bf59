"""``exo-pin train``: one training run from a data set to a checkpoint with its report.

Writes ``model.safetensors`` + ``model.json`` (architecture, provenance, options, history,
metrics), ``curves.png`` (Fig 11) and ``metrics.json``. Metrics (per-joint RMSE and NMSE) are
computed on the test split and on every extra data set given (held-out subjects, speeds,
gait motions).

Provenance, so that a model can be traced without the machine it was trained on: the data
set's configuration and its SHA-256 (:meth:`~exo_pin.dataset.plan.GenerationConfig.hash`), the
parent checkpoint's tensor SHA-256 when training continues from one, and the package version
and git commit.
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import torch

from ..dataset.lock import folder_lock
from ..dataset.reader import open_dataset
from ..errors import ExoPinError
from ..networks.checkpoint import resolve, save
from ..networks.registry import MODELS, build, model_class
from ..paper import PAPER_HIDDEN
from ..util.provenance import package_provenance
from ..util.writing import write_json
from .checks import (
    ADAM_EPOCHS,
    LM_EPOCHS,
    STATE_FILES,
    adam_batch,
    check_init,
    check_rows,
    check_states,
    data_identity,
    run_identity,
    split_notes,
)
from .history import History
from .metrics import evaluate, nmse_normaliser, plot_curves
from .optimizers import fit_scalers, joint_loss_weights, train_adam, train_lm

__all__ = ["TrainOptions", "run_training", "nmse_normaliser", "evaluate_checkpoint", "metrics_table"]

EVAL_ROWS = 200_000


OPTIMIZERS = ("lm", "adam", "adam+lm")
LM_MAX_PARAMETERS = 3000
"""LM's J'J is P x P: above this many weights (the wide MLP has 20,487) it is refused."""


@dataclass(frozen=True)
class TrainOptions:
    """Options of :func:`run_training` (see ``exo-pin train --help``).

    Parameters
    ----------
    optimizer : {"lm", "adam", "adam+lm"}, optional
        None: ``lm`` for the paper's architecture (as the paper), ``adam`` for wider ones and
        the Lagrangian model. ``adam+lm``: Adam, then LM fine-tuning from its weights.
    epochs : int, optional
        Epochs (default: LM 1000 with early stopping, Adam 20).
    lr : float, optional
        Adam's peak learning rate.
    batch_size : int, optional
        Adam's minibatch rows (default :data:`~exo_pin.training.checks.ADAM_BATCH`, 4096, or every
        training row kept where there are fewer, said in one line; one given above them is refused).
    stride : int, optional
        Use every n-th row (10: the paper's downsample).
    lm_samples : int, optional
        Training rows for LM, drawn from the training split (at least 10).
    seed : int, optional
        Of the 70/15/15 split, the samples and the initialisation.
    time_limit_s : float, optional
        Stop training (``adam+lm``: Adam) after this many seconds.
    progress : bool, optional
        Show progress on stderr.
    init : str, optional
        A checkpoint folder, or a shipped network's name, to start from (e.g. LM fine-tuning after Adam).
    model : str, optional
        The architecture, a key of :data:`~exo_pin.networks.registry.MODELS` (``paper``: the
        23-21-14-7-7 MLP, the default; ``wide``; ``lagrangian``).
    hidden : tuple of int, optional
        Hidden widths instead of the architecture's own.
    scaler : {"standard", "minmax"}, optional
        The MLP's input and output scaling.
    loss : {"nmse", "mse"}, optional
        ``nmse``: each joint's squared error over its torque variance; ``mse``: on scaled outputs
        (the paper's).
    family_weights : tuple of (str, float), optional
        Loss weight per data family (:data:`~exo_pin.dataset.plan.FAMILIES`).
    family_strides : tuple of (str, int), optional
        Keep every n-th row of a family (per-family sampling).
    lm_epochs : int, optional
        LM epochs after Adam (``adam+lm``; default 1000, early stopping).
    lm_time_limit_s : float, optional
        Stop LM after this many seconds (``adam+lm``).

    Raises
    ------
    ExoPinError
        An unknown optimizer, model, scaler, loss or family, or a value out of range.
    """

    optimizer: str | None = None
    epochs: int | None = None
    lr: float = 1e-2
    batch_size: int | None = None
    stride: int = 1
    lm_samples: int = 20_000
    seed: int = 0
    time_limit_s: float | None = None
    progress: bool = True
    init: str | None = None
    model: str = "paper"
    hidden: tuple[int, ...] | None = None
    scaler: str = "standard"
    loss: str = "nmse"
    family_weights: tuple[tuple[str, float], ...] = ()
    family_strides: tuple[tuple[str, int], ...] = ()
    lm_epochs: int | None = None
    lm_time_limit_s: float | None = None

    def __post_init__(self) -> None:
        from ..dataset.plan import FAMILIES
        from ..networks.mlp import SCALERS

        if self.optimizer is not None and self.optimizer not in OPTIMIZERS:
            raise ExoPinError(f"optimizer: expected one of {', '.join(OPTIMIZERS)}, got {self.optimizer!r}")
        if self.model not in MODELS:
            raise ExoPinError(f"model: expected one of {', '.join(MODELS)}, got {self.model!r}")
        if self.hidden is not None and (not self.hidden or any(int(h) != h or h < 1 for h in self.hidden)):
            raise ExoPinError(f"hidden: expected positive whole layer sizes, got {self.hidden!r}")
        if self.scaler not in SCALERS:
            raise ExoPinError(f"scaler: expected one of {', '.join(SCALERS)}, got {self.scaler!r}")
        if self.loss not in ("nmse", "mse"):
            raise ExoPinError(f"loss: expected nmse or mse, got {self.loss!r}")
        for fam, w in self.family_weights:
            if fam not in FAMILIES or not (w >= 0 and w < float("inf")):
                raise ExoPinError(f"family weight: expected FAMILY=W with FAMILY one of {', '.join(FAMILIES)} and W >= 0, "
                                  f"got {fam}={w}")
        for fam, n in self.family_strides:
            if fam not in FAMILIES or int(n) != n or n < 1:
                raise ExoPinError(f"family stride: expected FAMILY=N with FAMILY one of {', '.join(FAMILIES)} and N a "
                                  f"whole number >= 1, got {fam}={n}")
        for name, value, least in (("epochs", self.epochs, 1), ("lm_epochs", self.lm_epochs, 1), ("stride", self.stride, 1),
                                   ("lm_samples", self.lm_samples, 10), ("batch_size", self.batch_size, 1)):
            if value is not None and (int(value) != value or value < least):
                raise ExoPinError(f"{name}: expected a whole number >= {least}, got {value!r}", option=name)
        for name, value in (("lr", self.lr), ("time_limit_s", self.time_limit_s), ("lm_time_limit_s", self.lm_time_limit_s)):
            if value is not None and not 0 < value < float("inf"):
                raise ExoPinError(f"{name}: expected a positive finite number, got {value!r}", option=name)

    @property
    def architecture(self) -> tuple[int, ...]:
        """The hidden widths: ``hidden``, or those of the named ``model``."""
        return tuple(self.hidden) if self.hidden else MODELS[self.model].hidden

    @property
    def resolved_optimizer(self) -> str:
        """``optimizer``, or its default: ``lm`` for the paper's architecture where LM applies, else ``adam``."""
        lm = model_class(self.model).lm_applies and self.architecture == PAPER_HIDDEN
        return self.optimizer or ("lm" if lm else "adam")

    def new_network(self, ds, fit: bool = True) -> torch.nn.Module:
        """A fresh network of these options, its scalers fitted to the data set ``ds``, with the
        leg's armature (the motors': no subject dependence) for a kind whose M includes it.

        Parameters
        ----------
        ds : Dataset
            The training set.
        fit : bool, optional
            Fit the scalers (a pass over the store); False: leave that to :func:`fit_scalers`.

        Returns
        -------
        InverseDynamicsModel
        """
        from ..leg.model import load_subject
        from ..leg.subject import DEFAULT_SUBJECT

        armature = load_subject(DEFAULT_SUBJECT, geometry=False).armature
        net = build(self.model, ds.layout.nv, self.architecture, scaler=self.scaler, armature=armature)
        if fit:
            fit_scalers(net, ds)
        return net


def _per_family(pairs, dtype=float):
    """One value per :data:`~exo_pin.dataset.plan.FAMILIES` entry (default 1) from (family, value) pairs; None if none."""
    import numpy as np

    from ..dataset.plan import FAMILIES

    if not pairs:
        return None
    w = np.ones(len(FAMILIES), dtype=dtype)
    for fam, value in pairs:
        w[FAMILIES.index(fam)] = value
    return w


def run_training(data: str | Path, output: str | Path, opts: TrainOptions = TrainOptions(),
                 evals: dict[str, str | Path] | None = None) -> dict:
    """Train on ``data`` and write the checkpoint and report into ``output``.

    Metrics: per-joint RMSE (N m) and NMSE (divided by :func:`nmse_normaliser`) on the test
    split and on every ``evals`` store.

    Before any work it refuses what cannot train (:mod:`exo_pin.training.checks`): a state in ``output`` of
    another run (another store, or an option that shapes the weights changed), an ``init`` network the
    architecture options do not describe, options that leave no training row or no step. Resumable: the
    optimiser's state is saved after every epoch in ``output/train_state_*.pt``; the same command after an
    interruption (a kill, a full disk) continues from there. A finished run's state is kept, so rerunning
    it is cheap. Every file is written to a temporary name and renamed into place (:mod:`exo_pin.util.writing`).

    Parameters
    ----------
    data : str or Path
        The training store.
    output : str or Path
        The checkpoint folder (created).
    opts : TrainOptions, optional
        The options.
    evals : dict of str to str or Path, optional
        More stores to evaluate on, by name.

    Returns
    -------
    dict
        The report the sidecar holds: provenance (``trained_on``, ``parent``, ``package``),
        ``options``, ``history``, ``train_seconds`` and ``metrics``.

    Raises
    ------
    ExoPinError
        A store that is not a training set, holds no finished runs or too few for the options,
        ``output`` in use by another training (its lock, :mod:`~exo_pin.dataset.lock`), a state of
        another run in ``output``, an ``init`` of another architecture, LM asked of a
        network it cannot fit, or a write the file system refused (:class:`~exo_pin.errors.WriteError`).
    CheckpointError
        (an ``ExoPinError``) An ``init`` checkpoint that cannot be loaded.
    TrainingDiverged
        The loss became non-finite (exit status 1); the last finite epoch's state is kept.
    """
    ds = open_dataset(data, option="--data")
    if len(ds) == 0:
        raise ExoPinError(f"--data: {data} holds no finished runs", option="--data")
    _refuse_evaluation_only(ds, data)
    extra = {name: _eval_set(name, path) for name, path in (evals or {}).items()}
    with folder_lock(output, "--output", "--output"):  # one training per folder: a second is refused in one line
        return _run_locked(ds, data, Path(output), opts, extra)


def _run_locked(ds, data, out: Path, opts: TrainOptions, extra: dict) -> dict:
    """:func:`run_training` once it holds the checkpoint folder's lock."""
    optimizer = opts.resolved_optimizer
    torch.manual_seed(opts.seed)
    net, parent = _starting_network(ds, opts)
    counts = check_rows(ds, opts, optimizer, data)
    batch, note = adam_batch(opts, counts, data)
    opts = replace(opts, batch_size=batch)  # what the run uses, and what its state and sidecar record
    identity = run_identity(opts, optimizer, data_identity(ds.config_sha256, len(ds)), parent and parent["sha256"])
    check_states(out, identity, data)
    if "lm" in optimizer.split("+") and not net.lm_applies:
        raise ExoPinError(f"optimizer: LM fits the MLPs; train the {net.kind} model with --optimizer adam")
    if "lm" in optimizer.split("+") and net.n_parameters() > LM_MAX_PARAMETERS:
        raise ExoPinError(f"optimizer: LM needs a {net.n_parameters()}^2 matrix for this network's {net.n_parameters()} "
                          f"weights; use --optimizer adam (LM is for networks up to {LM_MAX_PARAMETERS} weights)")
    normaliser = nmse_normaliser(ds, opts.seed)
    if opts.loss == "nmse" and not any(v > 0 for v in normaliser["torque_variance"]):
        raise ExoPinError(f"--loss: no joint's torque varies in the test split of {data}, so NMSE is undefined; "
                          "use --loss mse", option="--loss")
    notes = ([note] if note is not None and "adam" in optimizer.split("+") else []) + split_notes(counts, data, len(ds))
    if normaliser["what"].startswith("whole store, training split") and not any("NMSE" in line for line in notes):
        notes.append(f"exo-pin: note: --loss: the test rows of {data} do not vary (a store of {len(ds)} rows); NMSE "
                     "divides by the training split's torque variance")
    for line in notes:  # every refusal is behind: what this run does differently on small data, one line each
        print(line, file=sys.stderr, flush=True)
    out.mkdir(parents=True, exist_ok=True)
    if not opts.init:
        fit_scalers(net, ds)
    t0 = time.perf_counter()
    hist, jw, test = _train(net, ds, opts, optimizer, normaliser, out, identity)
    seconds = time.perf_counter() - t0
    metrics = {} if test is None else {"test": evaluate(net, *test, normaliser["torque_variance"])}
    for name, eds in extra.items():
        metrics[name] = evaluate(net, *eds.load(max_rows=EVAL_ROWS), normaliser["torque_variance"])
    plot_curves(hist, out / "curves.png", title=f"Training ({optimizer}), Fig 11")
    report = {
        "trained_on": ds.provenance() | {"coefficients": (ds.config or {}).get("coefficients"), "families": ds.families()},
        "evaluated_on": {name: eds.config_sha256 for name, eds in extra.items()},
        "parent": parent,
        "package": package_provenance(),
        "options": asdict(opts) | {"optimizer": optimizer},
        "loss_joint_weights": None if jw is None else [float(v) for v in jw],
        "nmse_normaliser": normaliser,
        "history": asdict(hist),
        "train_seconds": seconds,
        "metrics": metrics,
    }
    save(net, out, report)
    write_json(out / "metrics.json", metrics)
    return report


def _refuse_evaluation_only(ds, data) -> None:
    """Refuse a store holding an evaluation-only walking source (``cgm23_spont``): it measures walking the
    networks never saw, so no network may train on it."""
    from ..motion.walking import EVALUATION_CLASSES

    held = sorted(set((ds.config or {}).get("walking") or ()) & set(EVALUATION_CLASSES))
    if held:
        raise ExoPinError(f"--data: {data} holds the walking of {', '.join(held)}, which is for evaluation only (it "
                          "measures walking no network saw); train on a store without it", option="--data")


def _eval_set(name: str, path: str | Path):
    """An ``--eval`` store, opened now: one with no finished rows is refused before any work."""
    eds = open_dataset(path, option="--eval")
    if len(eds) == 0:
        raise ExoPinError(f"--eval: {name}={path} holds no finished runs to evaluate on", option="--eval")
    return eds


def _starting_network(ds, opts: TrainOptions) -> tuple[torch.nn.Module, dict | None]:
    """The network training starts from, its scalers not yet fitted (a fresh one), or ``--init``'s with its
    own (checked against the architecture options); and the ``parent`` record. ``--init`` is a checkpoint
    folder or a shipped network's name, copied: training never reaches the network other callers share."""
    if not opts.init:
        return opts.new_network(ds, fit=False), None
    net = resolve(opts.init, copy=True)  # continue from a checkpoint (e.g. LM fine-tuning after Adam): its scalers too
    parent_meta = net.metadata
    check_init(net, opts, opts.init)
    parent = {"sha256": parent_meta.get("sha256"), "trained_on": (parent_meta.get("trained_on") or {}).get("config_sha256"),
              "options": parent_meta.get("options")}
    return net, parent


def _train(net, ds, opts: TrainOptions, optimizer: str, normaliser: dict, out: Path, identity: dict):
    """Run the optimiser(s) on ``net`` in place: (the history, the joints' loss weights or None, the test rows)."""
    import numpy as np

    # nmse: the loss is the metric, each joint's squared error over the paper grid's torque variance
    jw = joint_loss_weights(net, np.sqrt(normaliser["torque_variance"]), opts.loss) if opts.loss == "nmse" else None
    fw = _per_family(opts.family_weights)
    fs = _per_family(opts.family_strides, int)
    val = ds.load("val", seed=opts.seed, max_rows=EVAL_ROWS)
    if val[0].shape[0] == 0:  # a store of a few rows (split_notes said so): the best epoch by the training rows
        val = ds.load("train", seed=opts.seed, max_rows=EVAL_ROWS)
    test = ds.load("test", seed=opts.seed, max_rows=EVAL_ROWS)
    test = test if test[0].shape[0] else None
    hists: list[History] = []
    if optimizer in ("adam", "adam+lm"):
        hists.append(train_adam(net, ds, epochs=opts.epochs or ADAM_EPOCHS, batch_size=opts.batch_size, lr=opts.lr,
                                seed=opts.seed, val=val, test=test, stride=opts.stride, progress=opts.progress,
                                time_limit_s=opts.time_limit_s, joint_weights=jw, family_weights=fw, family_stride=fs,
                                checkpoint=out / STATE_FILES["adam"], identity=identity))
    if optimizer in ("lm", "adam+lm"):
        # LM's in-memory rows and their families: a seeded sample of the training split
        x, y, fam = ds.load("train", opts.seed, opts.stride, opts.lm_samples, with_family=True, family_stride=fs)
        if x.shape[0] == 0 or (fw is not None and not (fw[fam] > 0).any()):
            raise ExoPinError(f"--lm-samples: none of the {x.shape[0]} training rows LM drew has a weight above 0 "
                              "(--family-weight, --family-stride); give more --lm-samples", option="--lm-samples")
        limit = opts.lm_time_limit_s if optimizer == "adam+lm" else opts.time_limit_s
        epochs = opts.lm_epochs or (opts.epochs if optimizer == "lm" else None) or LM_EPOCHS
        hists.append(train_lm(net, (x, y), val, test, epochs=epochs, progress=opts.progress, time_limit_s=limit,
                              joint_weights=jw, sample_weights=None if fw is None else fw[fam],
                              checkpoint=out / STATE_FILES["lm"], identity=identity))
    return (hists[0] if len(hists) == 1 else _joined(hists)), jw, test


def _joined(hists: list[History]) -> History:
    out = History()
    offset = 0.0
    for h in hists:
        out.train += h.train
        out.val += h.val
        out.test += h.test
        out.seconds += [s + offset for s in h.seconds]
        offset = out.seconds[-1] if out.seconds else 0.0
    out.stop_reason = "; ".join(h.stop_reason for h in hists)
    return out


def evaluate_checkpoint(model: str | Path | None, stores: dict[str, str | Path], test: str | Path | None = None,
                        seed: int = 0, max_rows: int = EVAL_ROWS, normaliser: str | Path | None = None) -> dict:
    """Per-joint RMSE and NMSE of a checkpoint on data sets: a shipped network's name, a folder, or
    ``None`` (the default shipped network, :data:`~exo_pin.networks.checkpoint.DEFAULT_NETWORK`:
    ``lagrangian``; :func:`~exo_pin.networks.checkpoint.resolve`).

    At most ``max_rows`` rows of each set, drawn at random (seeded). NMSE divides by the paper
    grid's test-split torque variance: of ``normaliser`` (a store) if given, else the one
    recorded in the checkpoint at training, else (older checkpoints) each set's own variance.

    Parameters
    ----------
    model : str, Path or None
        A shipped network's name, a checkpoint folder, or None (the default network).
    stores : dict of str to str or Path
        Whole data sets by name (held-out subjects, speeds, gait).
    test : str or Path, optional
        A training store, scored on its test split (the split :func:`run_training` held out with
        the same ``seed``).
    seed : int, optional
        Of the split and of the rows drawn.
    max_rows : int, optional
        Rows of each set at most.
    normaliser : str or Path, optional
        A store whose paper-grid test split gives the NMSE's variance (:func:`nmse_normaliser`).

    Returns
    -------
    dict
        ``model``, ``sha256`` (the checkpoint's tensors), ``nmse_normaliser`` and ``metrics``
        (per set, :func:`~exo_pin.training.metrics.evaluate`'s result).

    Raises
    ------
    ExoPinError
        A checkpoint (:class:`~exo_pin.errors.CheckpointError`) or store that cannot be read, or a set
        with no rows to score.
    """
    import copy

    net = resolve(model)  # only predicted with: a shipped network is not copied
    meta = net.metadata
    if normaliser is not None:
        norm = nmse_normaliser(open_dataset(normaliser, option="--normaliser"), seed)
    else:
        norm = copy.deepcopy(meta.get("nmse_normaliser"))  # the caller's own, not the shared sidecar's
    var = None if norm is None else norm["torque_variance"]
    sets = {} if test is None else {
        "test": (open_dataset(test, option="--test"), "test", f"--test: {test} has no rows in its test split")}
    for name, path in stores.items():  # every store opened (and an empty one refused) before any is scored
        sets[name] = (_eval_set(name, path), None, f"--eval: {name}={path} holds no rows to evaluate on")
    metrics: dict = {}
    for name, (eds, split, empty) in sets.items():
        x, y = eds.load(split, seed=seed, max_rows=max_rows)
        if x.shape[0] == 0:
            raise ExoPinError(empty)
        metrics[name] = evaluate(net, x, y, var)
    return {"model": net.network_name, "sha256": meta.get("sha256"),
            "nmse_normaliser": norm, "metrics": metrics}


def metrics_table(metrics: dict, key: str = "nmse") -> str:
    """A Markdown table of one metric (``nmse`` or ``rmse_nm``) per set and joint.

    Parameters
    ----------
    metrics : dict
        Per set, as :func:`run_training` and :func:`evaluate_checkpoint` give them.
    key : {"nmse", "rmse_nm"}, optional
        The metric.

    Returns
    -------
    str
    """
    from ..util.report import markdown_table

    names = list(next(iter(metrics.values()))[key]) if metrics else []
    rows = [[name, m["n"], *(m[key][j] for j in names)] for name, m in metrics.items()]
    return markdown_table(["set", "rows", *names], rows)
