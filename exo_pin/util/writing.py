"""Every file the package writes goes through here: to a temporary name beside it, then renamed into place.

A run interrupted, killed or stopped by a full disk leaves either the previous file or the new one,
never half of one (``os.replace`` is atomic on POSIX and Windows within one file system). A write
the file system refuses (a full disk, a file-size limit, no permission, a read-only mount) raises
:class:`~exo_pin.errors.WriteError` naming the path, with the temporary file removed. Only a regular
file (or nothing) is ever replaced: a FIFO, a device, a folder or a symbolic link where a file is to be
written is refused (:func:`not_regular`), never renamed over. A temporary file left by a process that was
killed (``SIGKILL``, a power cut) is removed the next time the same file is written, once its process is
gone (:func:`sweep_stale`). A set of files that belongs together (a comparison's report, tables and runs)
is written into a hidden folder and moved into place at the end (:func:`staged`).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import shutil
import stat
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from ..errors import WriteError
from .budget import process_alive
from .reading import file_kind

__all__ = ["replacing", "write_text", "write_bytes", "write_json", "save_figure", "write_error", "FILE_SYSTEM_ERRNOS",
           "missing_folders", "remove_empty", "not_regular", "temporary_name", "sweep_stale", "staged", "incomplete",
           "INCOMPLETE"]

FILE_SYSTEM_ERRNOS = frozenset(e for e in (errno.ENOSPC, errno.EFBIG, errno.EACCES, errno.EPERM, errno.EROFS,
                                           getattr(errno, "EDQUOT", None)) if e is not None)
"""The errors that are the machine's state, not a bug: full disk or quota, file-size limit, permissions, read-only."""

INCOMPLETE = ".exo_pin.incomplete"
"""The marker a :func:`staged` folder holds while its entries are being moved into place: a reader refuses it."""

_TEMPORARY = re.compile(r"^\.(?P<stem>.+)\.(?P<pid>[1-9]\d{0,9})\.(?P<kind>tmp|old)(?P<suffix>\.[^.]+)?$")


def write_error(exc: OSError, path: str | Path | None = None) -> WriteError | None:
    """``exc`` as a :class:`~exo_pin.errors.WriteError` naming ``path`` (or the file the OS named), if it is
    one of :data:`FILE_SYSTEM_ERRNOS`; else None (a bug, to be shown with its traceback).

    Parameters
    ----------
    exc : OSError
        The error a write raised.
    path : str or Path, optional
        The file being written (default: the error's own file name, else ``a file``).

    Returns
    -------
    WriteError or None
    """
    if exc.errno not in FILE_SYSTEM_ERRNOS:
        return None
    where = path if path is not None else exc.filename if exc.filename is not None else "a file"
    return WriteError(f"cannot write {where}: {exc.strerror or exc}", path=where)


def missing_folders(path: str | Path) -> list[Path]:
    """``path`` and those of its parents that do not exist (a dangling link counts as existing), outermost
    first: the folders a write there would make, for :func:`remove_empty` to take back.

    Parameters
    ----------
    path : str or Path
        A folder about to be made.

    Returns
    -------
    list of Path
    """
    p, out = Path(path), []
    while str(p) not in ("", ".") and not os.path.lexists(p):
        out.append(p)
        if p.parent == p:
            break
        p = p.parent
    return out[::-1]


def remove_empty(folders: list[Path]) -> None:
    """Remove the folders of ``folders`` (outermost first, as :func:`missing_folders` lists them) that are
    still empty, deepest first: what came to be in one stays.

    Parameters
    ----------
    folders : list of Path
        The folders a command made.
    """
    for p in reversed(folders):
        with contextlib.suppress(OSError):
            os.rmdir(p)


def not_regular(path: str | Path) -> str | None:
    """What ``path`` is, if it exists and is not a regular file (``"a symbolic link to T"``, ``"a FIFO (named
    pipe)"``, ``"a device"``, ``"a folder"``, ``"a socket"``); None where it is a regular file or absent.
    A link is not followed: writing "through" one would replace the link, or write where the user did not name.

    Parameters
    ----------
    path : str or Path
        The file about to be written.

    Returns
    -------
    str or None
    """
    try:
        mode = os.lstat(path).st_mode
    except OSError:
        return None
    if stat.S_ISLNK(mode):
        return f"a symbolic link (to {os.readlink(path)})"
    return file_kind(mode)


