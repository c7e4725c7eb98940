"""Example third-party plugin: the design objective ``"speed_per_cost"`` — v̄ per kUSD of motors, maximised.

Install with ``pip install -e examples/plugins/glamdring-speed-per-cost``, then
``glamdring run SPEC --objective speed_per_cost``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from glamdring_core.extend.hookspecs import hookimpl


class SpeedPerCost:
    """Forward speed per unit motor cost: ``velocity / (motor_cost / 1000)`` in (m/s)/kUSD.

    Undefined (None) for a variant that fell, has no complete motor assignment (no ``motor_cost``) or a
    non-positive cost.
    """

    name = "speed_per_cost"
    direction = "max"
    description = "maximise forward speed per kUSD of motors, (m/s)/kUSD"

    def score(self, metrics: Mapping[str, Any]) -> float | None:
        cost, velocity = metrics.get("motor_cost"), metrics.get("velocity")
        if not metrics.get("upright") or cost is None or velocity is None or not cost > 0:
            return None
        value = float(velocity) / (float(cost) / 1000.0)
        return value if math.isfinite(value) else None


@hookimpl
def glamdring_register_objectives(register):
    """Register ``"speed_per_cost"``."""
    register(SpeedPerCost.name, SpeedPerCost())
