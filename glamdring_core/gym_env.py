"""A single-robot gymnasium env, ``glamdring/CPGQuadruped-v0``, for RL libraries other than SB3.

``import glamdring_core`` registers it; then ``gymnasium.make("glamdring/CPGQuadruped-v0", l_upper=0.3,
l_lower=0.3)``. It is the same robot, CPG, observation and reward as the batched training env
(:class:`glamdring_core.env.vec_env.CPGVecEnv`) with one env; ``terminated`` on a fall, ``truncated`` at the episode length.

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
``render_mode`` None     or ``"rgb_array"``
==============  =======  =====================================================

Each numeric kwarg must be finite and inside its range (:data:`glamdring_core.base.limits.API`, docs/reliability.md):
:class:`~glamdring_core.base.errors.ArgumentError` (a ``GlamdringError`` and a ``ValueError``) otherwise.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.base.errors import ArgumentError
from glamdring_core.base.limits import check_api
from glamdring_core.bundle.load import design_robot, evaluation_options, load_result
from glamdring_core.bundle.policy_meta import read_policy_meta
from glamdring_core.env.observation import DEFAULT_CONTROLLER
from glamdring_core.env.reward import Band
from glamdring_core.extend.registry import registry
from glamdring_core.robot.design import Body, Morphology, nominal_actuators
from glamdring_core.robot.family import DEFAULT_FAMILY, family_for
from glamdring_core.spec.loader import Spec, load_spec


class CPGQuadrupedEnv(gym.Env):
    """One CPG-driven quadruped; observation and action spaces as :class:`glamdring_core.env.vec_env.CPGVecEnv`.

    Build it for the default body (the kwargs above), or for any body and motor set with :meth:`from_spec`
    (a spec's trunk, payload, catalogue, band and training action mode) or :meth:`from_bundle` (a synthesis'
    selected design with its motors, gains, link box and action mode, so its ``policy.onnx`` drives it).
    ``render_mode="rgb_array"``: :meth:`render` returns an (H, W, 3) frame from a camera following the trunk
    (MuJoCo backend; headless machines need ``MUJOCO_GL=egl`` or ``osmesa`` set before MuJoCo is imported).
    ``fused=False`` runs the numpy reference path instead of the JIT kernels (same numbers; the benchmark's naive
    baseline). ``init_phases``: the controller's start pattern (relative phases in cycles, one per leg; None: trot).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, l_upper: float = 0.3, l_lower: float = 0.3, payload: float = 0.0, v_min: float = 0.3,
                 v_max: float = 2.0, p_max: float = 100.0, backend: str = "mujoco", episode_s: float = 10.0,
                 render_mode: str | None = None, *, robot: Any = None, bounds: Any = None,
                 action_mode: str = "increment", controller: str = DEFAULT_CONTROLLER, fused: bool = True,
                 init_phases: Any = None) -> None:
        from glamdring_core.env.vec_env import CPGVecEnv, EnvConfig  # deferred: torch (the training stack)

        if render_mode not in (None, "rgb_array"):
            raise ArgumentError("render_mode", render_mode, "None or 'rgb_array'")
        args = {"payload": payload, "v_min": v_min, "v_max": v_max, "p_max": p_max, "episode_s": episode_s}
        if robot is None:
            args |= {"l_upper": l_upper, "l_lower": l_lower}
        checked = {k: check_api("CPGQuadruped", k, v) for k, v in args.items()}
        payload, v_min, v_max, p_max, episode_s = (checked[k] for k in ("payload", "v_min", "v_max", "p_max",
                                                                         "episode_s"))
        if v_min > v_max:
            raise ArgumentError("CPGQuadruped(v_min=…)", v_min, f"at most v_max = {v_max} m/s", "above v_max")
        if action_mode not in ("increment", "target"):
            raise ArgumentError("CPGQuadruped(action_mode=…)", action_mode, "'increment' or 'target'")
        self.render_mode = render_mode
        if robot is None:
            family = registry("robot").get(DEFAULT_FAMILY)  # a body given by its link lengths: the default family's
            morph = Morphology(l_upper, l_lower)
            acts = nominal_actuators(family.joint_types)
            gains = family.tune_pd(morph, payload, Body(), {j: a.mass for j, a in acts.items()})
            robot = family.build(morph, Body(), acts, payload, gains, family.stance(morph).as_tuple())
        self.robot = robot
        self._venv = CPGVecEnv([robot], 1, Band(v_min, v_max, p_max), bounds=bounds,
                               env=EnvConfig(episode_seconds=episode_s, backend=backend, action_mode=action_mode,
                                             controller=controller, init_phases=init_phases), fused=fused)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, self._venv.observation_space.shape, np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, self._venv.action_space.shape, np.float32)
        self._renderer: Any = None

    @classmethod
    def from_spec(cls, spec: Any, upper: float, lower: float, **kwargs: Any) -> CPGQuadrupedEnv:
        """The env of one variant (``upper``, ``lower`` in m) of a spec (a path or a :class:`~glamdring_core.spec.loader.
        Spec`): its trunk, payload, nominal motors of its catalogue, tuned PD, velocity band, power budget, link box
        and training action mode."""

        s = spec if isinstance(spec, Spec) else load_spec(spec)
        family = family_for(s.robot, s.source)
        body, payload = s.body.to_body(), float(s.task.payload_mass)
        bounds = family.link_bounds(body, load_catalog(s.catalog.name), payload)
        morph = Morphology(upper, lower)
        acts = nominal_actuators(family.joint_types, s.catalog.name)
        gains = family.tune_pd(morph, payload, body, {j: float(acts[j].mass) for j in family.joint_types})
        robot = family.build(morph, body, acts, payload, gains, family.stance(morph).as_tuple())
        t = s.task
        return cls(v_min=t.v_min, v_max=t.v_max, p_max=t.p_max, robot=robot,
                   bounds=(tuple(bounds.upper), tuple(bounds.lower)),
                   action_mode=s.training_config.action_mode, controller=s.controller.name,
                   init_phases=s.controller.initial_phases(s.search.seed), **kwargs)

    @classmethod
    def from_bundle(cls, directory: Any, **kwargs: Any) -> CPGQuadrupedEnv:
        """The env of a result bundle's selected design (its motors, gains and stance; the policy's link box and
        action mode), e.g. to run the bundle's ``policy.onnx`` in a gymnasium loop."""


        d = Path(directory)
        result = load_result(d)
        robot = design_robot(result, source=str(d / "result.json"))
        options = evaluation_options(d, result, read_policy_meta(d))
        t = result.spec["task"]
        return cls(v_min=t["v_min"], v_max=t["v_max"], p_max=t["p_max"], robot=robot, bounds=options["bounds"],
                   action_mode=options["action_mode"], controller=options["controller"],
                   init_phases=options["init_phases"], **kwargs)

    def render(self) -> np.ndarray | None:
        """An (H, W, 3) uint8 frame (``render_mode="rgb_array"``), camera following the trunk; None otherwise."""
        if self.render_mode != "rgb_array":
            return None

        sim = self._venv.sim
        if not hasattr(sim, "datas"):
            raise RuntimeError("render needs the MuJoCo backend (route 'loop')")
        model, data = sim.models[0], sim.datas[0]
        if self._renderer is None:

            # MuJoCo's default OpenGL (GLFW) needs a display; trying it without one leaves GLFW in a state that can
            # abort the process later, so headless machines without MUJOCO_GL=egl/osmesa go straight to PyBullet.
            headless_gl = os.environ.get("MUJOCO_GL", "").lower() in ("egl", "osmesa")
            try:
                if not (headless_gl or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
                    raise RuntimeError("no display and no headless OpenGL selected")
                self._renderer = mujoco.Renderer(model, 360, 640)
                self._camera = mujoco.MjvCamera()
                self._camera.distance, self._camera.elevation, self._camera.azimuth = 1.8, -18.0, 120.0
            except Exception:  # no OpenGL context here: PyBullet's software renderer

                from glamdring_core.report.video import PyBulletPainter  # deferred: pybullet (this engine)

                self._urdf_dir = tempfile.TemporaryDirectory()
                urdf = Path(self._urdf_dir.name) / "robot.urdf"
                urdf.write_text(self.robot.to_urdf())
                self._renderer = PyBulletPainter(urdf, 640, 360)
        if isinstance(self._renderer, mujoco.Renderer):
            self._camera.lookat[:] = data.qpos[0:3]
            self._renderer.update_scene(data, camera=self._camera)
            return self._renderer.render().copy()
        return self._renderer.draw(np.asarray(data.qpos))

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
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._venv.close()

