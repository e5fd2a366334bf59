"""A package face that loads nothing until a name is used (module ``__getattr__``, PEP 562).

Every package of exo_pin offers the public names of its modules at its top (``exo_pin.leg.Robot``,
``exo_pin.sim.simulator``) without importing them all: ``import exo_pin.networks`` must not load
Pinocchio because ``exo_pin.leg`` holds Pinocchio's wrappers beside the friction kernels it uses.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping, Sequence

__all__ = ["lazy_face"]


def lazy_face(package: str, names: Mapping[str, str], modules: Sequence[str] = (),
              namespace: dict | None = None) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of a package that imports a name's module on first use.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    names : mapping of str to str
        Each public name and the module (relative to ``package``) that defines it.
    modules : sequence of str, optional
        Submodules offered as attributes too; an entry ``"alias=path"`` offers ``path`` under ``alias``.
    namespace : dict, optional
        The package's ``globals()``: a name, once loaded, is cached there as a plain attribute.

    Returns
    -------
    (getattr, dir) : tuple of callables
        To assign to the package's ``__getattr__`` and ``__dir__``.

    Examples
    --------
    >>> import exo_pin.leg
    >>> exo_pin.leg.Subject.__module__
    'exo_pin.leg.subject'
    """
    aliases = dict(m.split("=", 1) if "=" in m else (m, m) for m in modules)

    def __getattr__(name: str):
        if name in names:
            value = getattr(importlib.import_module(f".{names[name]}", package), name)
        elif name in aliases:
            value = importlib.import_module(f".{aliases[name]}", package)
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        if namespace is not None:
            namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted({*(namespace or {}), *names, *aliases})

    return __getattr__, __dir__
