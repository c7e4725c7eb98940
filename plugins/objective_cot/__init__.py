"""Built-in design objectives: ``speed``, ``cot`` and ``payload`` (the paper's three).

An objective (:class:`glamdring_core.extend.contracts.Objective`) has a ``name``, a ``direction`` (``"max"`` or ``"min"``)
and ``score(metrics)`` over a variant's :class:`glamdring_core.extend.contracts.ObjectiveMetrics` (``velocity`` m/s, ``cot``,
``upright``, ``in_band``, ``payload_margin`` kg, ``max_actuator_power`` W, ``motor_cost`` USD, ``total_mass`` kg).
``score`` returns ``None`` where the objective is undefined; such a variant is never selected by that objective. The
core ranks (:func:`glamdring_core.judge.ranking.rank`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import attrs

from glamdring_core.extend.hookspecs import hookimpl


@attrs.frozen
class Objective:
    """A named design objective: ``score(metrics)`` ranked in ``direction`` (``max`` or ``min``)."""

    name: str
    direction: str
    description: str
    key: str

    def score(self, metrics: Mapping[str, Any]) -> float | None:
        """The variant's score, or ``None`` when undefined (not upright, outside the band, missing, NaN)."""
        if self.name == "cot" and not (metrics.get("upright") and metrics.get("in_band")):
            return None  # the paper compares CoT only over upright, in-band variants
        value = metrics.get(self.key)
        if value is None or not math.isfinite(float(value)):
            return None
        return float(value)



SPEED = Objective("speed", "max", "maximise mean forward velocity v̄ (m/s)", "velocity")
COT = Objective("cot", "min", "minimise cost of transport P/(m_tot·g·v̄), over upright in-band variants", "cot")
PAYLOAD = Objective(
    "payload", "max",
    "maximise payload margin: extra payload (kg) the assigned actuators could carry before an operating point leaves "
    "its envelope (with margin)", "payload_margin",
)


@hookimpl
def glamdring_register_objectives(register):
    for objective in (SPEED, COT, PAYLOAD):
        register(objective.name, objective)