def _refuse_not_regular(path: Path) -> None:
    kind = not_regular(path)
    if kind is not None:
        hint = " (give the link's target to write there)" if kind.startswith("a symbolic link") else ""
        raise WriteError(f"cannot write {path}: it is {kind}; only a regular file is ever replaced{hint}", path=path)


def temporary_name(path: str | Path, kind: str = "tmp") -> Path:
    """The hidden name beside ``path`` this process writes it under: ``.NAME.PID.tmp.SUFFIX``.

    Parameters
    ----------
    path : str or Path
        The file to write.
    kind : str
        ``tmp`` (being written) or ``old`` (being replaced, :func:`staged`).

    Returns
    -------
    Path
    """
    path = Path(path)
    return path.with_name(f".{path.stem}.{os.getpid()}.{kind}{path.suffix}")


def _stale_of(folder: str, stem: str, suffix: str) -> list[str]:
    """The names in ``folder`` of the temporaries of ``stem + suffix`` whose process is gone."""
    try:
        names = os.listdir(folder)
    except OSError:
        return []
    out = []
    for name in names:
        m = _TEMPORARY.match(name)
        if m is not None and m["stem"] == stem and (m["suffix"] or "") == suffix and not process_alive(int(m["pid"])):
            out.append(name)
    return out


def sweep_stale(path: str | Path, folders: bool = False) -> list[Path]:
    """Remove the temporaries of ``path`` (``.NAME.PID.tmp.SUFFIX``, :func:`temporary_name`) whose process is
    gone: what a ``SIGKILL`` during its write left. Nothing else is touched: another file's temporaries, a live
    process's, a name that does not match exactly, a link.

    Parameters
    ----------
    path : str or Path
        The file about to be written (its folder is listed).
    folders : bool
        The temporaries are :func:`staged` folders (``.NAME.PID.tmp``, ``.NAME.PID.old``), not files.

    Returns
    -------
    list of Path
        What was removed.
    """
    path = Path(path)
    folder = os.path.abspath(path.parent if str(path.parent) else ".")
    names = _stale_of(folder, path.stem, path.suffix)
    removed = []
    for name in names:
        full = os.path.join(folder, name)
        kind = _TEMPORARY.match(name)["kind"]
        with contextlib.suppress(OSError):
            if not folders and kind == "tmp" and stat.S_ISREG(os.lstat(full).st_mode):
                os.unlink(full)
            elif folders and stat.S_ISDIR(os.lstat(full).st_mode):
                shutil.rmtree(full)
            else:
                continue
            removed.append(Path(full))
    return removed


