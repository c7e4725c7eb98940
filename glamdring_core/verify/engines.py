"""One verdict across engines: a refined design is chosen only when its gait also holds in the second engine.

The design search and the paper's pipeline both judge candidates in one engine (the run's backend). A gait that
exists only in that engine's contact model is a bet on it, so before a refined, feasible design is chosen
:class:`EngineGate` rolls the same policy out on the same robot in every other engine of ``[task] engines``
(same settings, seed and motors) and accepts the design when each of them finds it feasible with the assigned motors
and its velocity within :data:`VELOCITY_TOLERANCE` of the run's engine. A design that falls or leaves the band there
is not chosen while another finalist passes every engine; when none does, the best design of the run's engine is
shipped and ``result.json`` ``engines`` says which engine disagrees (``agree`` false).

Every check is cached in ``engines.json`` in the run directory (design → verdict), so a rerun repeats none.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import attrs

from glamdring_core.base.atomic_io import read_json, write_json
from glamdring_core.evaluation.rollouts import evaluate_variants
from glamdring_core.judge.feasibility import check_with_actuators
from glamdring_core.training.group_job import job_evaluation_options
from glamdring_core.training.policy_files import load_policy

ENGINES_FILE = "engines.json"
VELOCITY_TOLERANCE = 0.15
"""|v_other − v_run| / v_run within which two engines agree on a walking design: the crosscheck's velocity
tolerance (soft against hard contacts move the stance and the foot slip by up to this much on designs both
engines walk)."""


def _key(rf: Any) -> dict[str, Any]:
    return {"variant": int(rf.variant), "policy_source": str(rf.policy_source),
            "actuators": {j: a.name for j, a in rf.actuators.items()}}


def _summary(m: Any, feasible: bool, reasons: list[Any] | None = None) -> dict[str, Any]:
    out = {"velocity": float(m.velocity), "cot": None if m.cot is None or not math.isfinite(m.cot) else float(m.cot),
           "max_actuator_power": float(m.max_actuator_power), "upright": bool(m.upright),
           "first_fall_time": m.first_fall_time, "feasible": bool(feasible)}
    if reasons is not None:
        out["reasons"] = [r.message for r in reasons]
    return out


def velocity_gap(reference: float, other: float) -> float:
    """|other − reference| / |reference| (inf when the reference stands still and the other does not)."""
    if reference == 0:
        return 0.0 if other == 0 else math.inf
    return abs(other - reference) / abs(reference)


@attrs.define
class EngineGate:
    """:meth:`accepts` a refined, feasible design when every engine of ``engines`` other than the run's ``backend``
    finds it feasible with its assigned motors and within :data:`VELOCITY_TOLERANCE` of the run's velocity;
    ``checked`` keeps every verdict (for ``result.json`` ``engines``)."""

    ctx: Any
    engines: tuple[str, ...]
    say: Any = None
    checked: list[dict[str, Any]] = attrs.field(factory=list)

    @property
    def others(self) -> tuple[str, ...]:
        """The engines a design is checked in besides the run's own."""
        return tuple(e for e in self.engines if e != self.ctx.backend)

    @property
    def active(self) -> bool:
        return bool(self.others)

    def _cached(self) -> list[dict[str, Any]]:
        path = Path(self.ctx.out) / ENGINES_FILE
        if not path.exists():
            return []
        return [d for d in read_json(path).get("designs", []) if isinstance(d, dict)]

    def check(self, rf: Any) -> dict[str, Any]:
        """The engines' verdict on one refined design (cached in ``engines.json``)."""
        key = {**_key(rf), "engines": list(self.others)}
        done = self._cached()
        for d in done:
            if d.get("design") == key:
                return d
        t = self.ctx.spec.task
        policy, _ = load_policy(rf.policy_dir)
        robot = rf.job.robots[0]
        options = job_evaluation_options(rf.job)
        record: dict[str, Any] = {"design": key, self.ctx.backend: _summary(rf.metrics, rf.feasible)}
        passed = bool(rf.feasible)
        for engine in self.others:
            m = evaluate_variants([robot], policy, rf.job.band, **{**options, "backend": engine})[0]
            ok, reasons = check_with_actuators(m, rf.actuators, t.v_min, t.v_max, t.p_max, self.ctx.margin)
            gap = velocity_gap(float(rf.metrics.velocity), float(m.velocity))
            record[engine] = {**_summary(m, ok, reasons), "velocity_gap": gap}
            passed = passed and bool(ok) and gap <= VELOCITY_TOLERANCE
        record["passed"] = passed
        write_json(Path(self.ctx.out) / ENGINES_FILE, {"designs": [*done, record]})
        return record

    def accepts(self, rf: Any) -> bool:
        if not self.active or not rf.feasible:
            return bool(rf.feasible)
        record = self.check(rf)
        self.checked.append(record)
        if self.say is not None:
            parts = ", ".join(f"{e} v̄ = {record[e]['velocity']:.2f} m/s "
                              f"({'feasible' if record[e]['feasible'] else 'infeasible'}, "
                              f"{record[e]['velocity_gap']:.0%} from {self.ctx.backend})" for e in self.others)
            verdict = "holds" if record["passed"] else "does not hold"
            self.say(f"engines: variant {rf.variant} {verdict} in {parts}")
        return bool(record["passed"])

    def record(self, chosen: Any) -> dict[str, Any] | None:
        """``result.json`` ``engines``: the required engines, the chosen design's metrics in each (``velocity``,
        ``cot``, ``feasible``, …), ``agree`` (every engine feasible and within the velocity tolerance) and every
        design ``checked``; None when only the run's engine is required."""
        if not self.active:
            return None
        out: dict[str, Any] = {"required": list(self.engines), "velocity_tolerance": VELOCITY_TOLERANCE,
                               "checked": list(self.checked)}
        if chosen is not None:
            record = self.check(chosen)
            out.update({e: record[e] for e in (self.ctx.backend, *self.others)})
            out["agree"] = bool(record["passed"])
        return out


def choose(best_first: list[Any], gate: Any, engines: EngineGate | None) -> Any:
    """The first design of ``best_first`` that the robustness ``gate`` (None: none) and the ``engines`` accept,
    else the first the ``gate`` accepts (the run's engine alone; ``engines.record`` says so), else None."""
    fallback = None
    for rf in best_first:
        if not rf.feasible or (gate is not None and not gate.accepts(rf)):
            continue
        if engines is None or engines.accepts(rf):
            return rf
        fallback = fallback or rf
    return fallback
