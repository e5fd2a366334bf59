"""What ``exo-pin train`` checks before any work: a resume is of the same run, an ``--init`` network is
the one the options describe, and the options leave rows to train on and a step to take.

* :func:`run_identity` names a run: its data set (configuration hash and finished rows) and every
  option that shapes the weights, keyed by the option's name on the command line. Every state file
  (:data:`STATE_FILES`) records it; :func:`check_states` refuses a folder holding the state of another
  run, naming the first option that differs, so that ``model.json`` never records options that did
  not make its weights.
* :func:`check_init` holds ``--init``'s network against ``--model``, ``--hidden`` and ``--scaler``: a
  mismatch is refused, never ignored.
* :func:`check_rows` counts the training rows the options keep (the split, ``--stride``,
  ``--family-stride``, ``--family-weight``) and the validation and test rows, and refuses options that
  leave none, or no full Adam batch.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import ExoPinError

__all__ = ["STATE_FILES", "ADAM_EPOCHS", "ADAM_BATCH", "LM_EPOCHS", "data_identity", "run_identity", "check_states",
           "check_init", "training_rows", "check_rows", "split_notes", "adam_batch"]

STATE_FILES = {"adam": "train_state_adam.pt", "lm": "train_state_lm.pt"}
"""Each optimiser's resumable state in the checkpoint folder."""
ADAM_EPOCHS = 20
"""Adam's epochs when ``--epochs`` is not given."""
ADAM_BATCH = 4096
"""Adam's minibatch rows when ``--batch-size`` is not given (or the training rows kept, where fewer)."""
LM_EPOCHS = 1000
"""LM's epochs at most when neither ``--epochs`` (``lm``) nor ``--lm-epochs`` is given (early stopping ends it sooner)."""
_CHUNK = 1 << 22


def data_identity(config_sha256: str | None, rows: int) -> dict:
    """What names a training set for a resume: its configuration hash and its finished rows.

    Parameters
    ----------
    config_sha256 : str or None
        The store's ``config_sha256``.
    rows : int
        Its finished rows (:class:`~exo_pin.dataset.reader.Dataset`'s length).

    Returns
    -------
    dict
    """
    return {"config_sha256": config_sha256, "rows": int(rows)}


def run_identity(opts, optimizer: str, data: dict, parent: str | None) -> dict:
    """Every option that shapes a run's weights, by its command-line name, and the data set.

    Options that do not apply to ``optimizer`` (``--lr`` for LM, ``--lm-samples`` for Adam) are left
    out, and so are those that shape no weight (``--eval``, ``--no-progress``).

    Parameters
    ----------
    opts : TrainOptions
        The run's options.
    optimizer : str
        The optimiser it resolves to (``lm``, ``adam`` or ``adam+lm``).
    data : dict
        :func:`data_identity` of the training set.
    parent : str or None
        The ``--init`` checkpoint's tensor SHA-256.

    Returns
    -------
    dict
        JSON-plain values, in the order a mismatch is reported.
    """
    ident = {"--data": data, "--init": parent, "--model": opts.model, "--hidden": list(opts.architecture),
             "--scaler": opts.scaler, "--loss": opts.loss, "--family-weight": {f: float(w) for f, w in opts.family_weights},
             "--family-stride": {f: int(n) for f, n in opts.family_strides}, "--seed": opts.seed, "--stride": opts.stride,
             "--optimizer": optimizer}
    if optimizer in ("adam", "adam+lm"):
        batch = ADAM_BATCH if opts.batch_size is None else opts.batch_size
        ident.update({"--epochs": opts.epochs or ADAM_EPOCHS, "--lr": opts.lr, "--batch-size": batch,
                      "--time-limit": opts.time_limit_s})
    if optimizer == "lm":
        ident.update({"--epochs": opts.lm_epochs or opts.epochs or LM_EPOCHS, "--time-limit": opts.time_limit_s})
    if optimizer == "adam+lm":
        ident.update({"--lm-epochs": opts.lm_epochs or LM_EPOCHS, "--lm-time-limit": opts.lm_time_limit_s})
    if optimizer in ("lm", "adam+lm"):
        ident["--lm-samples"] = opts.lm_samples
    return json.loads(json.dumps(ident))


def _as_option(label: str, value) -> str:
    """``value`` as the command line gives it (``--loss mse``, ``no --time-limit``)."""
    if value is None or value == {}:
        return f"no {label}"
    if label == "--init":
        return f"--init of the network with tensors sha256 {str(value)[:12]}"
    if isinstance(value, dict):
        return " ".join(f"{label} {k}={v:g}" for k, v in value.items())
    if isinstance(value, list):
        return f"{label} {','.join(str(v) for v in value)}"
    return f"{label} {value:g}" if isinstance(value, float) else f"{label} {value}"


