"""Every exception and warning of exo_pin, in one place.

Ground floor (imports nothing from the package). Two roots:

* :class:`ExoPinError` — bad input: the message names the option, file, row or key at fault, and
  the error carries them as attributes (:attr:`~ExoPinError.option`, :attr:`~ExoPinError.file`,
  :attr:`~ExoPinError.row`, :attr:`~ExoPinError.column`). It is a ``ValueError``, so code that
  catches ``ValueError`` keeps working. Below it: :class:`UsageError` (the command line),
  :class:`TrajectoryFileError` and :class:`DerivativeCheckError` (trajectory files),
  :class:`CheckpointError` (network checkpoints) and :class:`ConfigurationError` (a model or an
  option set that cannot work, such as :class:`SingularConfigurationError`), :class:`StoreError`
  (a damaged training store), :class:`WriteError` (the file system refused a write: full disk,
  file-size limit, permissions) and :class:`ResourceError` (a run estimated not to fit the machine).
* :class:`RunFailed` — a run that started right but could not finish (:class:`TrainingDiverged`):
  one line on stderr and exit status 1, what was finished kept.
* :class:`ExoPinWarning` — a run that goes on but deserves a look: :class:`SingularityWarning`,
  :class:`SampledStabilityWarning`. ``warnings.simplefilter("error", ExoPinWarning)`` makes them all fatal.

The command line turns an :class:`ExoPinError` into one line on stderr and exit status 2, a
:class:`RunFailed` into one line and exit status 1; any
other exception is a bug of ours (or of a library) and shows its traceback (exit status 1).
"""

from __future__ import annotations

import re
from pathlib import Path

__all__ = [
    "ExoPinError",
    "UsageError",
    "ConfigurationError",
    "SingularConfigurationError",
    "TrajectoryFileError",
    "DerivativeCheckError",
    "CheckpointError",
    "StoreError",
    "WriteError",
    "ResourceError",
    "RunFailed",
    "TrainingDiverged",
    "ExoPinWarning",
    "SingularityWarning",
    "SampledStabilityWarning",
]

_LEADING_NAME = re.compile(r"^(--?[A-Za-z][\w-]*|[A-Za-z_][\w.]*):\s")


class ExoPinError(ValueError):
    """Bad input to exo_pin: the message names what is wrong and where.

    Parameters
    ----------
    message : str
        What is wrong, starting with the option or parameter at fault (``"scaler: expected ..."``).
    option : str, optional
        The option or parameter at fault; default: the message's leading ``name:``, if any.
    file : str or Path, optional
        The file at fault.
    row : int, optional
        The file's line number at fault (1 is the header).
    column : str, optional
        The file's column at fault.

    Attributes
    ----------
    option, file, row, column
        As given (``file`` as a ``str``), or None.
    """

    def __init__(self, message: str, *, option: str | None = None, file: str | Path | None = None,
                 row: int | None = None, column: str | None = None) -> None:
        super().__init__(message)
        if option is None and file is None:
            found = _LEADING_NAME.match(str(message))
            option = found.group(1) if found else None
        self.option = option
        self.file = None if file is None else str(file)
        self.row = row
        self.column = column


class UsageError(ExoPinError):
    """Bad input from the command line: reported in one line as argparse words it, exit status 2."""


class ConfigurationError(ExoPinError):
    """A model, controller or option set that cannot work as configured."""


class SingularConfigurationError(ConfigurationError, RuntimeError):
    """Forward dynamics is undefined: M(q) is singular (e.g. the hip gimbal without armature).

    Also a ``RuntimeError``, as it was before it joined :class:`ExoPinError`.
    """


class TrajectoryFileError(ExoPinError):
    """A trajectory file that does not follow the conventions (``file``, ``row``, ``column`` say where)."""


class DerivativeCheckError(TrajectoryFileError):
    """Derived velocities that disagree with the samples' finite differences: a reader failure."""


class CheckpointError(ExoPinError):
    """A checkpoint that cannot be loaded: missing, corrupt, tampered with or mismatched (``file``: the folder)."""


class StoreError(ExoPinError):
    """A training store that is damaged (a chunk missing, truncated or unreadable; metadata unreadable):
    ``file`` is the store, ``column`` the array and ``row`` the chunk's first row where known."""


class WriteError(ExoPinError):
    """The file system refused a write (no space, a file-size limit, no permission, read-only):
    ``file`` is the path. Nothing half-written is left (:mod:`exo_pin.util.writing`).

    Parameters
    ----------
    message : str
        What failed.
    path : str or Path, optional
        The file being written.
    """

    def __init__(self, message: str, path: str | Path | None = None) -> None:
        super().__init__(message, option=None, file=path)


class ResourceError(ConfigurationError):
    """A run whose memory or time, estimated before it starts, cannot fit the machine (the message gives the estimate)."""


class RunFailed(RuntimeError):
    """A run that started from valid input but could not finish (exit status 1, one line): what
    it finished is kept, and the message says where."""


class TrainingDiverged(RunFailed):
    """The training loss became non-finite; the last finite checkpoint is kept."""


class ExoPinWarning(UserWarning):
    """The root of exo_pin's warnings."""


class SingularityWarning(ExoPinWarning):
    """A motion passes near the hip gimbal singularity (hip flexion near +-90 deg)."""


class SampledStabilityWarning(ExoPinWarning):
    """A sampled (digital) PD loop that is unstable at the control rate on this leg."""
