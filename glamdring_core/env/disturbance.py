"""The disturbances of a randomised world (:class:`RandomizationRanges`) and their per-step part
(:class:`Disturbance`): observation noise, action latency, pushes and, in training, each episode's PD-gain factor.

The randomised evaluation (:mod:`glamdring_core.verify.robustness`) and the training env (:class:`glamdring_core.env.vec_env.CPGVecEnv`
with ``EnvConfig.randomization``) both draw from here, so a policy trained with ``[training] randomize`` meets the
same shoves it is judged under. This module imports nothing that imports the env.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import attrs
import numpy as np

from glamdring_core.env.observation import ANG_VEL_SCALE, QD_SCALE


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


class Disturbance:
    """The per-step disturbances of a batch of episodes: observation noise, action latency and pushes (the
    ``disturbance`` option of :func:`glamdring_core.evaluation.rollouts.evaluate_variants`), and in training
    (:meth:`for_training`) each episode's PD-gain factor and latency redrawn at its reset."""

    def __init__(self, ranges: RandomizationRanges, latency: np.ndarray, obs_layout: Sequence[Mapping[str, Any]],
                 control_dt: float, settle_steps: int, rng: np.random.Generator) -> None:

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
