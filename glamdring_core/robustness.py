"""Randomised evaluation: does the design still walk when the world is a little different?

One deterministic rollout on flat ground with exact masses decides the synthesis' verdict. Here the same design and
policy are rolled out in M episodes, each drawing every quantity of :class:`RandomizationRanges` independently and
uniformly: ground friction, trunk mass, payload mass, motor strength, PD gains, one control step of action latency,
observation noise and pushes. An episode *succeeds* when the design meets every check of its spec in it (upright,
inside the velocity band, under P_max, inside every assigned motor's envelope with the margin:
:func:`glamdring_core.feasibility.check_with_actuators`). The report gives the success rate, velocity p10 and median,
power p90, median CoT and the falls, with the ranges used.

The engines set friction per world, so episodes are rolled out in :data:`BATCHES` batches that share one friction
draw; every other quantity is drawn per episode. Trunk centre-of-mass shifts and payload placement are not
randomised yet (the robot descriptions put the payload at the trunk centre).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import attrs
import numpy as np

BATCHES = 4
"""Rollouts the episodes are split over (each one friction draw, its episodes batched in one vectorised env)."""


@attrs.frozen
class RandomizationRanges:
    """What a randomised episode draws (uniform in each range; SI units). The ranges are those of legged-robot
    sim-to-real practice for a robot of this size, chosen to be a moderate shake rather than a stress test."""

    friction: tuple[float, float] = (0.6, 1.2)
    """Ground sliding friction coefficient (rubber on tile ≈ 0.6, on concrete ≈ 1.0)."""
    trunk_mass_scale: tuple[float, float] = (0.9, 1.1)
    """Factor on the trunk mass (±10 %: batteries, cabling and shells that the design did not model)."""
    payload_scale: tuple[float, float] = (0.9, 1.1)
    """Factor on the payload mass (a payload weighed to ±10 %)."""
    motor_strength: tuple[float, float] = (0.9, 1.0)
    """Factor on each motor's peak and current-limited torque (units below their datasheet, worn or warm)."""
    pd_gain_scale: tuple[float, float] = (0.9, 1.1)
    """Factor on kp and kd (the drive's gains as set on the robot)."""
    latency_steps: tuple[int, int] = (0, 1)
    """Control steps (10 ms) by which the policy's action reaches the CPG late, drawn per episode from this range."""
    obs_noise: Mapping[str, float] = attrs.field(factory=lambda: {
        "joint_positions": 0.01, "joint_velocities": 0.15, "base_linear_velocity": 0.1,
        "base_angular_velocity": 0.05, "projected_gravity": 0.02})
    """Std of Gaussian noise per observation block in the block's SI unit before its observation scale (rad, rad/s,
    m/s, rad/s, unit vector): encoder, IMU and state-estimator errors; the controller's own state is exact."""
    push_speed: float = 0.3
    """Horizontal trunk speed change (m/s) of each push, in a random direction: an impulse of m·Δv (≈ 7 N·s on a
    24 kg robot)."""
    push_interval: tuple[float, float] = (2.0, 4.0)
    """Seconds between pushes of one episode (the first after settling)."""

    def to_dict(self) -> dict[str, Any]:
        d = attrs.asdict(self)
        return {k: (list(v) if isinstance(v, tuple) else dict(v) if isinstance(v, Mapping) else v)
                for k, v in d.items()}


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


