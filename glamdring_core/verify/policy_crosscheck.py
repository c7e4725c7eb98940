"""Engines that agree: a result bundle's design evaluated in MuJoCo and PyBullet under the same conditions.

Each engine rolls out the bundle's ``policy.onnx`` on the design as ``glamdring evaluate`` does (same robot, motors,
gains, stance, settings) and judges it with the assigned motors (:func:`glamdring_core.judge.feasibility.
check_with_actuators`); each also searches its simulated payload margin (:mod:`glamdring_core.verify.payload_sim`). The
report puts velocity, CoT, power, both payload margins and the verdict side by side, with each quantity's gap
against :data:`BUNDLE_TOLERANCES`; docs/simulators.md explains the remaining differences with numbers.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from glamdring_core.bundle.load import design_robot, evaluation_options, load_result
from glamdring_core.env.reward import Band
from glamdring_core.evaluation.rollouts import evaluate_variants
from glamdring_core.judge.feasibility import check_with_actuators
from glamdring_core.judge.feasibility import payload_margin as quasi_static_margin
from glamdring_core.verify.bundle_evaluation import load_bundle_policy
from glamdring_core.verify.payload_sim import design_margin

ENGINES: tuple[str, str] = ("mujoco", "pybullet")
"""The two engines a crosscheck compares (the first is the reference the relative gaps divide by)."""
BUNDLE_TOLERANCES: dict[str, float] = {"velocity": 0.15, "cot": 0.20, "max_actuator_power": 0.30,
                                       "payload_margin_sim": 0.25}
"""Relative gaps |a − b| / |a| (a: MuJoCo) within which the engines agree on a walking design: velocity 15 % and
CoT 20 % (soft vs hard contacts move the stance and the foot slip), peak actuator power 30 %, and the issue's 25 %
on the simulated payload margin."""


def engine_report(directory: str | Path, backend: str, payload_margin: bool = True) -> dict[str, Any]:
    """One engine's evaluation of a bundle: the ``metrics`` of ``glamdring evaluate``, ``feasible`` and its
    ``reasons`` with the assigned motors, and (``payload_margin``) ``payload_margin_sim`` in kg with its search."""

    d = Path(directory)
    result = load_result(d)
    spec = result.spec
    t = spec["task"]
    robot = design_robot(result, None, str(d / "result.json"))
    policy, meta = load_bundle_policy(d)
    band, options = Band(t["v_min"], t["v_max"], t["p_max"]), evaluation_options(d, result, meta, backend)
    m = evaluate_variants([robot], policy, band, **options)[0]
    ok, reasons = check_with_actuators(m, robot.actuators, t["v_min"], t["v_max"], t["p_max"],
                                       spec["catalog"]["margin"])
    out: dict[str, Any] = {
        "velocity": m.velocity, "cot": m.cot, "cot_mechanical": m.cot_mechanical,
        "max_actuator_power": m.max_actuator_power, "total_power": m.total_power, "upright": m.upright,
        "first_fall_time": m.first_fall_time,
        "payload_margin": quasi_static_margin(m, robot.actuators, spec["catalog"]["margin"]),
        "feasible": bool(ok), "reasons": [r.to_dict() for r in reasons], "phases": list(m.phases)}
    if payload_margin:
        sim = design_margin(robot, lambda extra: design_robot(result, float(t["payload_mass"]) + extra,
                                                              str(d / "result.json")),
                            policy, band, options, spec["catalog"]["margin"])
        out["payload_margin_sim"] = sim.margin
        out["payload_margin_search"] = sim.to_dict()
    return out


def _gap(a: float | None, b: float | None) -> float | None:
    """|a − b| / |a|, or None when either is missing (a CoT of a design that does not move)."""
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)):
        return None
    if a == 0:
        return 0.0 if b == 0 else math.inf
    return abs(a - b) / abs(a)


def crosscheck_bundle(directory: str | Path, payload_margin: bool = True) -> dict[str, Any]:
    """Both engines' :func:`engine_report` of a bundle, the relative gap of each compared quantity, whether each
    gap is within :data:`BUNDLE_TOLERANCES`, and ``verdicts_agree`` (both feasible or both not)."""
    reports = {e: engine_report(directory, e, payload_margin) for e in ENGINES}
    a, b = (reports[e] for e in ENGINES)
    gaps = {k: _gap(a.get(k), b.get(k)) for k in BUNDLE_TOLERANCES if k in a}
    within = {k: g is not None and g <= BUNDLE_TOLERANCES[k] for k, g in gaps.items()}
    return {**reports, "gaps": gaps, "within_tolerance": within, "tolerances": dict(BUNDLE_TOLERANCES),
            "verdicts_agree": a["feasible"] == b["feasible"], "directory": str(directory)}
