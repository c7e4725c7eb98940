"""The training reward of the paper's Eq. (reward), vectorised over envs, and its weights.

    r_t = r_alive + r_vel − w_P·r_power − w_τ·r_effort − w_smooth·r_smooth − r_fall − λ_v(t)·c_v − λ_P(t)·c_P
          − w_tilt·r_tilt − w_yaw·r_yaw

The paper names the terms but gives no weights or exact shapes; every choice below is ours and documented in
``docs/env.md`` § Reward. ``r_alive``, ``r_tilt``, ``r_yaw`` and ``r_lateral`` are our additions (the paper is silent):
docs/calibration.md found that a band reward plus a tilt penalty is what made all bodies of a group stay upright.
"""

from __future__ import annotations

import attrs
import numpy as np


@attrs.frozen
class RewardConfig:
    """Reward weights and shapes. Velocities in m/s, power in W, torques in N·m."""

    velocity_reward: str = attrs.field(default="ramp", validator=attrs.validators.in_(("ramp", "band")))
    """Shape of r_vel. ``"ramp"`` (default, ours): r_vel = max(v, 0)/v_target below the target speed v_target
    (a constant pull upwards from standing still), full reward from v_target to the top of the rewarded band, a
    Gaussian fall-off above it; the default because it keeps pulling a policy upwards from v_min. ``"band"``: full
    reward over [v_min + band_margin, v_min + band_margin + band_width] and a Gaussian fall-off on both sides, flat
    inside the band, so nothing asks for more than v_min. The spec's band stays the feasibility test either way; the
    reward only decides where inside it the policy aims."""
    target_above_min: float = 0.6
    """``"ramp"`` only: v_target = min(v_min + target_above_min, v_max − band_margin) (m/s), i.e. 0.9 m/s on the
    default 0.3–2 m/s spec: between a speed-greedy reward and a narrow low band (docs/calibration.md), it asks for
    speed without rewarding the lunges that topple tall bodies."""
    band_margin: float = 0.05
    """Reward band starts this far above the spec's v_min (m/s) in ``"band"`` mode, and v_target stays this far
    below v_max in ``"ramp"`` mode: a policy rewarded right at a band edge evaluates outside it half of the
    time."""
    band_width: float = 0.5
    """Width of the fully rewarded band (m/s) above its start (v_target in ``"ramp"`` mode), capped by
    v_max − band_margin: wide enough that every body of a group finds a stable speed in it, at far less power than a
    speed-greedy reward (docs/calibration.md)."""
    band_sigma: float = 0.25
    """Gaussian fall-off (m/s) of r_vel outside the rewarded band: r_vel = exp(−(d/σ)²), d = distance to it."""
    w_vel: float = 1.0
    """Scale of r_vel (reward per control step inside the band)."""
    w_power: float = 0.3
    """w_P: weight of r_power = mean per-actuator electrical power / P_max (dimensionless)."""
    w_power_cot: float = 1.0
    """w_P of a design search whose objective is ``cot`` (``[search] reward = "objective"``, ours): above the target
    speed r_vel is flat, so r_power is what tells two in-band gaits apart and must be worth more than a few
    hundredths per step, while a gait at a fifth of P_max per actuator still keeps most of r_vel (docs/env.md)."""
    w_effort: float = 0.05
    """w_τ: weight of r_effort = mean over joints of (τ/τ_stall)²."""
    w_smooth: float = 0.05
    """w_smooth: weight of r_smooth = mean squared change of the action (actions in [−1, 1])."""
    w_increment: float = 0.0
    """Our addition, off by default: weight of r_increment = mean a² of the *sampled* action. The env only sees
    the sampled action, so the penalty taxes the exploration noise itself (it shrinks σ when ``ent_coef`` = 0)
    rather than the policy's drift; off because the parameter observations relative to their start value
    (docs/cpg.md) already let a policy hold a limit cycle. Set it > 0 to penalise the sampled action."""
    fall_penalty: float = 50.0
    """r_fall: one-off penalty on the control step an env falls. A fall already forfeits the discounted future
    reward (at most ≈ 1/(1 − γ) = 200 control steps of reward at the default γ = 0.995, less near the end of an
    episode), which alone does not keep a policy from lunging for speed and falling; 50 (docs/calibration.md's value)
    on top makes a fall cost more than a lunge gains."""
    lambda_v_final: float = 1.0
    """Final λ_v: weight of c_v = distance (m/s) of the smoothed velocity outside the spec band [v_min, v_max]."""
    lambda_p_final: float = 1.0
    """Final λ_P: weight of c_P = Σ_j max(0, P_j − P_max)/P_max over the 12 actuators (smoothed power)."""
    ramp_fraction: float = 0.5
    """λ_v and λ_P ramp linearly from 0 to their final value over this fraction of training (the paper: ramped so
    they do not dominate early exploration)."""
    alive_bonus: float = 0.5
    """Our addition: reward per control step while upright. The paper's terms are all penalties but r_vel, and
    with the ramped violation penalties a slow-but-upright step can score below zero, which makes falling early
    the better deal. A positive floor keeps survival worth more than any penalty mix; it equals a fall penalty
    proportional to the remaining episode."""
    violation_delay: float = 1.5
    """Seconds after a reset before c_v applies: the velocity moving average starts at 0 and needs about three
    time constants to reflect the gait's mean velocity."""
    w_tilt: float = 0.5
    """Our addition: weight of r_tilt = |projected gravity xy|² (0 upright, 1 lying on the side)."""
    w_yaw: float = 0.05
    """Our addition: weight of r_yaw = yaw rate² (rad²/s²); keeps the walk straight."""
    w_lateral: float = 0.5
    """Our addition: weight of r_lateral = lateral body velocity² (m²/s²)."""
    smoothing_tau: float = 0.5
    """Time constant (s) of the exponential moving averages of velocity and power used by c_v, c_P: the
    constraints are on *mean* velocity and *time-averaged* power, not instantaneous values."""


