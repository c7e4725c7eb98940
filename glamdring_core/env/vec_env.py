"""Morphology-conditioned CPG environment: a batched stable-baselines3 ``VecEnv`` over one group of variants.

Env ``i`` simulates variant ``i % len(group)`` (round-robin, the paper's per-group domain randomisation). One
control step (10 ms, 100 Hz) is: policy action (bounded increments of the CPG parameters) → CPG Euler step →
affine joint map → backend PD/envelope substeps → observation, reward, termination. All of it is numpy over the
whole batch; the only per-env Python work is inside the physics engine call.

The observation (float32; its layout table is in :mod:`glamdring_core.env.observation` and ``docs/env.md``) is built by
:func:`glamdring_core.env.observation.fill_observation`, which the torch-free deploy controller uses too.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from glamdring_core.env import fused_step
from glamdring_core.env.controller import ReferencePath
from glamdring_core.env.disturbance import Disturbance
from glamdring_core.env.observation import (
    ANG_VEL_SCALE,
    OBS_CLIP,
    QD_SCALE,
    EnvConfig,
    fill_observation,
    link_bounds_normaliser,
    make_controller,
    observation_dim,
    observation_layout,
)
from glamdring_core.env.reward import Band, RewardConfig, compute_reward
from glamdring_core.extend import registry as plugins
from glamdring_core.sim.backend import BatchState, SimConfig, robots_layout

TRAINING_SETTLE_SECONDS = 1.0
"""Seconds after a training episode's reset before its first push (the evaluation's settling period)."""


class CPGVecEnv(VecEnv):
    """A batch of ``n_envs`` CPG-driven quadrupeds round-robin over ``robots`` (one group's variants).

    :param robots: the group's :class:`~glamdring_core.robot.description.RobotDescription` list.
    :param n_envs: number of parallel envs.
    :param band: the spec's velocity band and power budget.
    :param reward: reward weights; :param env: episode settings; :param sim: physics settings.
    :param bounds: link bounds ((lo, hi) upper, (lo, hi) lower) used to normalise the link-length observation.
    :param seed: seeds the backend and the initial-state noise.
    :param fused: run the per-step work through the JIT kernels (:mod:`glamdring_core.env.fused_step`, the controller's
        and the MuJoCo backend's own) where numba is available; False keeps the numpy reference path everywhere
        (same numbers, ``tests/test_fused.py``; ``docs/performance.md`` for the speeds).
    """

    def __init__(self, robots: Sequence[Any], n_envs: int, band: Band, reward: RewardConfig | None = None,
                 env: EnvConfig | None = None, sim: SimConfig | None = None, bounds=None, seed: int = 0,
                 fused: bool = True) -> None:
        self.group = list(robots)
        self.variant_of_env = np.arange(n_envs) % len(self.group)
        self.robots = [self.group[i] for i in self.variant_of_env]
        self.band = band
        self.reward_cfg = reward or RewardConfig()
        self.env_cfg = env or EnvConfig()
        self.sim_cfg = sim or SimConfig()
        self.dt = self.sim_cfg.control_dt
        self.max_steps = int(round(self.env_cfg.episode_seconds / self.dt))
        self.rng = np.random.default_rng(seed)

        self.layout = robots_layout(self.robots)
        """The joint layout every robot of the env shares: the length and order of its joint arrays."""
        self.sim = plugins.registry("simulator").get(self.env_cfg.backend)(self.robots, self.sim_cfg, seed)
        self.cpg, self.stance_q = make_controller(self.robots, self.env_cfg)
        self.stall = np.array([[a.stall_torque for a in r.joint_actuators()] for r in self.robots])
        norm = link_bounds_normaliser(bounds)
        self.links = np.array([norm(r.l_upper, r.l_lower) for r in self.robots], dtype=np.float32)

        a = self.cpg.action_dim
        self.obs_dim = observation_dim(self.cpg.obs_dim, a)
        observation_space = spaces.Box(-np.inf, np.inf, (self.obs_dim,), np.float32)
        action_space = spaces.Box(-1.0, 1.0, (a,), np.float32)
        self.render_mode = None
        self.action_dim = a
        """Action components per env (the controller's ``action_dim``)."""
        super().__init__(n_envs, observation_space, action_space)

        self.obs = np.zeros((n_envs, self.obs_dim), np.float32)
        self.prev_action = np.zeros((n_envs, a), np.float64)
        self.steps = np.zeros(n_envs, np.int64)
        self.v_avg = np.zeros(n_envs)
        self.p_avg = np.zeros((n_envs, self.layout.n_joints))
        self.prev_x = np.zeros(n_envs)
        self.ep_return = np.zeros(n_envs)
        self.ep_dist = np.zeros(n_envs)
        self.ep_energy = np.zeros(n_envs)
        self.lambda_v = 0.0
        self.lambda_p = 0.0
        self.alpha = self.dt / max(self.reward_cfg.smoothing_tau, self.dt)
        self._actions: np.ndarray | None = None
        self.last_terms: dict[str, np.ndarray] = {}
        self.joint_targets = self.stance_q.copy()
        """The joint targets (rad, (n, n_joints)) the controller gave on the last step."""
        self._reward_band = self.band.reward_band(self.reward_cfg)
        self.fused = bool(fused and fused_step.AVAILABLE and isinstance(self.sim.state, BatchState))
        """Whether the env's own per-step work runs through :mod:`glamdring_core.env.fused_step`."""
        self.disturbance = None
        """The training episodes' disturbances (:class:`glamdring_core.verify.robustness.Disturbance`) when the env config
        carries ``randomization``; None: nominal worlds."""
        if self.env_cfg.randomization is not None:

            self.disturbance = Disturbance.for_training(
                self.env_cfg.randomization, n_envs, observation_layout(int(self.cpg.obs_dim), a), self.dt,
                int(round(TRAINING_SETTLE_SECONDS / self.dt)), np.random.default_rng([seed, 0xD157]),
                self.sim.kp, self.sim.kd)
        if not fused:  # the numpy reference path in the controller and the engine too
            for part in (self.cpg, self.sim):
                if isinstance(part, ReferencePath):
                    part.use_reference_path()

    # ---------------------------------------------------------------------------------------------- helpers
    @property
    def state(self):
        return self.sim.state

    def _reset_envs(self, mask: np.ndarray) -> None:
        self.sim.reset(mask=mask, noise=self.env_cfg.init_joint_noise, rng=self.rng)
        self.cpg.reset(mask, self.rng if self.env_cfg.randomize_phases else None)
        self.prev_action[mask] = 0.0
        self.steps[mask] = 0
        self.v_avg[mask] = 0.0
        self.p_avg[mask] = 0.0
        self.prev_x[mask] = self.state.base_pos[mask, 0]
        self.ep_return[mask] = 0.0
        self.ep_dist[mask] = 0.0
        self.ep_energy[mask] = 0.0
        if self.disturbance is not None:
            self.disturbance.reset(mask, self.sim)

    def _observe(self) -> np.ndarray:
        s = self.state
        if self.fused:
            return fused_step.observation(self.obs, self.cpg.observation(), s.q, self.stance_q, s.qd, QD_SCALE,
                                          s.base_lin_vel, s.base_ang_vel, ANG_VEL_SCALE, s.projected_gravity,
                                          self.prev_action, self.links, OBS_CLIP)
        return fill_observation(self.obs, self.cpg.observation(), s.q - self.stance_q, s.qd, s.base_lin_vel,
                                s.base_ang_vel, s.projected_gravity, self.prev_action, self.links)

    # ---------------------------------------------------------------------------------------------- VecEnv API
    def reset(self) -> np.ndarray:
        self._reset_envs(np.ones(self.num_envs, bool))
        return self._policy_view(self._observe())

    def _policy_view(self, obs: np.ndarray) -> np.ndarray:
        """A copy of ``obs`` as the policy sees it (with the training disturbances' sensor noise)."""
        return obs.copy() if self.disturbance is None else self.disturbance.observe(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
        if self.disturbance is not None:
            self._actions = self.disturbance.act(self._actions)

    def step_wait(self):
        action = self._actions
        if self.disturbance is not None:
            self.disturbance.before_step(self, self.steps)
        targets = self.cpg.step(action)
        self.joint_targets = targets
        s = self.sim.step(targets)
        reward, fallen, timeout, dones = (self._score_fused if self.fused else self._score)(action, s)
        obs = self._observe()
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if dones.any():
            idx = np.flatnonzero(dones)
            for i in idx:
                length = int(self.steps[i])
                infos[i] = {
                    "terminal_observation": obs[i].copy(),
                    "TimeLimit.truncated": bool(timeout[i] and not fallen[i]),
                    "episode": {"r": float(self.ep_return[i]), "l": length, "t": 0.0},
                    "episode_velocity": float(self.ep_dist[i] / max(length * self.dt, 1e-9)),
                    "episode_fell": bool(fallen[i]),
                    "episode_variant": int(self.variant_of_env[i]),
                    "episode_power": float(self.ep_energy[i] / max(length * self.dt, 1e-9)),
                }
            self._reset_envs(dones)
            obs = self._observe()
        return self._policy_view(obs), reward.astype(np.float32), dones, infos

    def _score(self, action: np.ndarray, s) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Velocities, reward and episode bookkeeping of one step (numpy); returns (reward, fallen, timeout, dones)."""
        x = s.base_pos[:, 0]
        v_fwd = (x - self.prev_x) / self.dt
        self.prev_x = x.copy()
        self.v_avg += self.alpha * (v_fwd - self.v_avg)
        self.p_avg += self.alpha * (s.power - self.p_avg)
        fallen = s.fallen | s.invalid
        reward, terms = compute_reward(
            self.reward_cfg, self.band, v_forward=v_fwd, v_forward_avg=self.v_avg, v_lateral=s.base_lin_vel[:, 1],
            yaw_rate=s.base_ang_vel[:, 2], projected_gravity=s.projected_gravity, power=s.power, power_avg=self.p_avg,
            tau_rel=s.tau / self.stall, action=action, prev_action=self.prev_action, fallen=fallen,
            elapsed=self.steps * self.dt,
            lambda_v=self.lambda_v, lambda_p=self.lambda_p,
        )
        self.last_terms = terms
        self.prev_action = action
        self.steps += 1
        self.ep_return += reward
        self.ep_dist += v_fwd * self.dt
        self.ep_energy += s.power.mean(axis=1) * self.dt
        timeout = self.steps >= self.max_steps
        return reward, fallen, timeout, fallen | timeout

    def _score_fused(self, action: np.ndarray, s) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_score` through the JIT kernels of :mod:`glamdring_core.env.fused_step` (the same numbers)."""
        n, c = self.num_envs, self.reward_cfg
        lo, hi = self._reward_band
        v_fwd, exp_arg, fallen = np.empty(n), np.empty(n), np.empty(n, dtype=bool)
        fused_step.velocities(s.base_pos, self.prev_x, self.dt, self.alpha, v_fwd, self.v_avg, s.power, self.p_avg,
                              s.fallen, s.invalid, fallen, lo, hi, c.band_sigma, exp_arg)
        terms, reward = np.empty((len(fused_step.REWARD_TERMS), n)), np.empty(n)
        timeout, dones = np.empty(n, dtype=bool), np.empty(n, dtype=bool)
        fused_step.reward(np.exp(exp_arg), v_fwd, self.v_avg, s.base_lin_vel, s.base_ang_vel, s.projected_gravity,
                          s.power, self.p_avg, s.tau, self.stall, action, self.prev_action, fallen, self.steps,
                          self.dt, float(self.lambda_v), float(self.lambda_p), c.velocity_reward == "ramp", lo,
                          c.w_vel, self.band.p_max, self.band.v_min, self.band.v_max, c.w_power, c.w_effort,
                          c.w_smooth, c.w_increment, c.fall_penalty, c.violation_delay, c.alive_bonus, c.w_tilt,
                          c.w_yaw, c.w_lateral, self.max_steps, terms, reward, self.ep_return, self.ep_dist,
                          self.ep_energy, timeout, dones)
        self.last_terms = dict(zip(fused_step.REWARD_TERMS, terms, strict=True))
        self.prev_action = action
        return reward, fallen, timeout, dones

    def close(self) -> None:
        close = getattr(self.sim, "close", None)
        if close:
            close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name)] * len(list(self._get_indices(indices)))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [getattr(self, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(list(self._get_indices(indices)))

    def seed(self, seed: int | None = None):
        self.rng = np.random.default_rng(seed)
        return [seed] * self.num_envs

    def get_images(self):  # pragma: no cover - no rendering on CPU servers
        return [None] * self.num_envs
