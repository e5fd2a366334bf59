"""exo_pin.training.history: a run's losses and its resumable state."""

from __future__ import annotations

import pytest

from exo_pin.errors import ExoPinError
from exo_pin.training.history import History


def test_history_defaults_are_independent_lists():
    a, b = History(), History()
    a.train.append(1.0)
    assert b.train == [] and (a.val, a.test, a.seconds, a.stop_reason) == ([], [], [], "")


def test_a_saved_state_resumes_only_the_same_run(tmp_path):
    """The state file round-trips a history; a state of other options is refused naming the key (never
    started over: that would overwrite someone's work), as is a file that is no state."""
    from exo_pin.training.history import _history_state, _load_state, _restore_history, _save_state

    path = tmp_path / "train_state_lm.pt"
    hist = History(train=[1.0, 0.5], val=[1.1, 0.6], test=[1.2, 0.7], seconds=[1.0, 2.0])
    expect = {"kind": "lm", "rows": 100, "P": 973}
    _save_state(path, {**expect, "epoch": 2, **_history_state(hist)})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["train_state_lm.pt"]  # no temporary file left
    state = _load_state(path, expect)
    back = History()
    _restore_history(back, state)
    assert (back.train, back.val, back.test, back.seconds) == (hist.train, hist.val, hist.test, hist.seconds)
    assert state["epoch"] == 2
    before = path.read_bytes()
    with pytest.raises(ExoPinError, match=r"^checkpoint: .*train_state_lm.pt is the state of another run \(rows 100, "
                                          r"this run 101\); remove it") as info:
        _load_state(path, {**expect, "rows": 101})
    assert info.value.file == str(path) and path.read_bytes() == before
    assert _load_state(tmp_path / "none.pt", expect) is None and _load_state(None, expect) is None
    path.write_bytes(b"not a torch file")
    with pytest.raises(ExoPinError, match=r"^--output: .* is not a training state exo_pin can read"):
        _load_state(path, expect)


def test_a_state_write_the_file_system_refuses_leaves_the_previous_one(tmp_path, monkeypatch):
    """A full disk mid-write: a WriteError naming the file, the previous state intact, no temporary file."""
    import errno
    import os

    from exo_pin.errors import WriteError
    from exo_pin.training import history

    path = tmp_path / "train_state_adam.pt"
    history._save_state(path, {"epoch": 1})
    before = path.read_bytes()

    def full(fd):  # the disk fills as the new state is flushed
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(WriteError, match="train_state_adam.pt: No space left on device") as info:
        history._save_state(path, {"epoch": 2, "big": list(range(1000))})
    monkeypatch.undo()
    assert info.value.file == str(path) and path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["train_state_adam.pt"]


@pytest.mark.parametrize(("losses", "checkpoint", "pattern"), [
    ({"training": float("nan")}, None, r"^training diverged: the training loss is nan after epoch 1; nothing was saved; hint$"),
    ({"training": 1.0, "validation": float("inf")}, "s.pt",
     r"^training diverged: the validation loss is inf after epoch 3; the state of epoch 2, the last finite one, is kept "
     r"in s.pt; hint$"),
])
def test_a_non_finite_loss_is_a_diverged_training(losses, checkpoint, pattern):
    from exo_pin.errors import RunFailed, TrainingDiverged
    from exo_pin.training.history import _check_finite

    epoch = 1 if checkpoint is None else 3
    with pytest.raises(TrainingDiverged, match=pattern) as info:
        _check_finite(losses, epoch, checkpoint, "hint")
    assert isinstance(info.value, RunFailed)
    _check_finite({"training": 1.0, "validation": 2.0}, 1, None, "hint")  # finite: nothing to say
