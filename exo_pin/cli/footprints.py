"""What a command writes and what it reads, checked before any work starts (``docs/conventions.md``, command line).

A command declares its outputs when it registers (:func:`declare_outputs`: :data:`FOLDER`, :data:`FILE`,
:data:`STORE`, :data:`PAGE`, :data:`DATA_FILE`); :func:`check_outputs` then refuses, in one line naming the
option, an output that:

- lies inside exo_pin's installed package (its modules, the shipped networks, the ``urdf`` data): the
  package's own files are never written;
- is one of the command's inputs (:data:`INPUTS`; a shipped name, ``--coefficients paper``, ``--actuators
  default``, ``--network lagrangian``, stands for the package file it reads);
- is another output of the same command, or a file that one of its output folders writes (:func:`folder_files`);
- exists and is not a regular file (a FIFO, a device, a symbolic link), or cannot be written.

The folders this check makes (an ``--output`` that did not exist) are listed, so that the command line
removes them again when the command then writes nothing (:func:`remove_created`).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import ExoPinError
from ..util.resources import COEFFICIENT_SETS, URDF_DIR, coefficient_file
from ..util.writing import missing_folders, not_regular, remove_empty

__all__ = ["output_dir", "output_file", "output_store", "Output", "FOLDER", "FILE", "STORE", "PAGE", "DATA_FILE",
           "declare_outputs", "Footprint", "INPUTS", "folder_files", "view_page", "package_folders",
           "check_inputs_untouched", "check_outputs", "remove_created"]

PACKAGE_DIR = Path(__file__).resolve().parent.parent
"""exo_pin's installed package (an editable install: the repository's ``exo_pin/``)."""


# ---------------------------------------------------------------- outputs
remove_created = remove_empty
"""Remove the folders :func:`check_outputs` made that are still empty (:func:`~exo_pin.util.writing.remove_empty`)."""


def output_dir(path: str | Path, option: str = "--output", created: list[Path] | None = None) -> Path:
    """Make sure ``path`` is (or can become) a folder we can write into, before any work starts.

    Parameters
    ----------
    path : str or Path
        The folder.
    option : str
        Its option, for the message.
    created : list of Path, optional
        Where to note the folders made here (:func:`remove_created`).

    Returns
    -------
    Path

    Raises
    ------
    ExoPinError
        A file where the folder would be, or a folder that cannot be written.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ExoPinError(f"{option}: {p} exists and is not a folder", option=option, file=p)
    missing = missing_folders(p)
    try:
        p.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=p):
            pass
    except OSError as exc:
        remove_created(missing)
        raise ExoPinError(f"{option}: cannot write into {p}: {exc.strerror or exc}", option=option, file=p) from None
    if created is not None:
        created.extend(missing)
    return p


def output_file(path: str | Path, option: str = "--output", created: list[Path] | None = None) -> Path:
    """Make sure ``path`` can be written as a regular file (its folder made if need be), before any work.

    Parameters
    ----------
    path : str or Path
        The file.
    option : str
        Its option, for the message.
    created : list of Path, optional
        Where to note the folders made here.

    Returns
    -------
    Path

    Raises
    ------
    ExoPinError
        A folder, a FIFO, a device or a symbolic link at ``path`` (it would be replaced), or a folder that
        cannot be written.
    """
    p = Path(path)
    _regular_or_absent(p, option)
    output_dir(p.parent if str(p.parent) else Path("."), option, created)
    return p


def _regular_or_absent(p: Path, option: str) -> None:
    kind = not_regular(p)
    if kind == "a folder" or (kind is None and p.is_dir()):
        raise ExoPinError(f"{option}: {p} is a folder; give a file name", option=option, file=p)
    if kind is not None:
        hint = "; give the link's target to write there" if kind.startswith("a symbolic link") else ""
        raise ExoPinError(f"{option}: {p} is {kind}, not a regular file; exo_pin replaces only regular files{hint}",
                          option=option, file=p)


