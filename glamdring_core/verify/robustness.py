"""Randomised evaluation: does the design still walk when the world is a little different?

One deterministic rollout on flat ground with exact masses decides the synthesis' verdict. Here the same design and
policy are rolled out in M episodes, each drawing every quantity of :class:`RandomizationRanges` independently and
uniformly: ground friction, trunk mass, payload mass, motor strength, PD gains, one control step of action latency,
observation noise and pushes. An episode *succeeds* when the design meets every check of its spec in it (upright,
inside the velocity band, under P_max, inside every assigned motor's envelope with the margin:
:func:`glamdring_core.judge.feasibility.check_with_actuators`). The report gives the success rate, velocity p10 and median,
power p90, median CoT and the falls, with the ranges used.

The engines set friction per world, so episodes are rolled out in :data:`BATCHES` batches that share one friction
draw; every other quantity is drawn per episode. Trunk centre-of-mass shifts and payload placement are not
randomised yet (the robot descriptions put the payload at the trunk centre).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from glamdring_core.bundle.load import design_robot, evaluation_options, load_result
from glamdring_core.env.disturbance import Disturbance, RandomizationRanges
from glamdring_core.env.observation import EnvConfig, make_controller, observation_layout
from glamdring_core.env.reward import Band
from glamdring_core.evaluation.rollouts import evaluate_variants
from glamdring_core.judge.feasibility import check_with_actuators
from glamdring_core.verify.bundle_evaluation import load_bundle_policy

__all__ = ["BATCHES", "Disturbance", "RandomizationRanges", "bundle_robustness", "episode_robot",
           "randomized_evaluation"]

BATCHES = 4
"""Rollouts the episodes are split over (each one friction draw, its episodes batched in one vectorised env)."""

def _scaled_actuator(act: Any, s: float) -> Any:
    """``act`` with peak and current-limited torque scaled by ``s`` (the rated torque kept below the peak)."""
    return attrs.evolve(act, peak_torque=act.peak_torque * s, i_max=act.i_max * s,
                        rated_torque=min(act.rated_torque, act.peak_torque * s))


def episode_robot(robot: Any, draw: Mapping[str, float]) -> Any:
    """The design's robot with one episode's trunk mass, payload, motor strength and PD gains."""
    acts = {j: _scaled_actuator(a, draw["motor_strength"]) for j, a in robot.actuators.items()}
    g = draw["pd_gain_scale"]
    return attrs.evolve(robot, body_mass=robot.body_mass * draw["trunk_mass_scale"],
                        payload_mass=robot.payload_mass * draw["payload_scale"], actuators=acts,
                        kp={j: v * g for j, v in robot.kp.items()}, kd={j: v * g for j, v in robot.kd.items()})


def _draws(ranges: RandomizationRanges, episodes: int, rng: np.random.Generator) -> list[dict[str, float]]:
    keys = ("trunk_mass_scale", "payload_scale", "motor_strength", "pd_gain_scale")
    lo, hi = ranges.latency_steps
    return [{**{k: float(rng.uniform(*getattr(ranges, k))) for k in keys},
             "latency_steps": int(rng.integers(lo, hi, endpoint=True))} for _ in range(episodes)]


def randomized_evaluation(robot: Any, policy: Any, band: Any, options: Mapping[str, Any], margin: float,
                          episodes: int = 16, seed: int = 0,
                          ranges: RandomizationRanges | None = None) -> dict[str, Any]:
    """``episodes`` randomised rollouts of ``policy`` on ``robot`` (module docstring) with the evaluation
    ``options`` of :func:`~glamdring_core.evaluation.rollouts.evaluate_variants`; returns the report: ``success_rate``,
    ``velocity_p10``, ``velocity_median``, ``power_p90`` (W, peak actuator), ``cot_median``, ``falls``,
    ``episodes``, ``seed``, the ``ranges`` and one row per episode."""

    ranges = ranges or RandomizationRanges()
    rng = np.random.default_rng([int(seed), 0x5EED])
    draws = _draws(ranges, episodes, rng)
    rows: list[dict[str, Any]] = []
    batches = [list(range(episodes))[b::BATCHES] for b in range(min(BATCHES, episodes))]
    control_dt = float(options.get("control_dt", 0.01))
    settle_steps = int(round(float(options.get("settle_seconds", 1.0)) / control_dt))
    for b, members in enumerate(batches):
        friction = float(rng.uniform(*ranges.friction))
        robots = [episode_robot(robot, draws[i]) for i in members]
        probe = _obs_layout(robots, options)
        dist = Disturbance(ranges, np.array([draws[i]["latency_steps"] for i in members]), probe, control_dt,
                           settle_steps, np.random.default_rng([int(seed), 0x5EED, b]))
        metrics = evaluate_variants(robots, policy, band, **{**options, "seed": int(seed) * 100 + b},
                                    friction=friction, disturbance=dist)
        for k, (i, r, m) in enumerate(zip(members, robots, metrics, strict=True)):
            ok, reasons = check_with_actuators(m, r.actuators, band.v_min, band.v_max, band.p_max, margin)
            rows.append({"episode": i, "friction": friction, **draws[i], "pushes": int(dist.pushes[k]),
                         "velocity": m.velocity, "cot": m.cot, "max_actuator_power": m.max_actuator_power,
                         "upright": m.upright, "first_fall_time": m.first_fall_time, "success": bool(ok),
                         "reasons": sorted({x.check for x in reasons})})
    rows.sort(key=lambda r: r["episode"])
    v = np.array([r["velocity"] for r in rows])
    p = np.array([r["max_actuator_power"] for r in rows])
    cots = [r["cot"] for r in rows if r["cot"] is not None and r["upright"]]
    return {"episodes": episodes, "seed": int(seed), "success_rate": float(np.mean([r["success"] for r in rows])),
            "velocity_p10": float(np.percentile(v, 10)), "velocity_median": float(np.median(v)),
            "power_p90": float(np.percentile(p, 90)), "cot_median": float(np.median(cots)) if cots else None,
            "falls": int(sum(not r["upright"] for r in rows)), "ranges": ranges.to_dict(),
            "friction_batches": len(batches), "runs": rows}


def _obs_layout(robots: Sequence[Any], options: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The observation blocks of the controller the evaluation builds for ``robots``."""

    env = EnvConfig(controller=str(options.get("controller", "hopf")),
                    action_mode=str(options.get("action_mode", "increment")),
                    init_phases=options.get("init_phases"))
    ctrl, _ = make_controller(list(robots[:1]), env)
    return observation_layout(int(ctrl.obs_dim), int(ctrl.action_dim))


def bundle_robustness(directory: Any, backend: str = "mujoco", episodes: int = 16, seed: int = 0,
                      policy_format: str = "onnx") -> dict[str, Any]:
    """:func:`randomized_evaluation` of a result bundle's design with the settings ``glamdring evaluate`` uses."""


    d = Path(directory)
    result = load_result(d)
    t = result.spec["task"]
    robot = design_robot(result, None, str(d / "result.json"))
    policy, meta = load_bundle_policy(d, policy_format)
    report = randomized_evaluation(robot, policy, Band(t["v_min"], t["v_max"], t["p_max"]),
                                   evaluation_options(d, result, meta, backend), result.spec["catalog"]["margin"],
                                   episodes, seed)
    return {"backend": backend, **report}
