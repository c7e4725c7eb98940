"""Deprecated import paths: an old module path kept as an alias of the module that now owns its names.

A shim module calls :func:`alias_module` (``glamdring_core/backend.py`` → :mod:`glamdring_core.sim.backend`); a
package that took an old module's name forwards that module's names with :func:`forward_names`. Both warn once per
import with a :class:`DeprecationWarning` naming the new path; the aliases go in the release after the move.
"""

from __future__ import annotations

import importlib
import sys
import warnings
from collections.abc import Callable
from typing import Any


def _warn(old: str, new: str) -> None:
    warnings.warn(f"{old} is deprecated: import from {new}", DeprecationWarning, stacklevel=4)


def alias_module(old: str, new: str) -> None:
    """Make the module ``old`` (being imported) the module ``new``: ``sys.modules[old] is sys.modules[new]``."""
    _warn(old, new)
    sys.modules[old] = importlib.import_module(new)


def forward_names(package: str, new: str) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package``: a name it lacks is looked up in ``new`` (with a warning)."""

    def __getattr__(name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        target = importlib.import_module(new)
        if not hasattr(target, name):
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        _warn(f"{package}.{name}", f"{new}.{name}")
        return getattr(target, name)

    return __getattr__
