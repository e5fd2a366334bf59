"""Every file the package writes goes through here: to a temporary name beside it, then renamed into place.

A run interrupted, killed or stopped by a full disk leaves either the previous file or the new one,
never half of one (``os.replace`` is atomic on POSIX and Windows within one file system). A write
the file system refuses (a full disk, a file-size limit, no permission, a read-only mount) raises
:class:`~exo_pin.errors.WriteError` naming the path, with the temporary file removed.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .errors import WriteError

__all__ = ["replacing", "write_text", "write_bytes", "write_json", "save_figure", "write_error", "FILE_SYSTEM_ERRNOS"]

FILE_SYSTEM_ERRNOS = frozenset(e for e in (errno.ENOSPC, errno.EFBIG, errno.EACCES, errno.EPERM, errno.EROFS,
                                           getattr(errno, "EDQUOT", None)) if e is not None)
"""The errors that are the machine's state, not a bug: full disk or quota, file-size limit, permissions, read-only."""


def write_error(exc: OSError, path: str | Path | None = None) -> WriteError | None:
    """``exc`` as a :class:`~exo_pin.errors.WriteError` naming ``path`` (or the file the OS named), if it is
    one of :data:`FILE_SYSTEM_ERRNOS`; else None (a bug, to be shown with its traceback).

    Parameters
    ----------
    exc : OSError
        The error a write raised.
    path : str or Path, optional
        The file being written (default: the error's own file name).

    Returns
    -------
    WriteError or None
    """
    if exc.errno not in FILE_SYSTEM_ERRNOS:
        return None
    where = path if path is not None else exc.filename
    return WriteError(f"cannot write {where}: {exc.strerror or exc}", path=where)


@contextlib.contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; renamed onto ``path`` when the block ends normally,
    removed when it raises.

    The temporary name keeps ``path``'s suffix (matplotlib and numpy choose a format by it) and is
    hidden (``.NAME.PID.tmp.SUFFIX``), so a listing of the folder never shows a half-written file.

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
        The file system refused the write (:data:`FILE_SYSTEM_ERRNOS`).
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        yield tmp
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
