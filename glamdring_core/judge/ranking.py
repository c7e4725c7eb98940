"""Ranking and selection (Algorithm 1 lines 18–19): feasible variants scored by the spec's objective plugin.

The core owns the ranking rule, so an objective plugin only supplies ``name``, ``direction`` and
``score(metrics)`` (:class:`glamdring_core.extend.contracts.Objective`): variants with an undefined score (``None``) are
dropped, the rest sorted best first in the objective's direction, ties kept in variant order.
"""

from __future__ import annotations

from collections.abc import Sequence

from glamdring_core.actuators.assignment import motor_cost
from glamdring_core.actuators.model import Actuator, Catalog
from glamdring_core.base.layout import JointLayout
from glamdring_core.evaluation.rollouts import VariantMetrics
from glamdring_core.extend import registry as plugins
from glamdring_core.extend.contracts import Objective, ObjectiveMetrics
from glamdring_core.judge.feasibility import Feasibility, payload_margin
from glamdring_core.robot.family import default_layout


def objective_metrics(m: VariantMetrics, verdict: Feasibility, catalog: Catalog, margin: float,
                      v_min: float, v_max: float) -> ObjectiveMetrics:
    """What an objective scores for one variant: its evaluation plus, with a full motor assignment, the payload
    margin (kg) and the motor cost (USD) of the assigned motors."""
    acts = assigned_actuators(verdict, catalog) if verdict.assignment.ok else None
    return metrics_with_actuators(m, acts, margin, v_min, v_max)


def assigned_actuators(verdict: Feasibility, catalog: Catalog) -> dict[str, Actuator]:
    """Joint type → the catalogue motor a (fully assigned) verdict chose."""
    return {j: catalog.get(n) for j, n in verdict.assignment.names().items()}


def metrics_with_actuators(m: VariantMetrics, actuators: dict[str, Actuator] | None, margin: float, v_min: float,
                           v_max: float, layout: JointLayout | None = None) -> ObjectiveMetrics:
    """What an objective scores for one evaluation; with ``actuators`` also their payload margin (kg) and motor cost
    (USD: each joint type's motor times how many joints of that type the robot's ``layout`` has; None: the default
    family's)."""
    pm = None if actuators is None else payload_margin(m, actuators, margin)
    cost = None if actuators is None else motor_cost(actuators, default_layout() if layout is None else layout)
    return ObjectiveMetrics(velocity=m.velocity, cot=m.cot, upright=m.upright, in_band=v_min <= m.velocity <= v_max,
                            payload_margin=pm, max_actuator_power=m.max_actuator_power, motor_cost=cost,
                            total_mass=m.total_mass)


def rank(objective: Objective, scored: Sequence[tuple[int, float | None]]) -> list[int]:
    """Item ids sorted best first by score in ``objective.direction``; undefined scores dropped; stable."""
    valid = [(item, s) for item, s in scored if s is not None]
    sign = -1.0 if objective.direction == "max" else 1.0
    return [item for item, _ in sorted(valid, key=lambda p: sign * p[1])]


def rank_feasible(objective_name: str, metrics: Sequence[VariantMetrics], verdicts: Sequence[Feasibility],
                  catalog: Catalog, margin: float, v_min: float, v_max: float) -> list[int]:
    """Indices of the feasible variants, best first by the registered objective ``objective_name``."""
    objective = plugins.registry("objective").get(objective_name)
    scored = [(i, objective.score(objective_metrics(m, v, catalog, margin, v_min, v_max)))
              for i, (m, v) in enumerate(zip(metrics, verdicts, strict=True)) if v.feasible]
    return rank(objective, scored)


def score_with_actuators(objective_name: str, m: VariantMetrics, actuators: dict[str, Actuator], margin: float,
                         v_min: float, v_max: float) -> float | None:
    """The objective's score of one evaluation of a design with its assigned motors (Refine's re-selection)."""
    objective = plugins.registry("objective").get(objective_name)
    return objective.score(metrics_with_actuators(m, actuators, margin, v_min, v_max))


def better_or_equal(objective_name: str, a: float | None, b: float | None) -> bool:
    """Whether score ``a`` is at least as good as ``b`` in the objective's direction (an undefined score loses)."""
    if a is None:
        return False
    if b is None:
        return True
    maximise = plugins.registry("objective").get(objective_name).direction == "max"
    return a >= b if maximise else a <= b
