"""A single-robot gymnasium env, ``glamdring/CPGQuadruped-v0``, for RL libraries other than SB3.

``import glamdring_core`` registers it; then ``gymnasium.make("glamdring/CPGQuadruped-v0", l_upper=0.3,
l_lower=0.3)``. It is the same robot, CPG, observation and reward as the batched training env
(:class:`glamdring_core.env.CPGVecEnv`) with one env; ``terminated`` on a fall, ``truncated`` at the episode length.

Constructor kwargs:

==============  =======  =====================================================
``l_upper``     0.3      upper-leg length (m)
``l_lower``     0.3      lower-leg length (m)
``payload``     0.0      payload at the trunk centre (kg)
``v_min``       0.3      velocity band, m/s
``v_max``       2.0
``p_max``       100.0    per-actuator power budget (W)
``backend``     mujoco   simulator plugin
``episode_s``   10.0     episode length (s)
==============  =======  =====================================================
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class CPGQuadrupedEnv(gym.Env):
    """One CPG-driven quadruped; observation and action spaces as :class:`glamdring_core.env.CPGVecEnv`."""

    metadata = {"render_modes": []}

    def __init__(self, l_upper: float = 0.3, l_lower: float = 0.3, payload: float = 0.0, v_min: float = 0.3,
                 v_max: float = 2.0, p_max: float = 100.0, backend: str = "mujoco", episode_s: float = 10.0) -> None:
        from glamdring_core.env import CPGVecEnv, EnvConfig
        from glamdring_core.morphology import Body, Morphology, stance_pose
        from glamdring_core.pd import tune_pd
        from glamdring_core.reward import Band
        from glamdring_core.robot_model import build_robot, nominal_actuators

        morph = Morphology(l_upper, l_lower)
        acts = nominal_actuators()
        gains = tune_pd(morph, payload, Body(), {j: a.mass for j, a in acts.items()})
        robot = build_robot(morph, Body(), acts, payload, pd=gains, stance=stance_pose(morph).as_tuple())
        self._venv = CPGVecEnv([robot], 1, Band(v_min, v_max, p_max), env=EnvConfig(episode_seconds=episode_s, backend=backend))
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, self._venv.observation_space.shape, np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, self._venv.action_space.shape, np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self._venv.seed(seed)
        return self._venv.reset()[0].astype(np.float32), {}

    def step(self, action):
        v = self._venv
        v.step_async(np.asarray(action, dtype=np.float64).reshape(1, -1))
        obs, reward, done, infos = v.step_wait()
        info = dict(infos[0])
        terminated = truncated = False
        if done[0]:
            obs_out = info.pop("terminal_observation")
            truncated = bool(info.get("TimeLimit.truncated", False))
            terminated = not truncated
        else:
            obs_out = obs[0]
        info.update({k: float(t[0]) for k, t in v.last_terms.items()})
        return obs_out.astype(np.float32), float(reward[0]), terminated, truncated, info

    def close(self) -> None:
        self._venv.close()

