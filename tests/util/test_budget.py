"""exo_pin.util.budget: runs that cannot fit the machine are refused before they start, with the estimate."""

from __future__ import annotations

import math

import pytest

from exo_pin.errors import ExoPinError, ResourceError
from exo_pin.util import budget


def test_available_memory_is_a_plausible_byte_count():
    assert 2**26 < budget.available_memory() < 2**50


def test_a_run_within_the_budget_passes():
    budget.check_memory(2**20, "a small run")


@pytest.mark.parametrize("nbytes", [2.0**62, math.inf, math.nan])
def test_a_run_over_the_budget_is_refused_with_its_estimate(nbytes):
    with pytest.raises(ResourceError) as info:
        budget.check_memory(nbytes, "--control-rate 1e9 over 10 s", fix="lower --control-rate")
    msg = str(info.value)
    assert msg.startswith("--control-rate 1e9 over 10 s needs ") and "available" in msg and "lower --control-rate" in msg
    assert isinstance(info.value, ExoPinError) and info.value.option == "--control-rate"


def test_the_budget_is_a_share_of_what_is_available(monkeypatch):
    monkeypatch.setattr(budget, "available_memory", lambda: 1000)
    budget.check_memory(500, "x")
    with pytest.raises(ResourceError, match="needs about 501 B of memory; this machine has 1000 B available"):
        budget.check_memory(501, "x")


@pytest.mark.parametrize("n, text", [(0, "0 B"), (1023, "1023 B"), (1536, "1.5 KiB"), (3 * 2**30, "3 GiB")])
def test_human_bytes(n, text):
    assert budget.human_bytes(n) == text


def test_process_alive_knows_gone_from_unknown():
    """Only a process known to be gone is not alive: a pid too large to ask about (a lock file's garbage)
    counts as alive rather than raising OverflowError; this process is alive."""
    import os
    import subprocess
    import sys

    from exo_pin.util.budget import process_alive

    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    assert process_alive(os.getpid()) and process_alive(10**30) and not process_alive(child.pid)


def test_sigterm_raises_terminated_in_the_block_only():
    import os
    import signal

    import pytest

    from exo_pin.util.budget import Terminated, sigterm_raises

    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(Terminated), sigterm_raises():
        os.kill(os.getpid(), signal.SIGTERM)
        signal.pause()
    assert signal.getsignal(signal.SIGTERM) == before
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        with sigterm_raises(only_if_default=True):  # someone else's handler is left alone
            assert signal.getsignal(signal.SIGTERM) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGTERM, before)


def test_a_child_forked_inside_sigterm_raises_starts_with_the_default():
    """A pool worker must die of SIGTERM whichever of its threads the kernel hands it to: it starts with
    SIG_DFL, not the parent's Python handler (which only the main thread runs: a demo's pool hung so)."""
    import os
    import signal

    from exo_pin.util.budget import sigterm_raises

    with sigterm_raises():
        assert signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
        pid = os.fork()
        if pid == 0:
            os._exit(0 if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL else 3)
        _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