@attrs.frozen
class Band:
    """The spec's velocity band and power budget as the reward sees them."""

    v_min: float
    v_max: float
    p_max: float

    def reward_band(self, cfg: RewardConfig) -> tuple[float, float]:
        """The fully rewarded velocity interval (m/s) inside [v_min, v_max]."""
        if cfg.velocity_reward == "ramp":
            lo = min(self.v_min + cfg.target_above_min, self.v_max - cfg.band_margin)
            if lo <= self.v_min:  # a band narrower than the margin: aim at its middle
                lo = 0.5 * (self.v_min + self.v_max)
        else:
            lo = min(self.v_min + cfg.band_margin, 0.5 * (self.v_min + self.v_max))
        hi = max(lo, min(lo + cfg.band_width, self.v_max - cfg.band_margin))
        return lo, hi

    def target_velocity(self, cfg: RewardConfig) -> float:
        """The speed (m/s) from which r_vel pays in full: v_target in ``"ramp"`` mode, the band start otherwise."""
        return self.reward_band(cfg)[0]


def compute_reward(
    cfg: RewardConfig,
    band: Band,
    *,
    v_forward: np.ndarray,
    v_forward_avg: np.ndarray,
    v_lateral: np.ndarray,
    yaw_rate: np.ndarray,
    projected_gravity: np.ndarray,
    power: np.ndarray,
    power_avg: np.ndarray,
    tau_rel: np.ndarray,
    action: np.ndarray,
    prev_action: np.ndarray,
    fallen: np.ndarray,
    elapsed: np.ndarray | None = None,
    lambda_v: float,
    lambda_p: float,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Per-env reward and its terms (``reward_*`` keys, for logging).

    :param v_forward: forward (world x) velocity this control step, m/s, shape (n,).
    :param v_forward_avg: its exponential moving average, m/s.
    :param v_lateral: lateral body velocity, m/s. :param yaw_rate: rad/s.
    :param projected_gravity: gravity direction in the body frame, (n, 3).
    :param power: electrical power per actuator this step, W, (n, 12); ``power_avg`` its moving average.
    :param tau_rel: applied torque / stall torque per joint, (n, 12).
    :param action, prev_action: policy actions in [−1, 1], (n, a).
    :param fallen: bool (n,). :param elapsed: seconds since each env's reset (gates c_v).
    :param lambda_v, lambda_p: current ramped constraint weights.
    """
    lo, hi = band.reward_band(cfg)
    dist = np.maximum(lo - v_forward, 0.0) + np.maximum(v_forward - hi, 0.0)
    r_vel = cfg.w_vel * np.exp(-((dist / cfg.band_sigma) ** 2))
    if cfg.velocity_reward == "ramp":
        r_vel = np.where(v_forward < lo, cfg.w_vel * np.maximum(v_forward, 0.0) / max(lo, 1e-6), r_vel)
    r_power = power.mean(axis=1) / band.p_max
    r_effort = (tau_rel**2).mean(axis=1)
    r_smooth = ((action - prev_action) ** 2).mean(axis=1)
    r_fall = cfg.fall_penalty * fallen.astype(np.float64)
    c_v = np.maximum(band.v_min - v_forward_avg, 0.0) + np.maximum(v_forward_avg - band.v_max, 0.0)
    if elapsed is not None:
        c_v = np.where(elapsed >= cfg.violation_delay, c_v, 0.0)
    c_p = (np.maximum(power_avg - band.p_max, 0.0) / band.p_max).sum(axis=1)
    r_tilt = (projected_gravity[:, :2] ** 2).sum(axis=1)
    r_yaw = yaw_rate**2
    r_lat = v_lateral**2
    terms = {
        "reward_alive": cfg.alive_bonus * (~fallen).astype(np.float64),
        "reward_vel": r_vel,
        "reward_power": -cfg.w_power * r_power,
        "reward_effort": -cfg.w_effort * r_effort,
        "reward_smooth": -cfg.w_smooth * r_smooth,
        "reward_increment": -cfg.w_increment * (action**2).mean(axis=1),
        "reward_fall": -r_fall,
        "reward_velocity_violation": -lambda_v * c_v,
        "reward_power_violation": -lambda_p * c_p,
        "reward_tilt": -cfg.w_tilt * r_tilt,
        "reward_yaw": -cfg.w_yaw * r_yaw,
        "reward_lateral": -cfg.w_lateral * r_lat,
    }
    total = np.zeros_like(r_vel)
    for v in terms.values():
        total += v
    return total, terms
