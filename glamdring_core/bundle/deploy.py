"""Run a synthesized robot's controller outside glamdring's trainer: ONNX policy → CPG → joint map → PD law → torques.

Importable without torch or stable-baselines3 (it needs numpy, onnxruntime, mujoco for :meth:`Controller.rollout`,
and glamdring's numpy-only modules). Everything comes from a result bundle: the design (``result.json``), the
actor (``policy.onnx``, whose metadata carries the observation layout, scales and action bounds) and the policy's
action mode (``policy.json``)::

    from glamdring_core.bundle.deploy import Controller

    ctrl = Controller.from_bundle("runs/default")
    ctrl.rollout("runs/default/robot.xml")      # {"velocity": …, "cot": …, …}: glamdring evaluate's metrics

    # or inside your own loop, at the control period ctrl.control_dt (10 ms):
    ctrl.reset()
    obs = ctrl.observe(state)                  # state: a RobotState read from your simulator or robot
    targets = ctrl.act(obs)                    # (12,) joint-angle targets (rad), FL, FR, RL, RR × [hr, hp, k]
    tau = ctrl.torques(targets, q, qd)         # (12,) joint torques (N·m): PD + the motors' torque–speed envelope

The loop is the one glamdring trains and evaluates with (:class:`glamdring_core.env.vec_env.CPGVecEnv` with the MuJoCo
backend; the controller is built by the same :func:`glamdring_core.env.observation.make_controller`), so
:meth:`Controller.rollout` with its defaults reproduces ``glamdring evaluate DIR`` (the bundle's evaluation window
and settling time, the same velocity, power and CoT definitions) in plain MuJoCo from the bundle's ``robot.xml``
(docs/deploy.md states to what tolerance).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import attrs
import mujoco
import numpy as np

from glamdring_core.base.errors import BundleError
from glamdring_core.base.limits import check_api
from glamdring_core.bundle.artefacts import check_mjcf
from glamdring_core.bundle.load import (
    ROBOT_ARTEFACTS,
    design_robot,
    evaluation_options,
    joint_layout,
    load_result,
    verify,
)
from glamdring_core.bundle.onnx_actor import OnnxActor
from glamdring_core.bundle.policy_meta import read_policy_meta
from glamdring_core.env.observation import (
    DEFAULT_CONTROLLER,
    EnvConfig,
    fill_observation,
    link_bounds_normaliser,
    make_controller,
    observation_dim,
)
from glamdring_core.robot.design import G
from glamdring_core.sim.backend import ActuatorBank, SimConfig, quat_rotate, quat_rotate_inverse, robots_layout

#: ONNX metadata keys written by :func:`glamdring_core.training.onnx_export.export_actor` (values are JSON strings).
ONNX_METADATA_KEYS = ("glamdring_observation_layout", "glamdring_observation_scales", "glamdring_action_bounds",
                      "glamdring_action_mode", "glamdring_controller", "glamdring_control_dt")


@attrs.frozen
class RobotState:
    """What the controller reads each control step (SI units; base velocities in the body frame)."""

    q: np.ndarray
    """(n_joints,) joint angles (rad), in the robot's joint-layout order."""
    qd: np.ndarray
    """(n_joints,) joint speeds (rad/s)."""
    base_lin_vel: np.ndarray
    """(3,) trunk linear velocity in the trunk frame (m/s)."""
    base_ang_vel: np.ndarray
    """(3,) trunk angular velocity in the trunk frame (rad/s)."""
    projected_gravity: np.ndarray
    """(3,) unit gravity direction in the trunk frame."""


def mujoco_state(data: Any) -> tuple[RobotState, np.ndarray, np.ndarray]:
    """(state, base position (3,) m, base quaternion (4,) w x y z) of a MuJoCo ``MjData`` of ``robot.xml`` (free
    joint first, then the 12 joints in order), computed exactly as glamdring's MuJoCo backend does."""
    pos = np.array(data.qpos[0:3], dtype=np.float64)[None]
    quat = np.array(data.qpos[3:7], dtype=np.float64)[None]
    lin_w = np.array(data.qvel[0:3], dtype=np.float64)[None]
    ang_w = quat_rotate(quat, np.array(data.qvel[3:6], dtype=np.float64)[None])  # free joint: body-frame ω
    g = np.array([[0.0, 0.0, -1.0]])
    state = RobotState(q=np.array(data.qpos[7:], dtype=np.float64), qd=np.array(data.qvel[6:], dtype=np.float64),
                       base_lin_vel=quat_rotate_inverse(quat, lin_w)[0],
                       base_ang_vel=quat_rotate_inverse(quat, ang_w)[0],
                       projected_gravity=quat_rotate_inverse(quat, g)[0])
    return state, pos[0], quat[0]


