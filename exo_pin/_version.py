"""The installed package's version (ground floor: no import of the rest of the package)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("exo_pin")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
