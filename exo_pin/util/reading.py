"""Every file the package reads from a user goes through here: a regular file, bounded by its size, parsed safely.

A FIFO, a device or a folder named as an input would block or never end (``/dev/zero`` reads until the
memory runs out); a file far larger than any real one of its kind would exhaust the memory when parsed.
Both are refused before a byte is read, as :class:`~exo_pin.errors.ExoPinError` naming the option and the
path. JSON is refused when it is not the shape a reader expects or is nested deeper than any of ours
(``RecursionError`` is not a user's message); YAML aliases that stand for more than 10,000 values, which
expand a 339-byte file into gigabytes when walked or shown (the "billion laughs"), are refused where they
cross that bound.
:func:`shown` formats a value of any size into a bounded message.
"""

from __future__ import annotations

import json
import os
import reprlib
import stat
from pathlib import Path
from typing import Any

from ..errors import ExoPinError

__all__ = ["file_kind", "regular_file", "read_bytes", "read_text", "read_json", "read_yaml", "yaml_loader", "shown",
           "MiB", "CONFIG_MAX_BYTES", "JSON_MAX_DEPTH", "YAML_MAX_ALIASED_NODES"]

MiB = 1 << 20
CONFIG_MAX_BYTES = 4 * MiB
"""The largest YAML or JSON configuration read (a coefficient or actuator set, a mapping, ``model.json``,
``metrics.json``, a store's ``zarr.json``): ours are a few kB."""
JSON_MAX_DEPTH = 64
"""The deepest nesting a JSON document of ours may have (they have at most 6 levels)."""

_repr = reprlib.Repr()
_repr.maxstring = _repr.maxother = 60
_repr.maxlevel = 3
_repr.maxlist = _repr.maxtuple = _repr.maxdict = _repr.maxset = 6


def shown(value: Any, limit: int = 60) -> str:
    """``repr(value)``, bounded: at most ``limit`` characters and three levels, whatever the value's size.

    Parameters
    ----------
    value : Any
        What to show in a message.
    limit : int
        The most characters.

    Returns
    -------
    str
    """
    text = _repr.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def file_kind(mode: int) -> str | None:
    """What a file of ``mode`` (``os.stat``'s ``st_mode``) is, in words, where it is not a regular file: ``"a
    folder"``, ``"a FIFO (named pipe)"``, ``"a device"``, ``"a socket"``, ``"not a regular file"``; None for a
    regular file.

    Parameters
    ----------
    mode : int
        The file's mode.

    Returns
    -------
    str or None
    """
    if stat.S_ISREG(mode):
        return None
    return ("a folder" if stat.S_ISDIR(mode) else "a FIFO (named pipe)" if stat.S_ISFIFO(mode)
            else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode)
            else "not a regular file")


