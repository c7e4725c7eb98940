"""Post-training evaluation rollouts (Algorithm 1 line 16, ``LogEnvelope``).

One deterministic rollout per variant: a settling period, then ``eval_seconds`` of walking. Logged per variant:
mean forward velocity *while upright* (docs/calibration.md: counting velocity across fall-and-reset hides falls), upright
flag and first-fall time, per-actuator time-averaged electrical power, CoT = P/(m_tot·g·v̄), per-joint-type
operating points (|q̇|, max|τ|) binned over speed, and the time-averaged CPG phase matrix and parameters.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import attrs
import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from glamdring_core.base.layout import JointLayout
from glamdring_core.env.controller import ANGULAR_PARAMS
from glamdring_core.env.gaits import time_averaged_phase_matrix_of_phases
from glamdring_core.env.observation import DEFAULT_CONTROLLER
from glamdring_core.env.reward import Band, RewardConfig
from glamdring_core.env.vec_env import CPGVecEnv, EnvConfig
from glamdring_core.robot.design import G
from glamdring_core.robot.family import default_layout
from glamdring_core.sim.backend import SimConfig, robots_layout

SPEED_BIN = 0.5
"""Width (rad/s) of the joint-speed bins of the logged operating envelope: each bin keeps the max |τ| seen."""


@attrs.frozen
class VariantMetrics:
    """Evaluation of one variant. SI units; powers in W per actuator (time-averaged electrical)."""

    velocity: float
    upright: bool
    upright_fraction: float
    first_fall_time: float | None
    actuator_power: tuple[float, ...]
    max_actuator_power: float
    total_power: float
    cot: float | None
    total_mass: float
    operating_points: dict[str, list[list[float]]]
    cpg: dict[str, Any]
    phases: list[float]
    seconds: float
    mechanical_power: float = 0.0
    """Time-averaged positive mechanical joint power Σ_j max(τ_j·q̇_j, 0) (W, all joints, sampled at the control
    rate while upright): what the paper's CoT counts; ``total_power`` is electrical (with copper loss)."""
    cot_mechanical: float | None = None
    """Mechanical cost of transport ``mechanical_power / (m g v̄)`` (comparable with the paper's 0.17–0.40);
    ``cot`` is the electrical one, which feasibility and the objectives use."""
    joint_stats: dict[str, list[float]] | None = None
    """Per actuator (n_joints, leg-major) time averages while upright, sampled at the control rate: ``tau_sq`` mean τ²
    (N²·m²), ``mech_pos`` mean max(τ·q̇, 0) (W) and ``mech`` mean τ·q̇ (W). They price the same gait on other motors
    (:mod:`glamdring_core.judge.motor_sets`); None in evaluations written before they were logged."""

    def to_dict(self) -> dict[str, Any]:
        return attrs.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> VariantMetrics:
        d = dict(d)
        d["actuator_power"] = tuple(d["actuator_power"])
        return cls(**d)

    def power_by_joint_type(self, layout: JointLayout | None = None) -> dict[str, float]:
        """Max time-averaged power (W) among the actuators of each joint type (one per leg), for the robot's joint
        ``layout`` (the order of :attr:`actuator_power`; None: the default family's)."""
        layout = default_layout() if layout is None else layout
        p = np.asarray(self.actuator_power, dtype=float)
        if p.shape != (layout.n_joints,):
            raise ValueError(f"actuator_power has {p.size} entries, the layout {layout.n_joints} joints")
        return {j: float(p[layout.columns(j)].max()) for j in layout.joint_types}


def time_mean(samples: np.ndarray, angular: bool = False) -> np.ndarray:
    """Mean over the first axis (time) of ``samples``; ``angular``: the circular mean, the angle (rad, in (−π, π])
    of the mean unit vector, for parameters that wrap at ±π."""
    x = np.asarray(samples, dtype=np.float64)
    if angular:
        return np.angle(np.exp(1j * x).mean(axis=0))
    return x.mean(axis=0)


def bin_operating_points(qd_abs: np.ndarray, tau_abs: np.ndarray, bin_width: float = SPEED_BIN) -> list[list[float]]:
    """(|q̇|, |τ|) samples → per speed bin [bin upper edge speed, max |τ|] (conservative: the bin's top speed)."""
    if qd_abs.size == 0:
        return []
    idx = np.floor(qd_abs / bin_width).astype(np.int64)
    out = []
    for b in np.unique(idx):
        sel = idx == b
        out.append([float(min(qd_abs[sel].max(), (b + 1) * bin_width)), float(tau_abs[sel].max())])
    return out


