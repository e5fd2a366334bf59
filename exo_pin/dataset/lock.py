"""One writer per store or run folder: a lock file beside it, held with ``flock`` and naming its owner.

Two ``generate`` into one store interleave their runs (each believes the store its own, the attributes say
one seed and the rows hold two), and two ``train`` into one folder each write a model over the other's. So
every command that writes a store or a checkpoint folder first takes :func:`folder_lock` on it: the file
``.NAME.lock`` beside the folder (beside, not inside: a store's folder holds only zarr's entries), created
if need be, locked with ``fcntl.flock`` (exclusive, non-blocking) and holding the owner's pid. A second
writer is refused at once, in one line naming the owner (:class:`~exo_pin.errors.ExoPinError`), before it
touches anything. The kernel releases a ``flock`` when its process dies, however it dies, so a lock
file left by a killed process (SIGKILL, a power cut) holds no lock: the next writer takes it over and says
so in one line. A normal exit, an error, Ctrl-C and SIGTERM (:func:`~exo_pin.util.budget.sigterm_raises` while the
lock is held, where nothing else handles it) remove the file.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import sys
from collections.abc import Iterator
from pathlib import Path

from ..errors import ExoPinError
from ..util.budget import process_alive, sigterm_raises
from ..util.writing import missing_folders, remove_empty, write_error

__all__ = ["folder_lock", "lock_path", "lock_owner"]

_PID_BYTES = 32
_HELD: dict[Path, tuple[int, int]] = {}
"""The locks this process holds: lock file -> (pid, depth); taking one again nests (no second flock)."""


def lock_path(folder: str | Path) -> Path:
    """The lock file of ``folder``: ``.NAME.lock`` beside it (links resolved, so every spelling of a folder
    has one lock).

    Parameters
    ----------
    folder : str or Path
        A store or a run folder.

    Returns
    -------
    Path
    """
    real = Path(os.path.abspath(folder)).resolve()
    return real.parent / f".{real.name}.lock"


def lock_owner(folder: str | Path) -> int | None:
    """The pid written in ``folder``'s lock file, or None (no lock file, or none readable).

    Parameters
    ----------
    folder : str or Path
        A store or a run folder.

    Returns
    -------
    int or None
    """
    try:
        fd = os.open(lock_path(folder), os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        return _pid_in(fd)
    finally:
        os.close(fd)


def _pid_in(fd: int) -> int | None:
    try:
        text = os.pread(fd, _PID_BYTES, 0).decode("ascii", "replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


@contextlib.contextmanager
def folder_lock(folder: str | Path, option: str, what: str = "store") -> Iterator[Path]:
    """Hold the lock of ``folder`` for the block: refuse at once if another process holds it.

    Parameters
    ----------
    folder : str or Path
        The store or run folder about to be written (it need not exist; the folders above it are made
        for the lock file, and removed again at the end if nothing else came to be in them).
    option : str
        The option that named it, for the messages.
    what : str, optional
        What ``folder`` is, in words (``store``, ``folder``), for the messages.

    Yields
    ------
    Path
        The lock file.

    Raises
    ------
    ExoPinError
        Another process holds the lock (its pid named), the lock file is a link or not a regular file, or
        the folder above cannot be written (:class:`~exo_pin.errors.WriteError`).
    """
    path = lock_path(folder)
    if _HELD.get(path, (None, 0))[0] == os.getpid():  # this process holds it already (a command, then its library call)
        _HELD[path] = (os.getpid(), _HELD[path][1] + 1)
        try:
            yield path
        finally:
            _HELD[path] = (os.getpid(), _HELD[path][1] - 1)
            if _HELD[path][1] == 0:
                del _HELD[path]
        return
    made = _make_parents(path.parent, option)
    try:
        fd = _acquire(path, Path(folder), option, what)
    except BaseException:
        remove_empty(made)
        raise
    _HELD[path] = (os.getpid(), 1)
    try:
        with sigterm_raises(only_if_default=True):
            yield path
    finally:
        _HELD.pop(path, None)
        _release(fd, path)
        remove_empty(made)


def _make_parents(parent: Path, option: str) -> list[Path]:
    """Make ``parent`` and the folders above it that are missing; the ones made, outermost first."""
    made = []
    for p in missing_folders(parent):
        try:
            p.mkdir()
        except FileExistsError:
            continue
        except OSError as exc:
            remove_empty(made)
            err = write_error(exc, p)
            if err is None:
                raise
            raise type(err)(f"{option}: {err}", path=p) from None
        made.append(p)
    return made


def _acquire(path: Path, folder: Path, option: str, what: str) -> int:
    """Open, lock and stamp the lock file; the open descriptor that holds the lock."""
    for _ in range(20):  # a holder that releases between our open and our flock unlinks the file: open again
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            if exc.errno in (errno.ELOOP, errno.ENXIO, errno.EISDIR):
                raise ExoPinError(f"{option}: {folder}'s lock file {path} is a link or not a regular file; remove it",
                                  option=option, file=path) from None
            err = write_error(exc, path)
            if err is None:
                raise
            raise type(err)(f"{option}: cannot lock {folder} ({err})", path=path) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            owner = _pid_in(fd)
            os.close(fd)
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise
            who = f"process {owner}" if owner is not None else "another process"
            raise ExoPinError(f"{option}: {folder} is in use by {who} (its lock {path}); wait for it to finish, or "
                              f"give another {what}", option=option, file=folder) from None
        try:
            here, held = os.stat(path, follow_symlinks=False), os.fstat(fd)
        except FileNotFoundError:
            here = held = None
        if here is None or (here.st_dev, here.st_ino) != (held.st_dev, held.st_ino):
            os.close(fd)
            continue
        _stamp(fd, path, folder, option)
        return fd
    raise ExoPinError(f"{option}: {folder} is in use by another process (its lock {path} keeps changing hands); "
                      f"give another {what}", option=option, file=folder)


def _stamp(fd: int, path: Path, folder: Path, option: str) -> None:
    """Write our pid into the lock we hold, saying so where it was a dead process's."""
    old = _pid_in(fd)
    if old is not None and old != os.getpid():
        state = "is no longer running" if not process_alive(old) else "no longer holds it"
        print(f"exo-pin: warning: {option}: {folder} had a stale lock of process {old}, which {state}; taking it over",
              file=sys.stderr, flush=True)
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)


def _release(fd: int, path: Path) -> None:
    """Remove the lock file (while it is still ours: never another's), then let the lock go."""
    try:
        here, held = os.stat(path, follow_symlinks=False), os.fstat(fd)
        if (here.st_dev, here.st_ino) == (held.st_dev, held.st_ino):
            os.unlink(path)
    except OSError:
        pass
    finally:
        os.close(fd)