def check_states(out: str | Path, identity: dict, data: str | Path | None = None) -> list[Path]:
    """Refuse a checkpoint folder holding the state of another run (before any work): the first option
    of :func:`run_identity` whose value differs is named, with what the state was trained with.

    Parameters
    ----------
    out : str or Path
        The checkpoint folder (``--output``).
    identity : dict
        This run's :func:`run_identity`.
    data : str or Path, optional
        The training store, for the message.

    Returns
    -------
    list of Path
        The state files found (each of this run: it resumes from them).

    Raises
    ------
    ExoPinError
        A state of another run (``option``: the option that differs), of an exo_pin that did not
        record its options, or unreadable (``--output``).
    """
    from .history import read_state

    out = Path(out)
    found = [out / name for name in STATE_FILES.values() if (out / name).is_file()]
    fix = f"remove {' and '.join(str(p) for p in found)} to start again, or choose another --output"
    for path in found:
        old = read_state(path).get("identity")
        if not isinstance(old, dict):
            raise ExoPinError(f"--output: {path} was written by an exo_pin that did not record the options of its run; "
                              f"{fix}", option="--output", file=path)
        for label in list(identity) + [k for k in old if k not in identity]:
            if old.get(label) == identity.get(label):
                continue
            if label == "--data":
                was, now = old.get(label) or {}, identity[label]
                raise ExoPinError(f"--data: the checkpoint in {out} was trained on another data set (configuration "
                                  f"{str(was.get('config_sha256'))[:12]}, {was.get('rows')} rows); {data or 'this one'} is "
                                  f"configuration {str(now['config_sha256'])[:12]} with {now['rows']} rows ({fix})",
                                  option="--data")
            raise ExoPinError(f"{label}: the checkpoint in {out} was trained with {_as_option(label, old.get(label))}; "
                              f"this run asks for {_as_option(label, identity.get(label))} ({fix})", option=label)
    return found


def check_init(net, opts, init: str | Path) -> None:
    """Refuse an ``--init`` network that the architecture options do not describe: they are honoured
    or refused, never ignored (the sidecar records them).

    Parameters
    ----------
    net : InverseDynamicsModel
        The network loaded from ``init``.
    opts : TrainOptions
        The run's options (``model``, ``hidden``, ``scaler``).
    init : str or Path
        The folder, for the message.

    Raises
    ------
    ExoPinError
        ``--model``, ``--hidden`` or ``--scaler`` (the ``option``) other than the network's.
    """
    from ..networks.registry import MODELS, model_class

    arch = net.architecture()
    hidden = tuple(int(h) for h in arch.get("hidden") or ())
    sizes = ",".join(str(h) for h in hidden)
    what = f"a {arch.get('kind', 'mlp')} network with hidden layers {sizes}"
    if model_class(opts.model) is not type(net) or (opts.hidden is None and tuple(opts.architecture) != hidden):
        named = [name for name, spec in MODELS.items() if model_class(name) is type(net) and tuple(spec.hidden) == hidden]
        give = f"--model {named[0]}" if named else f"the --model of its kind with --hidden {sizes}"
        raise ExoPinError(f"--model: --init {init} is {what}, not a --model {opts.model} network; give {give}, or leave "
                          "out --init", option="--model")
    if opts.hidden is not None and tuple(opts.hidden) != hidden:
        raise ExoPinError(f"--hidden: --init {init} is {what}; --hidden {','.join(str(h) for h in opts.hidden)} cannot "
                          "reshape it (leave out --hidden, or --init)", option="--hidden")
    scaler = arch.get("scaler")
    if scaler is not None and scaler != opts.scaler:
        raise ExoPinError(f"--scaler: --init {init} scales its inputs with {scaler}, which it keeps; this run asks for "
                          f"--scaler {opts.scaler} (give --scaler {scaler}, or leave out --init)", option="--scaler")


def training_rows(ds, seed: int, stride: int = 1, family_strides: dict[str, int] | None = None) -> dict[str, dict[str, int]]:
    """Per family present, its rows in each split and the training rows ``stride`` and its
    ``family_strides`` entry keep (as :meth:`~exo_pin.dataset.reader.Dataset.blocks` keeps them).

    Parameters
    ----------
    ds : Dataset
        The training set.
    seed : int
        Of the split.
    stride : int, optional
        Keep every n-th store row.
    family_strides : dict of str to int, optional
        Per family, keep every n-th store row too.

    Returns
    -------
    dict of str to dict
        Family -> ``train``, ``val``, ``test``, ``strided`` (training rows after ``stride``) and
        ``kept`` (after the family's stride too).
    """
    from ..dataset.store import SPLITS, split_of

    out = {}
    for fam in ds.families():
        rows = ds.select(fam).rows
        every = (family_strides or {}).get(fam, 1)
        c = dict.fromkeys(("train", "val", "test", "strided", "kept"), 0)
        for s in range(0, rows.size, _CHUNK):
            r = rows[s:s + _CHUNK]
            split = split_of(r, seed)
            train = split == SPLITS["train"]
            strided = train & (r % stride == 0)
            for key, n in (("train", train.sum()), ("val", (split == SPLITS["val"]).sum()),
                           ("test", (split == SPLITS["test"]).sum()),
                           ("strided", strided.sum()), ("kept", (strided & (r % every == 0)).sum())):
                c[key] += int(n)
        out[fam] = c
    return out