def regular_file(path: str | Path, option: str, max_bytes: int) -> Path:
    """``path``, checked to be a regular file (links followed) of at most ``max_bytes``, before it is opened.

    Parameters
    ----------
    path : str or Path
        The file to read.
    option : str
        The option or parameter that named it, for the message.
    max_bytes : int
        The largest size accepted.

    Returns
    -------
    Path

    Raises
    ------
    ExoPinError
        Missing, unreadable, not a regular file (a FIFO, a device, a socket, a folder), or too large.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        raise ExoPinError(f"{option}: cannot read {p}: {exc.strerror or exc}", option=option, file=p) from None
    kind = file_kind(st.st_mode)
    if kind is not None:
        what = kind if kind.startswith("not") else f"is {kind}"
        raise ExoPinError(f"{option}: {p} {what}; give a regular file", option=option, file=p)
    if st.st_size > max_bytes:
        raise ExoPinError(f"{option}: {p} is {st.st_size / MiB:.1f} MiB, larger than the {max_bytes / MiB:.0f} MiB "
                          f"any such file needs; refused before reading it", option=option, file=p)
    return p


def read_bytes(path: str | Path, option: str, max_bytes: int) -> bytes:
    """The bytes of a regular file of at most ``max_bytes`` (:func:`regular_file`); never more are read,
    even if the file grows meanwhile.

    Parameters
    ----------
    path : str or Path
        The file.
    option : str
        Who named it, for the message.
    max_bytes : int
        The largest size accepted.

    Returns
    -------
    bytes
    """
    p = regular_file(path, option, max_bytes)
    try:
        with open(p, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise ExoPinError(f"{option}: cannot read {p}: {exc.strerror or exc}", option=option, file=p) from None
    if len(data) > max_bytes:
        raise ExoPinError(f"{option}: {p} grew past {max_bytes / MiB:.0f} MiB while read", option=option, file=p)
    return data


def read_text(path: str | Path, option: str, max_bytes: int, encoding: str = "utf-8") -> str:
    """The text of a regular file of at most ``max_bytes``, decoded (``utf-8-sig`` drops a byte-order mark).

    Parameters
    ----------
    path : str or Path
        The file.
    option : str
        Who named it.
    max_bytes : int
        The largest size accepted.
    encoding : str
        The text's encoding.

    Returns
    -------
    str

    Raises
    ------
    ExoPinError
        As :func:`read_bytes`, or the bytes are not text in ``encoding`` (naming the byte).
    """
    data = read_bytes(path, option, max_bytes)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        raise ExoPinError(f"{option}: {path}: not {encoding.upper()} text ({exc.reason} at byte offset {exc.start})",
                          option=option, file=path) from None


def _depth(obj: Any, limit: int) -> int:
    """The nesting depth of a parsed JSON value, iteratively (no recursion), stopping past ``limit``."""
    deepest, stack = 0, [(obj, 1)]
    while stack:
        node, d = stack.pop()
        if isinstance(node, (dict, list)):
            deepest = max(deepest, d)
            if deepest > limit:
                return deepest
            stack.extend((child, d + 1) for child in (node.values() if isinstance(node, dict) else node))
    return deepest


def read_json(path: str | Path, option: str, expect: type | tuple[type, ...] = dict,
              max_bytes: int = CONFIG_MAX_BYTES, max_depth: int = JSON_MAX_DEPTH) -> Any:
    """A JSON document of the shape a reader expects (a mapping by default), bounded in size and nesting.

    Parameters
    ----------
    path : str or Path
        The file.
    option : str
        Who named it (``"--network"``, ``"view"``, a store), for the message.
    expect : type or tuple of type
        The top level's type.
    max_bytes : int
        The largest size accepted.
    max_depth : int
        The deepest nesting accepted.

    Returns
    -------
    Any
        The parsed document.

    Raises
    ------
    ExoPinError
        Not JSON (line and column), nested deeper than ``max_depth``, or not ``expect`` at the top.
    """
    text = read_text(path, option, max_bytes)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ExoPinError(f"{option}: {path}: not JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}",
                          option=option, file=path, row=exc.lineno) from None
    except RecursionError:
        raise ExoPinError(f"{option}: {path}: JSON nested deeper than Python can parse; ours have at most "
                          f"{max_depth} levels", option=option, file=path) from None
    if _depth(doc, max_depth) > max_depth:
        raise ExoPinError(f"{option}: {path}: JSON nested more than {max_depth} levels deep; not a file of ours",
                          option=option, file=path)
    if not isinstance(doc, expect):
        names = " or ".join({dict: "an object", list: "a list"}.get(t, t.__name__)
                            for t in (expect if isinstance(expect, tuple) else (expect,)))
        got = {dict: "an object", list: "a list", str: "a string"}.get(type(doc), type(doc).__name__)
        raise ExoPinError(f"{option}: {path}: expected {names} at the top level of the JSON, got {got}",
                          option=option, file=path)
    return doc


_LOADER = None
YAML_MAX_ALIASED_NODES = 10_000
"""The most values YAML aliases may stand for in one document: a drive reused by an alias (``knee: *hip``) is
a few; the "billion laughs" is 9^9."""


def _node_count(node) -> int:
    """How many values a composed YAML node stands for once its aliases are expanded (iteratively; each
    node counted once per reference, so a nested alias counts its whole expansion)."""
    count, stack = 0, [node]
    while stack:
        n = stack.pop()
        count += 1
        if count > YAML_MAX_ALIASED_NODES:
            return count
        value = n.value
        if isinstance(value, list):
            for item in value:
                stack.extend(item if isinstance(item, tuple) else (item,))
    return count


def yaml_loader():
    """PyYAML's ``SafeLoader``, with aliases that stand for more than :data:`YAML_MAX_ALIASED_NODES` values
    refused (they can expand exponentially: the "billion laughs") and
    numbers written as YAML 1.2 writes them (``1e300``, ``-2E5``: floats, where YAML 1.1 reads strings).

    Returns
    -------
    type
        A loader class for ``yaml.load(text, Loader=...)``.
    """
    global _LOADER
    if _LOADER is None:
        import re

        import yaml
        from yaml.composer import ComposerError
        from yaml.events import AliasEvent

        class Loader(yaml.SafeLoader):
            def compose_node(self, parent, index):
                if self.check_event(AliasEvent):
                    event = self.peek_event()
                    node = self.anchors.get(event.anchor)
                    if node is not None:
                        self._expanded = getattr(self, "_expanded", 0) + _node_count(node)
                        if self._expanded > YAML_MAX_ALIASED_NODES:
                            raise ComposerError(None, None, f"aliases (*{event.anchor} and before) expand to more than "
                                                f"{YAML_MAX_ALIASED_NODES:,} values; exo_pin refuses aliases that expand "
                                                "without bound", event.start_mark)
                return super().compose_node(parent, index)

        float12 = re.compile(r"^[-+]?(?:\d[\d_]*)?(?:\.\d*)?[eE][-+]?\d+$")
        Loader.add_implicit_resolver("tag:yaml.org,2002:float", float12, list("-+0123456789."))
        _LOADER = Loader
    return _LOADER


def read_yaml(path: str | Path, option: str, max_bytes: int = CONFIG_MAX_BYTES) -> Any:
    """A YAML document read with :func:`yaml_loader` (nothing in it is executed), bounded in size.

    Parameters
    ----------
    path : str or Path
        The file.
    option : str
        Who named it, for the message.
    max_bytes : int
        The largest size accepted.

    Returns
    -------
    Any
        The parsed document.

    Raises
    ------
    ExoPinError
        As :func:`read_text`; a syntax error, a tag ``safe_load`` refuses or an expanding alias, named with
        its line and column.
    """
    import yaml

    text = read_text(path, option, max_bytes)
    try:
        return yaml.load(text, Loader=yaml_loader())  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f", line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ExoPinError(f"{option}: {path}{where}: not valid YAML: {problem}", option=option, file=path,
                          row=None if mark is None else mark.line + 1) from None
