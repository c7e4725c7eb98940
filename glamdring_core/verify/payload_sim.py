"""The simulated payload margin: how much extra payload (kg) a design carries before it stops meeting its spec.

:func:`glamdring_core.judge.feasibility.payload_margin` extrapolates from the single largest logged torque (joint torques
scale with the carried mass at the same gait), so one contact spike decides it and two engines that spike
differently disagree several-fold. Here the design is *simulated* with more payload instead: the robot is rebuilt
with the extra mass at the trunk centre, keeping its policy, PD gains, stance and assigned motors, and rolled out as
its evaluation was; it "meets the spec" when it stays upright, inside the velocity band, under P_max on every
actuator and inside every assigned motor's envelope with the spec's margin
(:func:`glamdring_core.judge.feasibility.check_with_actuators`).

The search is a batched bisection: each round evaluates :data:`POINTS_PER_ROUND` payloads in one vectorised
rollout, spread evenly over the current bracket, and keeps the bracket between the largest payload that meets the
spec below the first one that does not. The margin is the lower end of the final bracket (never an overestimate on
the grid it tested); a design that meets the spec at the upper bound is reported there, marked ``censored``.
A design whose gait fails at some payload but walks again at a heavier one is judged by its first failure.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from glamdring_core.bundle.load import design_robot, evaluation_options, load_result
from glamdring_core.env.reward import Band
from glamdring_core.evaluation.rollouts import evaluate_variants
from glamdring_core.judge.feasibility import check_with_actuators
from glamdring_core.verify.bundle_evaluation import load_bundle_policy

POINTS_PER_ROUND = 8
"""Payloads per batched rollout: one round narrows the bracket ninefold, so two rounds resolve 1/81 of it."""
TOLERANCE_KG = 0.25
"""Bracket width (kg) at which the search stops: a quarter kilogram is below what a payload spec distinguishes."""
UPPER_FRACTION = 1.0
"""Upper end of the search as a fraction of the design's total mass (1.0: up to doubling it)."""

Meets = Callable[[Sequence[float]], list[tuple[bool, list[str]]]]
"""``meets(extra_payloads)`` → per extra payload (kg) whether the design meets its spec and the failed checks."""


@attrs.frozen
class SimulatedMargin:
    """Result of the search: ``margin`` (kg, the largest extra payload found to meet the spec), ``failing`` (kg,
    the smallest found not to; None when the upper bound still meets it), the checks that failed there, the
    search's ``upper`` bound (kg), whether the margin is ``censored`` at it, and how many rollouts it took."""

    margin: float
    failing: float | None
    failed_checks: tuple[str, ...]
    upper: float
    censored: bool
    evaluations: int

    def to_dict(self) -> dict[str, Any]:
        return {"margin": self.margin, "failing": self.failing, "failed_checks": list(self.failed_checks),
                "upper": self.upper, "censored": self.censored, "evaluations": self.evaluations}


def bisect_margin(meets: Meets, upper: float, tolerance: float = TOLERANCE_KG,
                  points: int = POINTS_PER_ROUND) -> SimulatedMargin:
    """The batched bisection over extra payload in [0, ``upper``] kg (module docstring)."""
    if not upper > 0 or not tolerance > 0 or points < 2:
        raise ValueError(f"bisect_margin needs upper > 0, tolerance > 0 and points ≥ 2, got {upper}, {tolerance}, "
                         f"{points}")
    lo, hi, n = 0.0, float(upper), 0
    failed: tuple[str, ...] = ()
    grid = list(np.linspace(0.0, hi, points))
    while True:
        verdicts = meets(grid)
        n += len(grid)
        first_fail = next((i for i, (ok, _) in enumerate(verdicts) if not ok), None)
        if first_fail is None:
            lo = grid[-1]
            if hi == upper and lo == upper:
                return SimulatedMargin(float(upper), None, (), float(upper), True, n)
        else:
            hi, failed = grid[first_fail], tuple(verdicts[first_fail][1])
            lo = grid[first_fail - 1] if first_fail > 0 else lo
            if first_fail == 0 and lo == 0.0 and grid[0] == 0.0:
                return SimulatedMargin(0.0, 0.0, failed, float(upper), False, n)
        if hi - lo <= tolerance:
            return SimulatedMargin(float(lo), float(hi), failed, float(upper), False, n)
        grid = list(np.linspace(lo, hi, points + 2)[1:-1])


def design_margin(robot: Any, rebuild: Callable[[float], Any], policy: Any, band: Any, options: Mapping[str, Any],
                  margin: float, tolerance: float = TOLERANCE_KG) -> SimulatedMargin:
    """The simulated payload margin of ``robot`` driven by ``policy``: ``rebuild(extra)`` is the robot with ``extra``
    kg more payload (its motors, gains and stance kept), evaluated with the
    :func:`~glamdring_core.evaluation.rollouts.evaluate_variants` ``options`` and judged against ``band`` with its assigned
    motors and the envelope ``margin``."""

    def meets(extra: Sequence[float]) -> list[tuple[bool, list[str]]]:
        robots = [rebuild(float(e)) for e in extra]
        out = []
        for r, m in zip(robots, evaluate_variants(robots, policy, band, **options), strict=True):
            ok, reasons = check_with_actuators(m, r.actuators, band.v_min, band.v_max, band.p_max, margin)
            out.append((ok, sorted({x.check for x in reasons})))
        return out

    return bisect_margin(meets, UPPER_FRACTION * robot.total_mass, tolerance)


def bundle_payload_margin(directory: str | Path, backend: str = "mujoco", policy_format: str = "onnx",
                          tolerance: float = TOLERANCE_KG) -> SimulatedMargin:
    """The simulated payload margin of a result bundle's design in ``backend``, evaluated as ``glamdring
    evaluate`` does (the bundle's policy, settings, assigned motors and spec)."""

    d = Path(directory)
    result = load_result(d)
    t = result.spec["task"]
    policy, meta = load_bundle_policy(d, policy_format)
    return design_margin(design_robot(result, None, str(d / "result.json")),
                         lambda extra: design_robot(result, float(t["payload_mass"]) + extra, str(d / "result.json")),
                         policy, Band(t["v_min"], t["v_max"], t["p_max"]), evaluation_options(d, result, meta, backend),
                         result.spec["catalog"]["margin"], tolerance)
