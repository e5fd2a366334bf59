"""The ``exo-pin`` command line (see ``docs/conventions.md``).

:func:`build_parser` composes the commands, each registered by its module: :mod:`.model`
(``urdf``, ``inspect``), :mod:`.track`, :mod:`.stance` (``moments``), :mod:`.data` (``generate``, ``evalsets``),
:mod:`.training` (``train``, ``evaluate``, ``reproduce``), :mod:`.studies` (``compare``,
``anova``, ``bench``, ``demo``) and :mod:`.view`, each with a thin handler; what they share
(argparse types, the subject, ``--network``, the outputs' checks) lives in :mod:`.options`, a
gait-lab file's ``--side``, ``--mapping`` and ``--gaps`` in :mod:`.gaitlab`.
:func:`main` runs one: bad input exits with status 2 and one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
from collections.abc import Iterator, Sequence

from .._version import __version__
from ..errors import ExoPinError, ExoPinWarning, RunFailed, UsageError
from ..util.budget import Terminated, sigterm_raises
from . import data, model, stance, studies, track, training, view
from .data import generation_config
from .footprints import check_outputs, remove_created
from .options import Parser, load_reference
from .training import train_options

__all__ = ["main", "build_parser", "COMMAND_NAMES", "generation_config", "train_options", "load_reference",
           "Terminated", "TERMINATED", "INTERRUPTED"]

INTERRUPTED = 130
"""The exit status after Ctrl-C (SIGINT): 128 + 2."""
TERMINATED = 143
"""The exit status after SIGTERM (``kill PID``, a scheduler's stop): 128 + 15."""


COMMAND_NAMES = ("urdf", "track", "moments", "generate", "train", "evaluate", "inspect", "evalsets", "reproduce",
                 "compare", "anova", "bench", "view", "demo")
"""The commands, in the order ``exo-pin --help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The ``exo-pin`` parser: every command of :data:`COMMAND_NAMES`, registered by its module.

    Returns
    -------
    argparse.ArgumentParser
        Errors raise :class:`~exo_pin.errors.UsageError` (one line); each command's namespace
        holds its handler (``func``) and the outputs it writes (``outputs``, :func:`.options.check_outputs`).
    """
    parser = Parser(prog="exo-pin", description="Subject-parametric lower-limb exoskeleton models and controllers.")
    parser.add_argument("--version", action="version", version=f"exo_pin {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser, required=True)
    register = {name: add for module in (model, track, stance, data, training, studies, view)
                for name, add in module.COMMANDS.items()}
    for name in COMMAND_NAMES:
        register[name](sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``exo-pin`` console script.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 done; 1 a run diverged (its files written), a run that could not
        finish (:class:`~exo_pin.errors.RunFailed`, one line) or a bug (with its traceback); 2 bad
        input or a write the file system refused (:class:`~exo_pin.errors.UsageError` printed as it is, any other
        :class:`~exo_pin.errors.ExoPinError` as ``exo-pin: error: ...``: one line on stderr);
        130 interrupted (SIGINT, Ctrl-C), 143 terminated (SIGTERM), each with one line. A folder the
        output check made is removed again when the command ends without writing into it.
    """
    with _signals(), _LibraryWarnings() as library:
        status = _run(argv)
        library.flush(status)
    return status


@contextlib.contextmanager
def _signals() -> Iterator[None]:
    """SIGTERM raises :class:`Terminated` in this process (a forked worker dies of it as before); SIGXFSZ is
    ignored, so a write past ``ulimit -f`` fails with EFBIG (one line) rather than killing the command."""
    import threading

    main_thread = threading.current_thread() is threading.main_thread()  # only it may set a handler
    previous = ({signal.SIGXFSZ: signal.signal(signal.SIGXFSZ, signal.SIG_IGN)}
                if main_thread and hasattr(signal, "SIGXFSZ") else {})
    try:
        with sigterm_raises():
            yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


class _LibraryWarnings:
    """Warnings of the libraries (numpy, scipy, torch) wait until the command ends: shown after a run, dropped
    when the input was refused, so a refusal is the one line on stderr. exo_pin's own warnings show at once."""

    def __enter__(self):
        import warnings

        self._show, self.held = warnings.showwarning, []

        def show(message, category, filename, lineno, file=None, line=None):
            if issubclass(category, ExoPinWarning):
                self._show(message, category, filename, lineno, file, line)
            else:
                self.held.append((message, category, filename, lineno))

        warnings.showwarning = show
        return self

    def flush(self, status: int) -> None:
        import warnings

        if status != 2:
            for message, category, filename, lineno in self.held:
                print(warnings.formatwarning(message, category, filename, lineno).rstrip(), file=sys.stderr)
        self.held = []

    def __exit__(self, *exc) -> None:
        import warnings

        warnings.showwarning = self._show


def _run(argv: Sequence[str] | None) -> int:
    """Parse and run one command; its exit status (:func:`main`)."""
    created: list = []  # the output folders the check made: removed if the command fails before writing there
    status = 1
    try:
        status = _command(argv, created)
    finally:
        if status != 0:
            remove_created(created)
    return status


def _command(argv: Sequence[str] | None, created: list) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        check_outputs(args, created)
        return int(args.func(args) or 0)
    except UsageError as exc:
        return _say(str(exc), 2)
    except ExoPinError as exc:  # bad input: one line, no traceback
        return _say(f"exo-pin: error: {' '.join(str(exc).split())}", 2)
    except RunFailed as exc:  # valid input, a run that could not finish: one line, what finished is kept
        return _say(f"exo-pin: {' '.join(str(exc).split())}", 1)
    except OSError as exc:  # the machine's state (a full disk, a file-size limit, permissions) is not a bug
        from ..util.writing import write_error

        err = write_error(exc, _unnamed_file(exc))
        if err is None:
            return _bug(exc)
        return _say(f"exo-pin: error: {err}", 2)
    except Terminated:
        return _say("exo-pin: terminated", TERMINATED)
    except KeyboardInterrupt:
        return _say("exo-pin: interrupted", INTERRUPTED)
    except Exception as exc:  # not the user's mistake: ours, or a library's; show where
        return _bug(exc)


def _say(line: str, status: int) -> int:
    """Print ``line`` on stderr, on a line of its own (a progress bar the command left open is closed first);
    where stderr cannot take it (a file past ``ulimit -f``) the status still holds."""
    tqdm = sys.modules.get("tqdm")
    with contextlib.suppress(Exception):
        for bar in list(getattr(getattr(tqdm, "tqdm", None), "_instances", ())):
            bar.close()
    with contextlib.suppress(OSError):
        print(line, file=sys.stderr)
    return status


def _unnamed_file(exc: OSError) -> str | None:
    """What ``exc`` failed to write, when the OS did not say: numba's kernel cache, if that is where it was."""
    if exc.filename is not None:
        return None
    tb = exc.__traceback__
    while tb is not None:
        if "numba" in tb.tb_frame.f_code.co_filename and tb.tb_frame.f_code.co_filename.endswith("caching.py"):
            return os.environ.get("NUMBA_CACHE_DIR") or "numba's cache"
        tb = tb.tb_next
    return None


def _bug(exc: BaseException) -> int:
    """Print ``exc``'s traceback and the request to report it; exit status 1."""
    import traceback

    traceback.print_exception(exc)
    print(f"exo-pin: this is a bug (exo_pin {__version__}); please report it with the traceback above",
          file=sys.stderr)
    return 1