def output_store(path: str | Path, option: str = "--output", created: list[Path] | None = None) -> Path:
    """Make sure ``path`` is one of our stores or can become one: never a folder of other files.

    Parameters
    ----------
    path : str or Path
        The store.
    option : str
        Its option, for the message.
    created : list of Path, optional
        Where to note the folders made here.

    Returns
    -------
    Path
    """
    from ..dataset.store import check_new_store, is_store

    p = Path(path)
    if not is_store(p):
        check_new_store(p)  # never overwrite a folder that is not one of our stores
    output_dir(p.parent if str(p.parent) else Path("."), option, created)
    return p


@dataclass(frozen=True)
class Output:
    """How an option's output is checked: ``form`` ``folder``, ``file`` or ``store``; the values in ``absent``
    mean "none" (``-``: stdout; ``""``: the command's default)."""

    form: str
    absent: tuple

    @property
    def tree(self) -> bool:
        """Whether everything under the path is written (a folder or a store)."""
        return self.form != "file"

    def __call__(self, value: str | None, option: str, created: list[Path] | None = None) -> None:
        if value not in self.absent:
            {"folder": output_dir, "file": output_file, "store": output_store}[self.form](value, option, created)


FOLDER = Output("folder", (None, "-"))
"""An output folder (``--output DIR``)."""
FILE = Output("file", (None, "-"))
"""An output file, or ``-``: stdout."""
STORE = Output("store", (None, "-"))
"""A training store: ours, or a new one."""
PAGE = Output("file", (None, ""))
"""An HTML page (``--html``; empty: the command's default)."""
DATA_FILE = Output("file", (None,))
"""An output file, never stdout (``--mot``)."""


def declare_outputs(p: argparse.ArgumentParser, **checks: Output) -> None:
    """Declare what ``p``'s options ``DEST=CHECK`` write (:data:`FOLDER`, :data:`FILE`, :data:`STORE`,
    :data:`PAGE`, :data:`DATA_FILE`), for :func:`check_outputs`, in this order.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    **checks : Output
        Each output option's ``dest`` and its kind.
    """
    p.set_defaults(outputs=tuple(checks.items()))


def view_page(args: argparse.Namespace) -> Path | None:
    """The page ``exo-pin view`` writes: ``--html``, else its default (``RUN_DIR/replay.html``, or the file's
    stem with ``.html`` in the working folder); None where no page is written (``--open``, or ``--mot`` alone).

    Parameters
    ----------
    args : argparse.Namespace
        ``view``'s parsed options.

    Returns
    -------
    Path or None
    """
    if args.html:
        return Path(args.html)
    if args.html is None and (args.open or args.mot):
        return None
    src = Path(args.source)
    return src / "replay.html" if src.is_dir() else Path(src.stem + ".html")


def folder_files(command: str, dest: str) -> tuple[str, ...]:
    """The files (names inside the folder) that ``command``'s folder output ``--DEST`` writes: each must be a
    regular file or absent, and no other output of the command may be one of them.

    Parameters
    ----------
    command : str
        The command (``track``).
    dest : str
        The folder option's ``dest``.

    Returns
    -------
    tuple of str
    """
    if (command, dest) == ("track", "output"):
        from ..sim.results import RUN_FILES

        return RUN_FILES
    if (command, dest) == ("compare", "output"):
        from ..studies.compare import REPORT_FILES

        return tuple(f for f in REPORT_FILES if "." in f)
    if (command, dest) == ("train", "output"):
        from ..networks.checkpoint import CHECKPOINT_FILES

        return CHECKPOINT_FILES[::-1]  # the tensors first, as save writes them
    if (command, dest) == ("inspect", "output"):
        return ("inspect.json",)
    return ()


def _declared(args: argparse.Namespace) -> list[tuple[str, str, Output]]:
    """The outputs given: (``--DEST``, the path, its kind), ``view``'s default page included."""
    out = []
    for dest, check in getattr(args, "outputs", ()):
        value = getattr(args, dest, None)
        if getattr(args, "command", None) == "view" and dest == "html":
            page = view_page(args)
            value = None if page is None else str(page)
        if value not in check.absent:
            out.append((f"--{dest}", value, check))
    return out