def sustained_points(qd_abs: np.ndarray, tau_abs: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """(|q̇|, |τ|) time series (T, …) → the torque held over every ``window`` consecutive samples (the sliding
    minimum of |τ|) paired with the fastest speed in that window (the sliding maximum of |q̇|, the conservative
    side of a torque–speed envelope): a spike shorter than ``window`` samples is not an operating point. NaN
    samples (after a fall) make their windows NaN. ``window`` = 1 returns the series unchanged."""

    if window <= 1 or tau_abs.shape[0] == 0:
        return qd_abs, tau_abs
    w = min(int(window), tau_abs.shape[0])
    bad = ~(np.isfinite(tau_abs) & np.isfinite(qd_abs))
    t = minimum_filter1d(np.where(bad, -np.inf, tau_abs), w, axis=0, mode="nearest")
    q = maximum_filter1d(np.where(bad, np.inf, qd_abs), w, axis=0, mode="nearest")
    nan = ~np.isfinite(t) | ~np.isfinite(q)
    return np.where(nan, np.nan, q), np.where(nan, np.nan, t)


def policy_actions(policy, obs: np.ndarray) -> np.ndarray:
    """Deterministic actions of an SB3 policy (or model) for a batch of observations."""
    actions, _ = policy.predict(obs, deterministic=True)
    return np.asarray(actions, dtype=np.float64)


def evaluate_variants(robots: Sequence[Any], policy, band: Band, **options: Any) -> list[VariantMetrics]:
    """Roll out ``policy`` once on each robot (one env per robot) and return their :class:`VariantMetrics`.

    Keyword options (all optional): ``eval_seconds`` (10), ``settle_seconds`` (1), ``backend`` ("mujoco"),
    ``bounds``, ``seed`` (0), ``physics_dt`` (0.005 s), ``control_dt`` (0.01 s), ``zero_action`` (ignore the
    policy and hold the CPG's initial parameters: the zero-increment baseline), ``action_mode`` (the
    controller's action mode the policy was trained with, ``TrainingConfig.action_mode``), ``controller`` (the
    registered controller family, :data:`~glamdring_core.env.observation.DEFAULT_CONTROLLER`), ``init_phases`` (the
    controller's start pattern), ``friction`` (ground friction coefficient, 1.0), ``terrain`` (the ground,
    :class:`~glamdring_core.sim.terrain.Terrain`; None: flat), ``excursion_seconds`` (envelope excursions this
    short are not operating points, :func:`sustained_points`; 0) and ``disturbance`` (an object
    whose ``observe(obs)`` and ``act(actions)`` return what the policy sees and what the robot gets, and whose
    ``before_step(env, t)`` may push the robots: :mod:`glamdring_core.verify.robustness`).
    """
    return _rollout(robots, policy, band, trace=False, **options)[0]


def evaluate_with_trace(robots: Sequence[Any], policy, band: Band,
                        **options: Any) -> tuple[list[VariantMetrics], dict[str, Any]]:
    """:func:`evaluate_variants` that also returns time series for plots: base ``x`` (m), ``contacts``, the
    controller's ``leg_phases`` (rad), joint ``targets`` (rad), ``settle_steps`` and ``dt`` (s)."""
    results, trace = _rollout(robots, policy, band, trace=True, **options)
    assert trace is not None
    return results, trace


def _rollout(robots: Sequence[Any], policy, band: Band, *, trace: bool, eval_seconds: float = 10.0,
             settle_seconds: float = 1.0, backend: str = "mujoco", bounds=None, seed: int = 0,
             physics_dt: float = 0.005, control_dt: float = 0.01, zero_action: bool = False,
             action_mode: str = "increment", controller: str = DEFAULT_CONTROLLER,
             init_phases: tuple[float, ...] | None = None, friction: float = 1.0,
             disturbance: Any = None, terrain: Any = None,
             excursion_seconds: float = 0.0) -> tuple[list[VariantMetrics], dict[str, Any] | None]:

    n, layout = len(robots), robots_layout(robots)
    nj, nl = layout.n_joints, layout.n_legs
    total_s = settle_seconds + eval_seconds
    env_cfg = EnvConfig(episode_seconds=total_s + 1.0, backend=backend, action_mode=action_mode,
                        init_joint_noise=0.0, randomize_phases=False, controller=controller,
                        init_phases=init_phases)
    env = CPGVecEnv(list(robots), n, band, RewardConfig(), env_cfg,
                    SimConfig(physics_dt=physics_dt, control_dt=control_dt, friction=friction, terrain=terrain),
                    bounds=bounds, seed=seed)
    obs = env.reset()
    steps = int(round(total_s / control_dt))
    settle = int(round(settle_seconds / control_dt))
    alive = np.ones(n, bool)
    fall_step = np.full(n, -1)
    x0 = np.zeros(n)
    x_last = env.state.base_pos[:, 0].copy()
    up_steps = np.zeros(n)
    power_sum = np.zeros((n, nj))
    mech_sum = np.zeros(n)
    tau_sq_sum = np.zeros((n, nj))
    mech_pos_sum = np.zeros((n, nj))
    mech_joint_sum = np.zeros((n, nj))
    qd_hist, tau_hist, phase_hist, xs, targets_hist, contacts = [], [], [], [], [], []
    param_hist: dict[str, list[np.ndarray]] = {}
    for t in range(steps):
        if disturbance is not None:
            obs = disturbance.observe(obs)
        act = np.zeros((n, env.action_dim)) if zero_action else policy_actions(policy, obs)
        if disturbance is not None:
            act = disturbance.act(act)
            disturbance.before_step(env, t)
        env.step_async(act)
        obs, _, dones, _ = env.step_wait()
        s = env.state
        fell = dones & alive  # any done inside the window is a fall (time-out is beyond the window)
        if fell.any():
            fall_step[fell] = t
            alive &= ~fell
        if t == settle - 1:
            x0 = s.base_pos[:, 0].copy()
        x_last = np.where(alive, s.base_pos[:, 0], x_last)
        if t >= settle:
            up_steps += alive
            power_sum += np.where(alive[:, None], s.power, 0.0)
            mech_sum += np.where(alive, np.clip(s.tau * s.qd, 0.0, None).sum(axis=1), 0.0)
            tau_qd = s.tau * s.qd
            tau_sq_sum += np.where(alive[:, None], s.tau * s.tau, 0.0)
            mech_pos_sum += np.where(alive[:, None], np.clip(tau_qd, 0.0, None), 0.0)
            mech_joint_sum += np.where(alive[:, None], tau_qd, 0.0)
            qd_hist.append(np.where(alive[:, None], np.abs(s.qd), np.nan))
            tau_hist.append(np.where(alive[:, None], np.abs(s.tau), np.nan))
            phase_hist.append(np.asarray(env.cpg.leg_phases(), dtype=np.float64).copy())
            for k, v in env.cpg.params().items():
                param_hist.setdefault(k, []).append(np.asarray(v, dtype=np.float64).copy())
        if trace:
            xs.append(s.base_pos[:, 0].copy())
            targets_hist.append(env.joint_targets.copy())
            contacts.append(s.foot_contact.copy())
    env.close()
    qd = np.stack(qd_hist) if qd_hist else np.zeros((0, n, nj))
    tau = np.stack(tau_hist) if tau_hist else np.zeros((0, n, nj))
    phases = np.stack(phase_hist) if phase_hist else np.zeros((0, n, nl))
    angular = set(getattr(env.cpg, ANGULAR_PARAMS, ()))
    if excursion_seconds > 0:
        qd, tau = sustained_points(qd, tau, int(excursion_seconds / control_dt + 1e-9) + 1)
    results = []
    for i, robot in enumerate(robots):
        up_t = up_steps[i] * control_dt
        v = float((x_last[i] - x0[i]) / up_t) if up_t > 0 else 0.0
        p = power_sum[i] / max(up_steps[i], 1)
        total_p = float(p.sum())
        mech_p = float(mech_sum[i] / max(up_steps[i], 1))
        mass = float(robot.total_mass)
        upright = bool(fall_step[i] < 0)
        points = {}
        for jt in layout.joint_types:
            cols = layout.columns(jt)
            a = qd[:, i, cols].ravel()
            b = tau[:, i, cols].ravel()
            ok = np.isfinite(a) & np.isfinite(b)
            points[jt] = bin_operating_points(a[ok], b[ok])
        valid_t = np.isfinite(qd[:, i, 0]) if qd.shape[0] else np.zeros(0, bool)
        phi = time_averaged_phase_matrix_of_phases(phases[valid_t, i]) if valid_t.any() else np.zeros((nl, nl))
        cpg = {k: time_mean(np.stack(vs)[valid_t, i], k in angular).tolist() if valid_t.any()
               else np.stack(vs)[0, i].tolist() for k, vs in param_hist.items()}
        results.append(VariantMetrics(
            velocity=v, upright=upright, upright_fraction=float(up_steps[i] / max(steps - settle, 1)),
            first_fall_time=None if upright else float((fall_step[i] + 1) * control_dt), actuator_power=tuple(map(float, p)),
            max_actuator_power=float(p.max()), total_power=total_p,
            cot=float(total_p / (mass * G * v)) if v > 1e-6 else None, total_mass=mass, operating_points=points,
            cpg=cpg, phases=[float(x) for x in np.asarray(phi)[0]], seconds=float(eval_seconds),
            mechanical_power=mech_p, cot_mechanical=float(mech_p / (mass * G * v)) if v > 1e-6 else None,
            joint_stats={key: [float(x) for x in acc[i] / max(up_steps[i], 1)]
                         for key, acc in (("tau_sq", tau_sq_sum), ("mech_pos", mech_pos_sum),
                                          ("mech", mech_joint_sum))},
        ))
    if trace:
        return results, {"x": np.stack(xs), "contacts": np.stack(contacts), "settle_steps": settle,
                         "leg_phases": phases, "targets": np.stack(targets_hist), "dt": control_dt}
    return results, None
