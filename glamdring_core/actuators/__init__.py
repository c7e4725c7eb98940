"""Motors: the actuator model, catalogue files, motor cover and assignment, thermal rating; this package re-exports
the names of the first three.

* :mod:`glamdring_core.actuators.model` — :class:`Actuator` (torque–speed envelope, power draw) and :class:`Catalog`;
* :mod:`glamdring_core.actuators.catalog` — catalogue TOML reading and validation, lookup by registered name;
* :mod:`glamdring_core.actuators.assignment` — :func:`covers` and the cheapest-cover :func:`assign` of Algorithm 1.

Everything is re-exported here, so ``from glamdring_core.actuators import load_catalog`` keeps working; code inside
glamdring imports from the module that owns the name. Units and derivations: ``docs/actuators.md``.
"""

from __future__ import annotations

from glamdring_core.actuators.assignment import (
    Assignment,
    as_points,
    assign,
    coverage_ratio,
    covers,
    demand_ratios,
    torque_headroom,
)
from glamdring_core.actuators.catalog import (
    NO_LOAD_CHECK_EXCEPTIONS,
    NO_LOAD_CHECK_TOLERANCE,
    catalog_from_dict,
    list_catalogs,
    load_catalog,
    load_catalog_file,
    no_load_check,
)
from glamdring_core.actuators.model import (
    DEFAULT_MARGIN,
    FAMILIES,
    KT_SIDES,
    RESISTANCE_CONVENTIONS,
    Actuator,
    Catalog,
)

__all__ = [
    "DEFAULT_MARGIN", "FAMILIES", "KT_SIDES", "NO_LOAD_CHECK_EXCEPTIONS", "NO_LOAD_CHECK_TOLERANCE",
    "RESISTANCE_CONVENTIONS", "Actuator", "Assignment", "Catalog", "as_points", "assign", "catalog_from_dict",
    "coverage_ratio", "covers", "demand_ratios", "list_catalogs", "load_catalog", "load_catalog_file",
    "no_load_check", "torque_headroom",
]