@contextlib.contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; renamed onto ``path`` when the block ends normally,
    removed when it raises.

    The temporary name keeps ``path``'s suffix (matplotlib and numpy choose a format by it) and is
    hidden (``.NAME.PID.tmp.SUFFIX``), so a listing of the folder never shows a half-written file; those
    of ``path`` that dead processes left are removed first (:func:`sweep_stale`).

    Parameters
    ----------
    path : str or Path
        The file to write; its folder must exist.

    Yields
    ------
    Path
        Where to write.

    Raises
    ------
    WriteError
        The file system refused the write (:data:`FILE_SYSTEM_ERRNOS`), or ``path`` exists and is not a
        regular file (:func:`not_regular`: a FIFO, a device, a folder, a symbolic link), before anything is written.
    """
    path = Path(path)
    _refuse_not_regular(path)
    sweep_stale(path)
    tmp = temporary_name(path)
    try:
        yield tmp
        _refuse_not_regular(path)  # made meanwhile
        os.replace(tmp, path)
    except OSError as exc:
        _remove(tmp)
        err = write_error(exc, path)
        if err is None:
            raise
        raise err from None
    except BaseException:
        _remove(tmp)
        raise


def _remove(tmp: Path) -> None:
    with contextlib.suppress(OSError):
        tmp.unlink()
def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (:func:`replacing`).

    Parameters
    ----------
    path : str or Path
        The file.
    data : bytes
        Its content.

    Returns
    -------
    Path
        ``path``.
    """
    with replacing(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    return Path(path)


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`replacing`).

    Parameters
    ----------
    path : str or Path
        The file.
    text : str
        Its content.

    Returns
    -------
    Path
        ``path``.
    """
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: str | Path, obj: Any, indent: int = 2, **dumps: Any) -> Path:
    """Write ``obj`` as JSON to ``path`` atomically.

    Parameters
    ----------
    path : str or Path
        The file.
    obj : Any
        What :func:`json.dumps` takes.
    indent : int
        JSON indentation.
    **dumps
        More :func:`json.dumps` options (``default=...``).

    Returns
    -------
    Path
        ``path``.
    """
    return write_text(path, json.dumps(obj, indent=indent, **dumps))


def save_figure(fig, path: str | Path, **savefig: Any) -> Path:
    """``fig.savefig`` to ``path`` atomically.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        The image; its suffix picks the format.
    **savefig
        ``savefig``'s options (``dpi=...``).

    Returns
    -------
    Path
        ``path``.
    """
    with replacing(path) as tmp:
        fig.savefig(tmp, **savefig)
    return Path(path)


@contextlib.contextmanager
def staged(folder: str | Path, name: str, replaces: Iterable[str] = ()) -> Iterator[Path]:
    """A hidden folder inside ``folder`` to write a set of entries into; when the block ends normally they
    replace ``folder``'s entries of the same names (and those named in ``replaces``), everything else in
    ``folder`` kept. When it raises (an interruption, a full disk), ``folder`` is as it was.

    The stage is ``.NAME.PID.tmp`` (a dead process's is removed first, :func:`sweep_stale`). The move into
    place takes a few renames: while they run, ``folder`` holds :data:`INCOMPLETE` (readers refuse it,
    :func:`incomplete`), the entries being replaced wait in ``.NAME.PID.old``, and an error among the renames
    puts them back.

    Parameters
    ----------
    folder : str or Path
        Where the entries belong (made if need be).
    name : str
        What the set is (``comparison``): the stage's name.
    replaces : iterable of str
        More entries of ``folder`` that belong to the set being replaced (an earlier set's figures).

    Yields
    ------
    Path
        The stage: write the entries there.

    Raises
    ------
    WriteError
        The file system refused a write (:data:`FILE_SYSTEM_ERRNOS`).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    sweep_stale(folder / name, folders=True)
    stage = temporary_name(folder / name)
    shutil.rmtree(stage, ignore_errors=True)
    try:
        stage.mkdir()
        yield stage
        _move_into_place(stage, folder, temporary_name(folder / name, "old"), replaces)
    except OSError as exc:
        shutil.rmtree(stage, ignore_errors=True)
        err = write_error(exc, folder)
        if err is None:
            raise
        raise err from None
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def _move_into_place(stage: Path, folder: Path, old: Path, replaces: Iterable[str]) -> None:
    """:func:`staged`'s renames: the old entries aside, the new ones in, the old removed; undone on an error."""
    entries = sorted(os.listdir(stage))
    for entry in entries:  # a regular file replaces a regular file, a folder a folder: never a link, a FIFO, a device
        have, want = not_regular(folder / entry), not_regular(stage / entry)
        if os.path.lexists(folder / entry) and have != want:
            raise WriteError(f"cannot write {folder / entry}: it is {have or 'a regular file'}, where "
                             f"{want or 'a regular file'} goes; only a regular file or a folder is ever replaced",
                             path=folder / entry)
    marker = folder / INCOMPLETE
    write_text(marker, f"{os.getpid()}\n")
    old.mkdir(exist_ok=True)
    aside, placed = [], []
    try:
        for entry in sorted(set(entries) | {e for e in replaces if e and "/" not in e and e not in (".", "..")}):
            if os.path.lexists(folder / entry):
                os.replace(folder / entry, old / entry)
                aside.append(entry)
        for entry in entries:
            os.replace(stage / entry, folder / entry)
            placed.append(entry)
    except BaseException:
        try:
            for entry in placed:
                os.replace(folder / entry, stage / entry)
            for entry in aside:
                os.replace(old / entry, folder / entry)
            old.rmdir()
            _remove(marker)
        except OSError:  # not undone: the marker stays, and readers refuse the folder
            pass
        raise
    _remove(marker)
    shutil.rmtree(old, ignore_errors=True)
    shutil.rmtree(stage, ignore_errors=True)


def incomplete(path: str | Path, levels: int = 3) -> Path | None:
    """The :data:`INCOMPLETE` marker of ``path`` or of one of its ``levels`` nearest parents: a :func:`staged`
    folder whose entries were being moved into place when its process died; None where there is none.

    Parameters
    ----------
    path : str or Path
        A folder about to be read (a comparison's ``runs/MOVEMENT/CONTROLLER``).
    levels : int
        How many parents to look in.

    Returns
    -------
    Path or None
    """
    path = Path(os.path.abspath(path))
    for folder in [path, *path.parents][: levels + 1]:
        if os.path.lexists(folder / INCOMPLETE):
            return folder / INCOMPLETE
    return None
