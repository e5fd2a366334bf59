"""The one exception root for bad input.

Ground floor (imports nothing from the package). Every validation in exo_pin raises
:class:`ExoPinError` (or a subclass: :class:`~exo_pin.trajectory.TrajectoryFileError`,
:class:`~exo_pin.network.CheckpointError`) with a message that names the option, file, row or
key at fault. It is a ``ValueError``, so code that catches ``ValueError`` keeps working. The
command line turns it into one line on stderr and exit status 2; any other exception is a bug
of ours (or of a library) and shows its traceback (exit status 1).
"""

from __future__ import annotations

__all__ = ["ExoPinError"]


class ExoPinError(ValueError):
    """Bad input to exo_pin: the message names what is wrong and where."""
