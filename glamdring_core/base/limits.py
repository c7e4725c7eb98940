"""The one table of numeric ranges for command-line options and API arguments (docs/reliability.md § numeric
options lists it).

Every numeric CLI option is a :class:`glamdring_core.cli.options.Bounded` of one entry of :data:`CLI`, and the API
entry points check their arguments against :data:`API` with :func:`check_api`: a value must be a finite number (an
integer where the range says so) inside its range, else :class:`~glamdring_core.base.errors.ArgumentError` with one line
naming the option or argument, the value and what is allowed. Upper ends of durations bound how long one command can
run (no typo runs for hours); lower ends keep enough samples for the figures a command reports.
"""

from __future__ import annotations

import math
from typing import Any

import attrs
import numpy as np

from glamdring_core.base.errors import ArgumentError


@attrs.frozen
class Range:
    """A closed (or half-open) range ``[lo, hi]`` of a number (``integer``: whole numbers only) in ``unit``."""

    lo: float
    hi: float
    unit: str = ""
    integer: bool = False
    lo_open: bool = False
    hi_open: bool = False

    def describe(self) -> str:
        """E.g. ``a number in (0, 600] s`` or ``an integer in [1, 1024]``."""
        kind = "an integer" if self.integer else "a number"
        lo = f"{int(self.lo)}" if self.integer else f"{self.lo:g}"
        hi = f"{int(self.hi)}" if self.integer else f"{self.hi:g}"
        unit = f" {self.unit}" if self.unit else ""
        return f"{kind} in {'(' if self.lo_open else '['}{lo}, {hi}{')' if self.hi_open else ']'}{unit}"

    def check(self, value: Any, name: str) -> float | int:
        """``value`` as a float (int for integer ranges) inside the range, else :class:`ArgumentError` naming
        ``name``. Booleans, strings and NaN/±inf are refused, never coerced."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            try:  # numpy scalars

                if isinstance(value, np.generic) and not isinstance(value, np.bool_):
                    value = value.item()
                else:
                    raise TypeError
            except TypeError:
                raise ArgumentError(name, value, self.describe(), "not a number") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise ArgumentError(name, value, self.describe(), "not a finite number")
        if self.integer:
            if isinstance(value, float):
                if not value.is_integer():
                    raise ArgumentError(name, value, self.describe(), "not an integer")
                value = int(value)
        inside = ((self.lo < value if self.lo_open else self.lo <= value)
                  and (value < self.hi if self.hi_open else value <= self.hi))
        if not inside:
            raise ArgumentError(name, value, self.describe(), "out of range")
        return int(value) if self.integer else float(value)


_SEED = Range(0, 2**32 - 1, integer=True)
_WORKERS = Range(1, 256, integer=True)
_LINK = Range(0.02, 2.0, "m")

#: Numeric CLI options: ``"command --option"`` → its range (``cli/options.py`` builds each option's type from it).
CLI: dict[str, Range] = {
    "run --seed": _SEED,
    "run --workers": _WORKERS,
    "run --ray-cpus-per-task": Range(0, 1024, "CPUs", lo_open=True),
    "run --ray-retries": Range(0, 100, integer=True),
    "run --k": Range(1, 1024, integer=True),
    "train --group": Range(0, 1023, integer=True),
    "train --seed": _SEED,
    "evaluate --payload": Range(0, 200, "kg"),
    "evaluate --seconds": Range(0.5, 600, "s"),
    "evaluate --episodes": Range(1, 1024, integer=True),
    "evaluate --seed": Range(0, 2**31 - 1, integer=True),
    "render --seconds": Range(0.5, 120, "s"),
    "model --upper": _LINK,
    "model --lower": _LINK,
    "crosscheck --upper": _LINK,
    "crosscheck --lower": _LINK,
    "crosscheck --seconds": Range(0.5, 60, "s"),
    "cpg trace --omega": Range(1, 15, "rad/s"),
    "cpg trace --mu": Range(0.1, 4),
    "cpg trace --seconds": Range(0.1, 600, "s"),
    "cpg trace --upper": _LINK,
    "cpg trace --lower": _LINK,
    "cpg trace --every": Range(1, 100_000, integer=True),
    "cpg trace --seed": _SEED,
    "catalog assign --margin": Range(0, 1, hi_open=True),
    "sample --k": Range(1, 1024, integer=True),
    "sample --seed": _SEED,
    "pretrain --steps": Range(1, 10**9, "env-steps", integer=True),
    "pretrain --seed": _SEED,
    "pretrain --workers": _WORKERS,
    "pretrain --coverage-grid": Range(0, 64, integer=True),
    "map --grid": Range(2, 64, integer=True),
    "map --workers": _WORKERS,
    "experiment --seeds": Range(1, 1000, integer=True),
    "experiment --k": Range(1, 1024, integer=True),
    "experiment --workers": _WORKERS,
}

#: API arguments: ``"function argument"`` → its range (checked by :func:`check_api`).
API: dict[str, Range] = {
    "rollout seconds": Range(0, 600, "s", lo_open=True),
    "rollout settle_seconds": Range(0, 60, "s"),
    "rollout record_every": Range(1, 100_000, integer=True),
    "evaluate payload": Range(0, 200, "kg"),
    "evaluate seconds": Range(0.5, 600, "s"),
    "render seconds": Range(0.5, 120, "s"),
    "crosscheck seconds": Range(0.5, 60, "s"),
    "model upper": _LINK,
    "model lower": _LINK,
    "sample k": Range(1, 1024, integer=True),
    "sample seed": _SEED,
    "CPGQuadruped l_upper": _LINK,
    "CPGQuadruped l_lower": _LINK,
    "CPGQuadruped payload": Range(0, 200, "kg"),
    "CPGQuadruped v_min": Range(0, 10, "m/s"),
    "CPGQuadruped v_max": Range(0, 10, "m/s", lo_open=True),
    "CPGQuadruped p_max": Range(0, 10_000, "W", lo_open=True),
    "CPGQuadruped episode_s": Range(0, 600, "s", lo_open=True),
}


def check_api(function: str, argument: str, value: Any) -> Any:
    """``value`` of ``function``'s ``argument`` checked against :data:`API` (:class:`ArgumentError` otherwise)."""
    return API[f"{function} {argument}"].check(value, f"{function}({argument}=…)")


#: Largest policy MLP a spec (or a bundle's policy.json) may ask for: layers per network and units per layer. Four
#: layers of 1024 are ≈ 3M weights per network (built in < 1 s); the presets use two layers of 128.
MAX_LAYERS = 4
MAX_LAYER_SIZE = 1024
