"""Verify the chosen design beyond its one deterministic rollout: its simulated payload margin and its randomised
evaluation (synthesis' last stage before the bundle; ``glamdring evaluate`` and ``crosscheck`` do the same on a
bundle).

The stage reruns nothing it already has: ``verification.json`` in the run directory records both results of every
design verified, with the design they belong to (variant, motors, policy source), and a rerun reads them back.

With ``[task] robustness`` set, :class:`RobustnessGate` makes the randomised evaluation a feasibility check: a
refined design is accepted only when that fraction of its episodes meets the spec, and the pipeline moves on to the
next candidate otherwise.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import attrs

from glamdring_core.actuators.thermal import thermal_margins
from glamdring_core.base.atomic_io import read_json, write_json
from glamdring_core.sim.backend import robots_layout
from glamdring_core.training.group_job import job_evaluation_options
from glamdring_core.training.policy_files import load_policy
from glamdring_core.verify.payload_sim import design_margin
from glamdring_core.verify.robustness import randomized_evaluation

VERIFICATION_FILE = "verification.json"


def _key(chosen: Any) -> dict[str, Any]:
    return {"variant": int(chosen.variant), "policy_source": str(chosen.policy_source),
            "actuators": {j: a.name for j, a in chosen.actuators.items()}}


def design_thermal(metrics: Any, actuators: Any, robot: Any) -> list[dict[str, Any]] | None:
    """:func:`glamdring_core.actuators.thermal.thermal_margins` of an evaluation for continuous duty (None when the
    evaluation logged no mean squared torques)."""

    if metrics.joint_stats is None:
        return None
    layout = robots_layout([robot])
    joint_of = [layout.leg_joints[i % layout.joints_per_leg] for i in range(layout.n_joints)]
    return thermal_margins(metrics.joint_stats["tau_sq"], actuators, joint_of)


def verify_design(ctx: Any, chosen: Any, episodes: int, say: Any = None) -> dict[str, Any]:
    """``payload_margin_sim`` (kg, with its search) and, when ``episodes`` > 0, the ``robustness`` report of the
    chosen design (its robot with the assigned motors and the policy that drives it), cached in
    ``verification.json``."""

    path = Path(ctx.out) / VERIFICATION_FILE
    key = {**_key(chosen), "episodes": int(episodes)}
    done: list[dict[str, Any]] = []
    if path.exists():
        cached = read_json(path)
        done = [d for d in cached.get("designs", [cached] if "design" in cached else []) if isinstance(d, dict)]
        for d in done:
            if d.get("design") == key:
                return d
    if say is not None:
        say(f"verify: simulated payload margin and {episodes} randomised episodes of variant {chosen.variant}")
    job = chosen.job
    robot = job.robots[0]
    policy, _ = load_policy(chosen.policy_dir)
    options = job_evaluation_options(job)
    margin = design_margin(robot, lambda extra: attrs.evolve(robot, payload_mass=robot.payload_mass + extra), policy,
                           job.band, options, ctx.margin)
    report: dict[str, Any] = {"design": key, "payload_margin_sim": margin.margin,
                              "payload_margin_search": margin.to_dict(), "robustness": None,
                              "thermal": design_thermal(chosen.metrics, chosen.actuators, robot)}
    if episodes > 0:
        report["robustness"] = randomized_evaluation(robot, policy, job.band, options, ctx.margin, episodes,
                                                     seed=ctx.spec.search.seed)
    write_json(path, {"designs": [*done, report]})
    return report


@attrs.define
class RobustnessGate:
    """Robust feasibility (``[task] robustness``): :meth:`accepts` a refined, nominally feasible design when at
    least ``required`` of its ``episodes`` randomised episodes meet the spec (always, when ``required`` is None or
    0); ``checked`` records every verdict for ``result.json``."""

    ctx: Any
    required: float | None
    episodes: int
    say: Any = None
    checked: list[dict[str, Any]] = attrs.field(factory=list)

    @property
    def active(self) -> bool:
        return bool(self.required)

    def accepts(self, rf: Any) -> bool:
        if not self.active or not rf.feasible:
            return bool(rf.feasible)
        report = verify_design(self.ctx, rf, self.episodes, self.say)
        rate = float(report["robustness"]["success_rate"])
        ok = rate >= float(self.required or 0.0)
        self.checked.append({"variant": int(rf.variant), "success_rate": rate, "episodes": int(self.episodes),
                             "passed": ok})
        if self.say is not None:
            self.say(f"robustness: variant {rf.variant} meets the spec in {rate:.0%} of {self.episodes} randomised "
                     f"episodes ({'≥' if ok else '<'} the required {self.required:.0%})")
        return ok

    def record(self) -> dict[str, Any] | None:
        """``result.json`` ``robustness_gate``: the required fraction, the episodes and every design checked."""
        if not self.active:
            return None
        return {"required": float(self.required or 0.0), "episodes": int(self.episodes), "checked": list(self.checked)}

    def reasons(self) -> list[str]:
        """Why no design was accepted, one line per rejected design."""
        return [f"variant {c['variant']} is feasible on the nominal rollout but meets the spec in only "
                f"{c['success_rate']:.0%} of {c['episodes']} randomised episodes (task.robustness = "
                f"{self.required})" for c in self.checked if not c["passed"]]
