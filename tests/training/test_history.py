"""exo_pin.training.history: a run's losses and its resumable state."""

from __future__ import annotations

from exo_pin.training.history import History


def test_history_defaults_are_independent_lists():
    a, b = History(), History()
    a.train.append(1.0)
    assert b.train == [] and (a.val, a.test, a.seconds, a.stop_reason) == ([], [], [], "")


def test_a_saved_state_resumes_only_the_same_run(tmp_path, capsys):
    """The state file round-trips a history; a state of other options is ignored (None), as a rerun must."""
    from exo_pin.training.history import _history_state, _load_state, _restore_history, _save_state

    path = tmp_path / "train_state_lm.pt"
    hist = History(train=[1.0, 0.5], val=[1.1, 0.6], test=[1.2, 0.7], seconds=[1.0, 2.0])
    expect = {"kind": "lm", "rows": 100, "P": 973}
    _save_state(path, {**expect, "epoch": 2, **_history_state(hist)})
    state = _load_state(path, expect)
    back = History()
    _restore_history(back, state)
    assert (back.train, back.val, back.test, back.seconds) == (hist.train, hist.val, hist.test, hist.seconds)
    assert state["epoch"] == 2
    assert _load_state(path, {**expect, "rows": 101}) is None
    assert "is from another run; starting again" in capsys.readouterr().err
    assert _load_state(tmp_path / "none.pt", expect) is None and _load_state(None, expect) is None