def check_rows(ds, opts, optimizer: str, data: str | Path) -> dict[str, dict[str, int]]:
    """Refuse, before any work, options that leave no row to train on or no step to take.

    Parameters
    ----------
    ds : Dataset
        The training set.
    opts : TrainOptions
        The run's options.
    optimizer : str
        The resolved optimiser.
    data : str or Path
        The store, for the messages.

    Returns
    -------
    dict
        :func:`training_rows`.

    Raises
    ------
    ExoPinError
        No training rows (``--data``; no validation or test rows: :func:`split_notes`), a ``--stride`` larger than the data or one
        that keeps no training row, a ``--family-stride`` that keeps none, ``--family-weight`` 0 on
        every row kept, or (Adam) a ``--batch-size`` given above the rows kept (its default is lowered to
        them: :func:`adam_batch`).
    """
    fs, fw = dict(opts.family_strides), dict(opts.family_weights)
    counts = training_rows(ds, opts.seed, opts.stride, fs)
    total = {k: sum(c[k] for c in counts.values()) for k in ("train", "val", "test", "strided", "kept")}
    if total["train"] == 0:  # the validation and test splits may be empty (a store of a few rows): split_notes
        raise ExoPinError(f"--data: {data} has no rows in its training split to train on ({len(ds)} rows in all); "
                          "generate a larger store", option="--data")
    if opts.stride > len(ds) or total["strided"] == 0:
        raise ExoPinError(f"--stride: {opts.stride} keeps {total['strided']} of the {total['train']} training rows of {data} "
                          f"(it has {len(ds)} rows); give a smaller --stride", option="--stride")
    if total["kept"] == 0:
        raise ExoPinError(f"--family-stride: {' '.join(f'{k}={v}' for k, v in fs.items())} keeps none of the "
                          f"{total['strided']} training rows of {data}; give a smaller stride", option="--family-stride")
    weighted = sum(c["kept"] for fam, c in counts.items() if fw.get(fam, 1.0) > 0)
    if weighted == 0:
        rows = ", ".join(f"{fam} ({c['kept']} rows)" for fam, c in counts.items() if c["kept"])
        raise ExoPinError(f"--family-weight: every training row of {data} has weight 0 (its families: {rows}); give one "
                          "of them a weight above 0", option="--family-weight")
    if "adam" in optimizer.split("+") and opts.batch_size is not None and opts.batch_size > total["kept"]:
        after = f" after --stride {opts.stride}" if opts.stride > 1 else ""
        after += " and --family-stride" if fs and after else " after --family-stride" if fs else ""
        raise ExoPinError(f"--batch-size: {opts.batch_size} is more than the {total['kept']} training rows of {data}"
                          f"{after}, so Adam would take no full step; give --batch-size {total['kept']} or less (or leave "
                          "it out: the default takes every row when there are fewer than it)", option="--batch-size")
    return counts


def split_notes(counts: dict[str, dict[str, int]], data: str | Path, rows: int) -> list[str]:
    """The lines that say how a store too small for every split trains (each split is a hash of the row:
    a store of a few rows, ``generate --states 1``'s 4, can leave one empty): without validation rows the
    best epoch and early stopping go by the training rows; without test rows NMSE divides by the training
    split's torque variance and no test metrics are reported.

    Parameters
    ----------
    counts : dict
        :func:`training_rows`.
    data : str or Path
        The store, for the lines.
    rows : int
        Its rows in all.

    Returns
    -------
    list of str
        One line per empty split (none for a store of every split).
    """
    total = {k: sum(c[k] for c in counts.values()) for k in ("val", "test")}
    out = []
    if total["val"] == 0:
        out.append(f"exo-pin: note: --data: {data} has no rows in its validation split ({rows} rows in all); the best "
                   "epoch and early stopping go by the training rows")
    if total["test"] == 0:
        out.append(f"exo-pin: note: --data: {data} has no rows in its test split ({rows} rows in all); NMSE divides by "
                   "the training split's torque variance and no test metrics are reported")
    return out


def adam_batch(opts, counts: dict[str, dict[str, int]], data: str | Path) -> tuple[int, str | None]:
    """Adam's batch rows: ``--batch-size``, or its default (:data:`ADAM_BATCH`) lowered to the training rows
    kept where there are fewer, with the one line that says so.

    Parameters
    ----------
    opts : TrainOptions
        The run's options.
    counts : dict
        :func:`training_rows` (as :func:`check_rows` returns it).
    data : str or Path
        The store, for the line.

    Returns
    -------
    batch : int
        The rows per step.
    note : str or None
        The line to print where the default was lowered.
    """
    if opts.batch_size is not None:
        return int(opts.batch_size), None
    kept = sum(c["kept"] for c in counts.values())
    if kept >= ADAM_BATCH:
        return ADAM_BATCH, None
    return kept, (f"exo-pin: note: --batch-size: the default {ADAM_BATCH} is more than the {kept} training rows of {data}; "
                  f"Adam takes batches of all {kept} rows")

