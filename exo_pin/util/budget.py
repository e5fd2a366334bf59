"""What a run will take, estimated before it starts: a run that cannot fit the machine is refused.

Every run that allocates in proportion to a user's number (a control rate, a motion's length, a
state count, a frame rate) estimates its memory from that number and calls :func:`check_memory`
first, so ``--control-rate 1e9`` is one line and exit status 2, not a ``MemoryError`` traceback
minutes later. The estimates are upper bounds of the arrays the run keeps, not of Python's overhead.
The process's own life is here too: the workers' watch on their parent (:func:`exit_with_parent`),
SIGTERM turned into an exception that runs every clean-up Ctrl-C runs (:func:`sigterm_raises`), and
whether a process is still running (:func:`process_alive`).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator

from ..errors import ResourceError

__all__ = ["available_memory", "check_memory", "cores", "exit_with_parent", "human_bytes", "MEMORY_FRACTION",
           "Terminated", "sigterm_raises", "process_alive"]

MEMORY_FRACTION = 0.5
"""A run may plan to use at most this share of the memory available when it starts (the rest is
Python, the libraries and the other processes of the machine)."""


def cores() -> int:
    """The cores this process may run on (its CPU affinity where the system tells it).

    Returns
    -------
    int
    """
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def exit_with_parent(parent: int) -> None:  # pragma: no cover - runs in the workers
    """Worker initializer: end this worker when the process that started it is gone (``generate``'s
    and the studies' process pools).

    A SIGKILLed ``generate`` cannot shut its pool down, and a forked worker waiting for its next
    task would wait forever (it holds its own copy of the queue's pipe, so it never reads EOF).
    On Linux the kernel sends SIGTERM at the parent's death (``PR_SET_PDEATHSIG``); everywhere a
    daemon thread also checks the parent once a second.

    Parameters
    ----------
    parent : int
        The starting process's id (``os.getpid()`` there).
    """
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # died before we got here
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="exo_pin-parent-watch", daemon=True).start()


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where SIGINT raises :class:`KeyboardInterrupt` (:func:`sigterm_raises`): every clean-up an
    interruption runs (temporary files removed, a lock released, a store's finished runs kept) runs for it too."""


@contextlib.contextmanager
def sigterm_raises(only_if_default: bool = False) -> Iterator[None]:
    """For the block, SIGTERM raises :class:`Terminated` in this process; a worker forked inside the block dies
    of it as SIGTERM means. Outside the main thread (where Python runs no handler) it does nothing.

    Parameters
    ----------
    only_if_default : bool
        Leave SIGTERM alone where someone else installed a handler (the command line's, around a library call).

    Yields
    ------
    None
    """
    if threading.current_thread() is not threading.main_thread() or (
            only_if_default and signal.getsignal(signal.SIGTERM) != signal.SIG_DFL):
        yield
        return
    owner = os.getpid()

    def terminate(signum, frame):
        if os.getpid() != owner:  # a worker forked from this process: the default, dying
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
            return
        raise Terminated()

    terminate._exo_pin_owner = owner  # _default_in_child knows it by this
    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _default_in_child() -> None:
    """A forked child starts with SIGTERM's default, not :func:`sigterm_raises`' handler: a Python handler runs
    in the main thread only, and a process-directed SIGTERM that the kernel hands to another thread (a pool
    worker's parent watch) would leave the main thread blocked on its task queue for ever, its pool's
    ``terminate`` waiting on it (a demo hung so)."""
    if getattr(signal.getsignal(signal.SIGTERM), "_exo_pin_owner", None) is not None:
        with contextlib.suppress(ValueError):  # forked from another thread: the handler's own pid check stays
            signal.signal(signal.SIGTERM, signal.SIG_DFL)


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_default_in_child)


def process_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists on this machine (one of another user's counts as alive, and so does
    a pid too large to ask about: only a process known to be gone is not).

    Parameters
    ----------
    pid : int
        The process id.

    Returns
    -------
    bool
    """
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True
    return True


def available_memory() -> int:
    """The memory available to a new allocation now, in bytes (``MemAvailable`` on Linux, else the
    physical memory).

    Returns
    -------
    int
    """
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (OSError, ValueError, AttributeError):
        return 8 * 2**30


def human_bytes(n: float) -> str:
    """``n`` bytes in words (``1.5 GiB``).

    Parameters
    ----------
    n : float
        A byte count.

    Returns
    -------
    str
    """
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.3g} PiB"  # pragma: no cover - the loop returns


def check_memory(nbytes: float, what: str, fix: str = "") -> None:
    """Refuse a run estimated to need more than :data:`MEMORY_FRACTION` of the available memory.

    Parameters
    ----------
    nbytes : float
        The estimate, in bytes (may be ``inf``).
    what : str
        What needs it, starting with the option or parameter that sets it
        (``"--control-rate 1e+09 over a 12 s motion (1.2e+10 samples)"``).
    fix : str, optional
        What to change, appended to the message.

    Raises
    ------
    ResourceError
        The estimate does not fit; the message gives it and the memory available.
    """
    avail = available_memory()
    if not nbytes <= MEMORY_FRACTION * avail:  # also refuses nan and inf
        need = f"about {human_bytes(nbytes)} of memory" if nbytes < 2.0**80 else "more memory than any machine has"
        option = what.split()[0] if what.startswith("-") else None
        raise ResourceError(f"{what} needs {need}; this machine has {human_bytes(avail)} available"
                            + (f"; {fix}" if fix else ""), option=option)
