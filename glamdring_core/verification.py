"""Verify the chosen design beyond its one deterministic rollout: its simulated payload margin and its randomised
evaluation (synthesis' last stage before the bundle; ``glamdring evaluate`` and ``crosscheck`` do the same on a
bundle).

The stage reruns nothing it already has: ``verification.json`` in the run directory records both results with the
design they belong to (variant, motors, policy source), and a rerun of the same design reads them back.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import attrs

VERIFICATION_FILE = "verification.json"


def _key(chosen: Any) -> dict[str, Any]:
    return {"variant": int(chosen.variant), "policy_source": str(chosen.policy_source),
            "actuators": {j: a.name for j, a in chosen.actuators.items()}}


def design_thermal(metrics: Any, actuators: Any, robot: Any) -> list[dict[str, Any]] | None:
    """:func:`glamdring_core.thermal.thermal_margins` of an evaluation for continuous duty (None when the
    evaluation logged no mean squared torques)."""
    from glamdring_core.backend import robots_layout
    from glamdring_core.thermal import thermal_margins

    if metrics.joint_stats is None:
        return None
    layout = robots_layout([robot])
    joint_of = [layout.leg_joints[i % layout.joints_per_leg] for i in range(layout.n_joints)]
    return thermal_margins(metrics.joint_stats["tau_sq"], actuators, joint_of)


def verify_design(ctx: Any, chosen: Any, episodes: int, say: Any = None) -> dict[str, Any]:
    """``payload_margin_sim`` (kg, with its search) and, when ``episodes`` > 0, the ``robustness`` report of the
    chosen design (its robot with the assigned motors and the policy that drives it), cached in
    ``verification.json``."""
    from glamdring_core.group_job import job_evaluation_options
    from glamdring_core.payload_sim import design_margin
    from glamdring_core.policy_io import load_policy
    from glamdring_core.robustness import randomized_evaluation
    from glamdring_core.rundir import read_json, write_json

    path = Path(ctx.out) / VERIFICATION_FILE
    key = {**_key(chosen), "episodes": int(episodes)}
    if path.exists():
        cached = read_json(path)
        if cached.get("design") == key:
            return cached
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
    write_json(path, report)
    return report