# ---------------------------------------------------------------- inputs
Footprint = list[tuple[Path, bool]]
"""The paths an option reads or writes: (path, whether everything under it counts)."""


def _given(value: str | None) -> bool:
    return value not in (None, "", "-")


def _file_input(value: str | None) -> Footprint:
    """A trajectory: a file unless it is a generated motion's spec (``paper:...``, ``walking:...``)."""
    if not _given(value) or (":" in value and not Path(value).exists()):
        return []
    return [(Path(value), False)]


def _coefficients_input(value: str | None) -> Footprint:
    """A coefficient set: its YAML, the package's own for a shipped name."""
    if not _given(value):
        return []
    return [(coefficient_file(value) if value in COEFFICIENT_SETS else Path(value), False)]


def _actuators_input(value: str | None) -> Footprint:
    """An actuator set: its YAML, the package's own for ``default`` (``none`` reads nothing)."""
    from ..leg.actuators import ACTUATOR_DIR

    if not _given(value) or value == "none":
        return []
    return [(ACTUATOR_DIR / "default.yaml" if value == "default" else Path(value), False)]


def _network_input(value: str | None) -> Footprint:
    """A checkpoint folder: the two files it is read from; a shipped name, its folder in the package."""
    from ..networks.checkpoint import CHECKPOINT_FILES, PRETRAINED_DIR, SHIPPED

    if not _given(value):
        return []
    if value in SHIPPED:
        return [(PRETRAINED_DIR / value, True)]
    return [(Path(value) / name, False) for name in CHECKPOINT_FILES]


def _tree_input(value: str | None) -> Footprint:
    """A store or a folder of them: all of it."""
    return [(Path(value), True)] if _given(value) else []


def _named_tree_input(value: str | None) -> Footprint:
    """``NAME=STORE.zarr|DIR``."""
    return _tree_input(value.partition("=")[2]) if _given(value) else []


def _run_input(value: str | None) -> Footprint:
    """``view``'s source: a run folder (the two files it reads) or a trajectory file."""
    if not _given(value):
        return []
    from ..sim.results import RUN_FILES

    p = Path(value)
    return [(p / name, False) for name in RUN_FILES] if p.is_dir() else [(p, False)]


INPUTS: dict[str, Callable[[str | None], Footprint]] = {
    "trajectory": _file_input, "coefficients": _coefficients_input, "network": _network_input, "init": _network_input,
    "actuators": _actuators_input, "mapping": lambda value: [(Path(value), False)] if _given(value) else [],
    "data": _tree_input, "test": _tree_input, "normaliser": _tree_input, "eval": _named_tree_input, "source": _run_input,
    "grf": _file_input, "osim_model": _file_input,
}
"""Every option (by ``dest``) that names something a command reads, and what of it is read: an output
may never be one of these (:func:`check_outputs`). ``tests/test_cli.py`` checks that every option taking a
path is here or among the command's declared outputs."""


def _real(p: Path | str) -> str:
    return os.path.realpath(os.path.abspath(p))


def _inside(inner: str, outer: str) -> bool:
    return inner == outer or inner.startswith(outer.rstrip(os.sep) + os.sep)


def _same(a: Path, b: Path) -> bool:
    """The same file: the same path once links are followed, or a hard link."""
    try:
        return _real(a) == _real(b) or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return _real(a) == _real(b)


def _overlap(out: Path, out_tree: bool, inp: Path, in_tree: bool) -> str | None:
    """How writing ``out`` can change ``inp``: ``"is"`` (the same file, links followed), ``"holds"`` (the
    input inside the output's tree), ``"lies inside"`` (the output inside the input's tree); else None."""
    if _same(out, inp):
        return "is"
    ro, ri = _real(out), _real(inp)
    if out_tree and _inside(ri, ro):
        return "holds"
    if in_tree and _inside(ro, ri):
        return "lies inside"
    return None