class Disturbance:
    """The per-step disturbances of a batch of episodes: observation noise, action latency and pushes (the
    ``disturbance`` option of :func:`glamdring_core.evaluation.evaluate_variants`), and in training
    (:meth:`for_training`) each episode's PD-gain factor and latency redrawn at its reset."""

    def __init__(self, ranges: RandomizationRanges, latency: np.ndarray, obs_layout: Sequence[Mapping[str, Any]],
                 control_dt: float, settle_steps: int, rng: np.random.Generator) -> None:
        from glamdring_core.observation import ANG_VEL_SCALE, QD_SCALE

        self.ranges, self.rng, self.latency = ranges, rng, np.asarray(latency, dtype=int)
        n = self.latency.size
        scale = {"joint_velocities": QD_SCALE, "base_angular_velocity": ANG_VEL_SCALE}
        self._std: np.ndarray | None = None
        for block in obs_layout:
            std = ranges.obs_noise.get(block["name"], 0.0) * scale.get(block["name"], 1.0)
            if std > 0:
                if self._std is None:
                    last = obs_layout[-1]
                    self._std = np.zeros(int(last["start"] + last["size"]))
                self._std[block["start"]:block["start"] + block["size"]] = std
        self._prev: np.ndarray | None = None
        self._fresh = np.ones(n, dtype=bool)
        lo, hi = ranges.push_interval
        self._push_speed = ranges.push_speed
        self._settle = int(settle_steps)
        self._interval = (int(round(lo / control_dt)), int(round(hi / control_dt)))
        self._next_push = self._settle + rng.integers(*self._interval, endpoint=True, size=n)
        self.pushes = np.zeros(n, dtype=int)
        """Pushes each episode received (a push is a speed change, so its impulse m·Δv follows the robot's mass)."""
        self._gains: tuple[np.ndarray, np.ndarray] | None = None

    @classmethod
    def for_training(cls, ranges: RandomizationRanges, n: int, obs_layout: Sequence[Mapping[str, Any]],
                     control_dt: float, settle_steps: int, rng: np.random.Generator,
                     kp: np.ndarray, kd: np.ndarray) -> Disturbance:
        """The disturbances of ``n`` training envs whose nominal PD gains are ``kp``/``kd`` (n, n_joints): every
        :meth:`reset` redraws the reset envs' gain factor, latency and push times."""
        d = cls(ranges, np.zeros(n, dtype=int), obs_layout, control_dt, settle_steps, rng)
        d._gains = (np.array(kp, dtype=float), np.array(kd, dtype=float))
        return d

    def reset(self, mask: np.ndarray, sim: Any) -> None:
        """New episodes in the ``mask`` envs: fresh latency, first push after settling and (training) PD gains
        of ``sim`` scaled by a fresh factor."""
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            return
        lo, hi = self.ranges.latency_steps
        self.latency[idx] = self.rng.integers(lo, hi, endpoint=True, size=idx.size)
        self._fresh[idx] = True
        self._next_push[idx] = self._settle + self.rng.integers(*self._interval, endpoint=True, size=idx.size)
        if self._gains is not None:
            g = self.rng.uniform(*self.ranges.pd_gain_scale, size=(idx.size, 1))
            sim.kp[idx] = self._gains[0][idx] * g
            sim.kd[idx] = self._gains[1][idx] * g

    def observe(self, obs: np.ndarray) -> np.ndarray:
        if self._std is None:
            return obs
        return (obs + self.rng.normal(0.0, 1.0, obs.shape) * self._std).astype(obs.dtype)

    def act(self, actions: np.ndarray) -> np.ndarray:
        prev = actions if self._prev is None else np.where(self._fresh[:, None], actions, self._prev)
        self._prev = np.array(actions, copy=True)
        self._fresh[:] = False
        return np.where(self.latency[:, None] > 0, prev, actions)

    def before_step(self, env: Any, t: Any) -> None:
        """Push the envs whose next push is due at step ``t`` (a scalar, or each env's step in its episode)."""
        due = self._next_push <= t
        if self._push_speed <= 0 or not due.any() or not hasattr(env.sim, "push"):
            return
        angle = self.rng.uniform(0.0, 2.0 * np.pi, due.size)
        dv = np.zeros((due.size, 3))
        dv[:, 0], dv[:, 1] = self._push_speed * np.cos(angle), self._push_speed * np.sin(angle)
        env.sim.push(due, dv)
        self.pushes += due
        self._next_push = np.where(due, t + self.rng.integers(*self._interval, endpoint=True, size=due.size),
                                   self._next_push)


def _draws(ranges: RandomizationRanges, episodes: int, rng: np.random.Generator) -> list[dict[str, float]]:
    keys = ("trunk_mass_scale", "payload_scale", "motor_strength", "pd_gain_scale")
    lo, hi = ranges.latency_steps
    return [{**{k: float(rng.uniform(*getattr(ranges, k))) for k in keys},
             "latency_steps": int(rng.integers(lo, hi, endpoint=True))} for _ in range(episodes)]


def randomized_evaluation(robot: Any, policy: Any, band: Any, options: Mapping[str, Any], margin: float,
                          episodes: int = 16, seed: int = 0,
                          ranges: RandomizationRanges | None = None) -> dict[str, Any]:
    """``episodes`` randomised rollouts of ``policy`` on ``robot`` (module docstring) with the evaluation
    ``options`` of :func:`~glamdring_core.evaluation.evaluate_variants`; returns the report: ``success_rate``,
    ``velocity_p10``, ``velocity_median``, ``power_p90`` (W, peak actuator), ``cot_median``, ``falls``,
    ``episodes``, ``seed``, the ``ranges`` and one row per episode."""
    from glamdring_core.evaluation import evaluate_variants
    from glamdring_core.feasibility import check_with_actuators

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
    from glamdring_core.observation import EnvConfig, make_controller, observation_layout

    env = EnvConfig(controller=str(options.get("controller", "hopf")),
                    action_mode=str(options.get("action_mode", "increment")),
                    init_phases=options.get("init_phases"))
    ctrl, _ = make_controller(list(robots[:1]), env)
    return observation_layout(int(ctrl.obs_dim), int(ctrl.action_dim))


def bundle_robustness(directory: Any, backend: str = "mujoco", episodes: int = 16, seed: int = 0,
                      policy_format: str = "onnx") -> dict[str, Any]:
    """:func:`randomized_evaluation` of a result bundle's design with the settings ``glamdring evaluate`` uses."""
    from pathlib import Path

    from glamdring_core.bundle import design_robot, evaluation_options, load_bundle_policy, load_result
    from glamdring_core.reward import Band

    d = Path(directory)
    result = load_result(d)
    t = result.spec["task"]
    robot = design_robot(result, None, str(d / "result.json"))
    policy, meta = load_bundle_policy(d, policy_format)
    report = randomized_evaluation(robot, policy, Band(t["v_min"], t["v_max"], t["p_max"]),
                                   evaluation_options(d, result, meta, backend), result.spec["catalog"]["margin"],
                                   episodes, seed)
    return {"backend": backend, **report}
