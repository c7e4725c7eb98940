"""Deprecated import paths: an old module path kept as an alias of the module that now owns its names.

A shim module calls :func:`alias_module` (``glamdring_core/backend.py`` → :mod:`glamdring_core.sim.backend`) when
every name moved to one module, or forwards its names with :func:`forward_names` when they went to several (as
does a package that took an old module's name). Both warn once per
import with a :class:`DeprecationWarning` naming the new path; the aliases go in the release after the move.
"""

from __future__ import annotations

import importlib
import importlib.util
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


def _is_submodule(module: str, name: str) -> bool:
    try:
        return importlib.util.find_spec(f"{module}.{name}") is not None
    except (ImportError, ValueError):  # ``module`` is not a package
        return False


def forward_names(module: str, *targets: str) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``module``: a name it lacks is looked up in ``targets``, in order (with a
    warning naming where it lives now)."""

    def __getattr__(name: str) -> Any:
        if name.startswith("__") or _is_submodule(module, name):  # a package's own submodule is imported, not forwarded
            raise AttributeError(name)
        for new in targets:
            target = importlib.import_module(new)
            if hasattr(target, name):
                _warn(f"{module}.{name}", f"{new}.{name}")
                return getattr(target, name)
        raise AttributeError(f"module {module!r} has no attribute {name!r}")

    return __getattr__