def _footprints(args: argparse.Namespace, table: dict) -> list[tuple[str, Path, bool]]:
    out = []
    for dest, read in table.items():
        values = getattr(args, dest, None)
        if dest == "actuators" and values is None and getattr(args, "digital", False):
            values = "default"  # --digital's actuators
        for value in values if isinstance(values, (list, tuple)) else [values]:
            named = f"--{dest} {value}" if dest != "source" else str(value)
            out += [(named, p, tree) for p, tree in read(value)]
    return out


def check_inputs_untouched(args: argparse.Namespace) -> None:
    """Refuse, before any work, a command whose output is also one of its inputs (:data:`INPUTS`): the
    same file, links followed, an input inside an output folder, or an output inside an input store.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line, with its declared ``outputs``.

    Raises
    ------
    ExoPinError
        Naming the output option, the input option and both paths.
    """
    inputs = _footprints(args, INPUTS)
    for option, value, check in _declared(args):
        for named, path, in_tree in inputs:
            how = _overlap(Path(value), check.tree, path, in_tree)
            if how:
                raise ExoPinError(f"{option}: {value} {how} the input {named}; writing there would overwrite it: "
                                  f"choose another {option} path", option=option, file=value)


def package_folders() -> tuple[Path, ...]:
    """The folders of the installed package that no command writes into: its modules and shipped networks, and
    the ``urdf`` data (the templates, coefficient and actuator sets), links resolved.

    Returns
    -------
    tuple of Path
    """
    return tuple(dict.fromkeys(Path(_real(p)) for p in (PACKAGE_DIR, URDF_DIR)))


def _check_outside_package(outputs: list[tuple[str, str, Output]]) -> None:
    for option, value, _ in outputs:
        for root in package_folders():
            if _inside(_real(value), str(root)):
                raise ExoPinError(f"{option}: {value} lies inside exo_pin's installed package ({root}); its own files "
                                  f"are never written: choose a path outside it", option=option, file=value)


def _check_distinct(args: argparse.Namespace, outputs: list[tuple[str, str, Output]]) -> None:
    """Refuse two outputs at one path: two files, two folders, a file and a folder, or a file that a folder
    output writes."""
    command = getattr(args, "command", None) or ""
    for i, (option, value, check) in enumerate(outputs):
        for k, (other, path, other_check) in enumerate(outputs):
            what = None
            if check.tree:
                what = f"also {other}'s folder" if other_check.tree and k < i and _same(Path(value), Path(path)) else None
            elif not other_check.tree and k < i and _same(Path(value), Path(path)):
                what = f"also {other}'s output"
            elif other_check.tree and _same(Path(value), Path(path)):
                what = f"{other}'s folder"
            elif other_check.tree:
                names = [n for n in folder_files(command, other[2:]) if _same(Path(value), Path(path) / n)]
                what = f"the {names[0]} that {other} {path} writes" if names else None
            if what:
                raise ExoPinError(f"{option}: {value} is {what}; one would overwrite the other: give each output its "
                                  f"own path", option=option, file=value)


def _check_folder_files(args: argparse.Namespace, outputs: list[tuple[str, str, Output]]) -> None:
    """A file that a folder output writes must be a regular file, or absent."""
    command = getattr(args, "command", None) or ""
    for option, value, check in outputs:
        if check.tree:
            for name in folder_files(command, option[2:]):
                _regular_or_absent(Path(value) / name, option)


def check_outputs(args: argparse.Namespace, created: list[Path] | None = None) -> None:
    """Check the outputs the command declared, before any work: an output that is also an input
    (:func:`check_inputs_untouched`), inside the package, two outputs at one path, then a file-system fault; the message
    names the option (``--DEST``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line, with its declared ``outputs``.
    created : list of Path, optional
        Where to note the folders the check makes (:func:`remove_created`).

    Raises
    ------
    ExoPinError
        The first output refused.
    """
    outputs = _declared(args)
    check_inputs_untouched(args)
    _check_outside_package(outputs)
    _check_distinct(args, outputs)
    for option, value, check in outputs:
        check(value, option, created)
    _check_folder_files(args, outputs)