class Controller:
    """The synthesized gait controller of one robot: policy (ONNX), controller family (the CPG), joint map, PD law.

    :param policy_path: ``policy.onnx`` (observation → action in [−1, 1]).
    :param robot: the design's :class:`~glamdring_core.robot.description.RobotDescription` (gains, stance, motors).
    :param bounds: the link box the policy's link-length observation is normalised over (``policy.json``'s
        ``observation_bounds``, else ``result.json["bounds"]``; :func:`glamdring_core.bundle.load.observation_bounds`).
    :param action_mode: how actions move the controller's parameters (``policy.json["action_mode"]``).
    :param controller: registered controller family (:data:`~glamdring_core.env.observation.DEFAULT_CONTROLLER`).
    :param sim: physics and control periods (s) and the fall rules.
    :param env: the initial gait (``init_stroke``, ``init_omega``) the policy was trained from (its ``controller``
        and ``action_mode`` are replaced by the two arguments above).
    :param settle_seconds: settling time (s) :meth:`rollout` leaves out of its metrics by default.
    :param eval_seconds: the window (s) after settling that :meth:`rollout` measures by default.
    """

    def __init__(self, policy_path: str | Path, robot: Any, bounds: Any, action_mode: str = "increment",
                 controller: str = DEFAULT_CONTROLLER, sim: SimConfig | None = None, env: EnvConfig | None = None,
                 settle_seconds: float = 1.0, eval_seconds: float = 10.0) -> None:
        self.robot = robot
        self.layout = robots_layout([robot])
        """The robot's joint layout: the length and order of every joint array the controller reads and writes."""
        self.settle_seconds = float(settle_seconds)
        """Settling time (s) :meth:`rollout` leaves out of its metrics by default: the bundle's, as evaluation did."""
        self.eval_seconds = float(eval_seconds)
        """Window (s) after settling :meth:`rollout` measures by default: the bundle's ``eval_seconds``, as
        ``glamdring evaluate`` without ``--seconds``."""
        self.sim = sim or SimConfig()
        self.env = attrs.evolve(env or EnvConfig(), action_mode=action_mode, controller=controller)
        self.action_mode = action_mode
        self.control_dt = self.sim.control_dt
        # the training/evaluation env's own controller setup (stance, joint limits, action mode, initial gait)
        self.cpg, self.stance_q = make_controller([robot], self.env)
        self.kp = robot.kp_vector()[None]
        self.kd = robot.kd_vector()[None]
        self.bank = ActuatorBank([robot.joint_actuators()])
        norm = link_bounds_normaliser(bounds)
        self.links = np.array([norm(robot.l_upper, robot.l_lower)], dtype=np.float32)
        self.action_dim = int(self.cpg.action_dim)
        self.obs_dim = observation_dim(int(self.cpg.obs_dim), self.action_dim)
        # the file must be an actor of exactly these sizes before onnxruntime reads it (glamdring_core.bundle.artefacts)
        self.actor = OnnxActor(policy_path, self.obs_dim, self.action_dim)
        self.session = self.actor.session
        self.metadata = dict(self.session.get_modelmeta().custom_metadata_map)
        self.joints: list[str] | None = None
        """The joint names :meth:`rollout` requires of a robot file (None: glamdring's 12; a bundle's manifest)."""
        self._obs = np.zeros((1, self.obs_dim), np.float32)
        self.prev_action = np.zeros((1, self.action_dim))
        self.reset()

    @classmethod
    def from_bundle(cls, directory: str | Path) -> Controller:
        """The controller of a result bundle (``result.json``, ``policy.onnx``, ``policy.json``), with the settings
        ``glamdring evaluate`` reads (:func:`glamdring_core.bundle.load.evaluation_options`: link box, action mode,
        controller family, physics and control periods, settling time and evaluation window)."""

        d = Path(directory)
        manifest = verify(d, ROBOT_ARTEFACTS)
        result = load_result(d)
        robot = design_robot(result, source=str(d / "result.json"))
        opts = evaluation_options(d, result, read_policy_meta(d))
        sim = SimConfig(physics_dt=opts["physics_dt"], control_dt=opts["control_dt"], terrain=opts["terrain"])
        if not (d / "policy.onnx").is_file():
            raise BundleError(f"{d / 'policy.onnx'}: missing (the deployable actor of the bundle)")
        ctrl = cls(d / "policy.onnx", robot, opts["bounds"], action_mode=opts["action_mode"],
                   controller=opts["controller"], sim=sim, env=EnvConfig(init_phases=opts["init_phases"]),
                   settle_seconds=opts["settle_seconds"],
                   eval_seconds=opts["eval_seconds"])
        ctrl.joints = joint_layout(manifest)
        return ctrl

    # ----- the control law -----
    def reset(self) -> None:
        """Back to the initial gait (deterministic) and a zero previous action."""
        self.cpg.reset(None, None)
        self.prev_action[:] = 0.0

    def observe(self, state: RobotState) -> np.ndarray:
        """The policy's observation (obs_dim,) float32 for ``state`` (layout: :mod:`glamdring_core.env.observation`)."""
        fill_observation(self._obs, self.cpg.observation(), state.q[None] - self.stance_q, state.qd[None],
                         state.base_lin_vel[None], state.base_ang_vel[None], state.projected_gravity[None],
                         self.prev_action, self.links)
        return self._obs[0].copy()

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Run the policy on ``obs``, step the controller by one control period and return the (12,) joint targets
        (rad)."""
        action, _ = self.actor.predict(np.asarray(obs, dtype=np.float32).reshape(1, -1))
        targets = self.cpg.step(action)
        self.prev_action = action
        return np.asarray(targets, dtype=np.float64)[0]

    def torques(self, targets: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The PD law τ = kp (q* − q) − kd q̇ clipped to each motor's envelope τ_max(|q̇|) (N·m), shape (12,)."""
        tau = self.kp * (np.asarray(targets, dtype=np.float64)[None] - q[None]) - self.kd * qd[None]
        lim = self.bank.max_torque(qd[None])
        tau = np.clip(tau, -lim, lim)
        return np.nan_to_num(tau, nan=0.0, posinf=0.0, neginf=0.0)[0]

    # ----- a complete rollout in plain MuJoCo -----
    def rollout(self, xml_path: str | Path, seconds: float | None = None, settle_seconds: float | None = None,
                record_every: int | None = None, stop_on_fall: bool = True) -> dict[str, Any]:
        """Drive ``robot.xml`` in plain MuJoCo from its ``stance`` keyframe for ``settle_seconds`` (default: the
        bundle's, :attr:`settle_seconds`) ``+ seconds`` (default: the bundle's evaluation window,
        :attr:`eval_seconds`) and return the metrics ``glamdring evaluate`` reports, defined as it defines them:
        ``velocity`` (m/s: forward distance while upright over the upright time after settling), ``upright`` (no
        fall), ``first_fall_time`` (s from the start, or None), ``mechanical_power`` (W: Σ max(τ·q̇, 0) over the 12
        joints, sampled at the control rate while upright after settling; ``mean_power`` is the same number),
        ``total_power`` (W, electrical, the motors' power model averaged over the physics substeps),
        ``max_actuator_power`` (W), ``cot`` (electrical, ``total_power / (m g v)``, None at v ≤ 10⁻⁶ m/s),
        ``cot_mechanical``, ``total_mass`` (kg) and ``seconds``. With the defaults it reproduces
        ``glamdring evaluate DIR`` (docs/deploy.md).

        The file's ``position`` actuators are switched to direct torque (gain 1, no bias, no ctrl or force range) so
        the controller's clipped PD torque is applied exactly, as glamdring's backend does.

        :param record_every: also return ``qpos`` (a list of (19,) arrays: the state every this many control steps,
            from the start) for replay or rendering.
        :param stop_on_fall: end at the first fall (the metrics never count past it); False keeps simulating (to
            show the fall in a video).
        """


        seconds = check_api("rollout", "seconds", self.eval_seconds if seconds is None else seconds)
        if settle_seconds is not None:
            settle_seconds = check_api("rollout", "settle_seconds", settle_seconds)
        if record_every is not None:
            record_every = int(check_api("rollout", "record_every", record_every))
        check_mjcf(xml_path, self.joints)
        try:
            model = mujoco.MjModel.from_xml_path(str(xml_path))
        except ValueError as exc:
            raise BundleError(f"{xml_path}: MuJoCo cannot load it ({' '.join(str(exc).split())[:160]})") from None
        nj = self.layout.n_joints
        if model.nu != nj:
            raise BundleError(f"{xml_path}: {model.nu} actuators, expected {nj}")
        model.actuator_gaintype[:] = mujoco.mjtGain.mjGAIN_FIXED
        model.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_NONE
        model.actuator_gainprm[:] = 0.0
        model.actuator_gainprm[:, 0] = 1.0
        model.actuator_biasprm[:] = 0.0
        model.actuator_ctrllimited[:] = 0
        model.actuator_forcelimited[:] = 0  # the envelope clip below is the only torque limit, as in the backend
        data = mujoco.MjData(model)
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stance")
        if key >= 0:
            mujoco.mj_resetDataKeyframe(model, data, key)
        data.ctrl[:] = 0.0
        mujoco.mj_forward(model, data)
        trunk_touch = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, "trunk_touch")
        touch_adr = int(model.sensor_adr[trunk_touch]) if trunk_touch >= 0 else None
        self.reset()
        cfg = self.sim
        substeps = cfg.substeps
        if settle_seconds is None:
            settle_seconds = self.settle_seconds
        steps = int(round((settle_seconds + seconds) / cfg.control_dt))
        settle = int(round(settle_seconds / cfg.control_dt))
        cos_tilt = np.cos(cfg.fall_tilt)
        standing = float(self.robot.standing_height)
        state, pos, _ = mujoco_state(data)
        obs = self.observe(state)
        x0 = x_last = float(pos[0])
        fall_step, up_steps, mech = -1, 0, 0.0
        electrical = np.zeros(nj)
        step_power = np.zeros((1, nj))
        tau_buf, qd_buf = np.zeros((substeps, 1, nj)), np.zeros((substeps, 1, nj))
        frames: list[np.ndarray] = [data.qpos.copy()] if record_every else []
        for t in range(steps):
            targets = self.act(obs)
            t_prev = data.time
            for k in range(substeps):
                q = np.array(data.qpos[7:], dtype=np.float64)
                qd = np.array(data.qvel[6:], dtype=np.float64)
                tau = self.torques(targets, q, qd)
                tau_buf[k, 0], qd_buf[k, 0] = tau, qd
                data.ctrl[:] = tau
                mujoco.mj_step(model, data)
            state, pos, quat = mujoco_state(data)
            trunk_contact = touch_adr is not None and data.sensordata[touch_adr] > 0.0
            with np.errstate(invalid="ignore"):  # the backend's "invalid" rules (an exploding state) are falls too
                ang_w = quat_rotate(quat[None], np.asarray(data.qvel[3:6], dtype=np.float64)[None])[0]
                exploded = (not np.all(np.isfinite(data.qpos)) or not np.all(np.isfinite(data.qvel))
                            or np.abs(state.qd).max() > cfg.explode_speed or np.abs(ang_w).max() > cfg.explode_speed
                            or np.linalg.norm(data.qvel[0:3]) > cfg.explode_lin_speed or data.time < t_prev)
            fallen = (-state.projected_gravity[2] < cos_tilt or pos[2] < cfg.fall_height_fraction * standing
                      or bool(trunk_contact) or bool(exploded))
            if record_every and (t + 1) % record_every == 0:
                frames.append(data.qpos.copy())
            if fallen and fall_step < 0:
                fall_step = t
                if stop_on_fall or not np.all(np.isfinite(data.qpos)):
                    break
            if fall_step < 0:
                if t == settle - 1:
                    x0 = float(pos[0])
                x_last = float(pos[0])
                if t >= settle:  # sampled as evaluation samples them: the last substep's τ, q̇ after the step
                    up_steps += 1
                    mech += float(np.maximum(tau_buf[-1, 0] * state.qd, 0.0).sum())
                    electrical += self.bank.power(tau_buf, qd_buf, step_power)[0]
            obs = self.observe(state)
        up_t = up_steps * cfg.control_dt
        velocity = (x_last - x0) / up_t if up_t > 0 else 0.0
        mass = float(self.robot.total_mass)
        mech_p = mech / max(up_steps, 1)
        p = electrical / max(up_steps, 1)
        total_p = float(p.sum())
        out: dict[str, Any] = {"velocity": velocity, "upright": fall_step < 0,
                               "first_fall_time": None if fall_step < 0 else (fall_step + 1) * cfg.control_dt,
                               "mechanical_power": mech_p, "mean_power": mech_p, "total_power": total_p,
                               "max_actuator_power": float(p.max()), "total_mass": mass,
                               "cot": total_p / (mass * G * velocity) if velocity > 1e-6 else None,
                               "cot_mechanical": mech_p / (mass * G * velocity) if velocity > 1e-6 else None,
                               "seconds": float(seconds)}
        if record_every:
            out["qpos"] = frames
            out["frame_dt"] = record_every * cfg.control_dt
        return out
