"""Torch-free pieces of the CPG environment: its configuration, the observation layout and how it is filled.

:mod:`glamdring_core.env.vec_env` (the SB3 ``VecEnv`` used in training) and :mod:`glamdring_core.bundle.deploy` (the controller that
runs a bundle in plain MuJoCo, without torch or stable-baselines3) both build the policy's observation here, so the
two agree number for number.

Observation (float32, documented in ``docs/env.md``), in order:

====================  ====  ==========================================================
oscillator state        8   x_i, y_i of the four Hopf oscillators
CPG phases             12   cos φ, sin φ of the 6 free phase offsets
CPG parameters          8   ω, μ, s (3), b (3) relative to their start, in units of 50 full-action increments
joint positions        12   q − stance pose (rad)
joint velocities       12   q̇ · 0.1 (rad/s scaled)
base linear velocity    3   body frame (m/s)
base angular velocity   3   body frame (rad/s) · 0.25
projected gravity       3   gravity direction in the body frame
previous action        14   last policy action in [−1, 1]
link lengths            2   (l_upper, l_lower) normalised to [−1, 1] over the link bounds
====================  ====  ==========================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import attrs
import numpy as np

from glamdring_core.env.controller import INITIAL_GAIT_HOOK
from glamdring_core.extend import registry as plugins
from glamdring_core.sim.backend import robots_layout

#: Scale of the joint velocities in the observation (rad/s → observation units).
QD_SCALE = 0.1
#: Scale of the base angular velocity in the observation.
ANG_VEL_SCALE = 0.25
#: Observation entries are clipped to ± this after NaN → 0 and ±inf → ±this.
OBS_CLIP = 10.0
#: Observation blocks after the controller's own state, in order, with their sizes (the action block has the
#: controller's ``action_dim`` entries).
OBS_BLOCKS: tuple[tuple[str, int | str], ...] = (
    ("controller", "obs_dim"), ("joint_positions", 12), ("joint_velocities", 12), ("base_linear_velocity", 3),
    ("base_angular_velocity", 3), ("projected_gravity", 3), ("previous_action", "action_dim"), ("link_lengths", 2))
#: The controller family a spec, an env or a bundle that names none uses (the paper's Hopf CPG).
DEFAULT_CONTROLLER = "hopf"


@attrs.frozen
class EnvConfig:
    """Episode and initial-state settings of the training env."""

    episode_seconds: float = 20.0
    """Episode length (s) before a time-out (truncation); training sets it from ``TrainingConfig.episode_seconds``
    (the same 20 s default), evaluation to its settle + evaluation window."""
    init_joint_noise: float = 0.05
    """Uniform perturbation (rad) of the initial joint angles around the stance pose."""
    randomize_phases: bool = True
    """Perturb the initial oscillator phases and radii at every reset (by the controller's own
    ``init_phase_noise``/``init_radius_noise``); evaluations turn it off so they are deterministic."""
    backend: str = "mujoco"
    controller: str = DEFAULT_CONTROLLER
    action_mode: str = "increment"
    """The controller's action mode (``TrainingConfig.action_mode``); passed to the controller when not the
    paper's ``"increment"``."""
    init_stroke: float = 0.06
    """Initial foot stroke amplitude (m) of the zero-increment CPG: the initial joint-map scales are
    ``s_hp = s_k = init_stroke / (r₀ · h)`` with h the variant's hip-to-foot stance height and r₀ ≈ √(μ + 3k/α) the
    locked oscillator radius, so every body starts with the same foot excursion instead of the same joint angle.
    0.06 m is the largest stroke that keeps bodies from the shortest to the longest upright and stepping forward
    (the sweep is in docs/cpg.md). The paper gives no initial scales."""
    init_omega: float | None = 10.0
    """Initial CPG frequency ω (rad/s) in training; ``None`` keeps the controller's default (the paper's 5 rad/s).
    A deviation from the paper's initial value: at ω = 5 rad/s (a 0.8 Hz trot) the zero-increment gait walks too
    slowly for PPO on a CPU budget to reach the default band's 0.3 m/s, while from 10 rad/s (docs/calibration.md's
    start too) it does (docs/env.md)."""
    init_phases: tuple[float, ...] | None = attrs.field(
        default=None, converter=lambda v: None if v is None else tuple(float(x) for x in v))
    """Relative phases (cycles behind the first leg, one per leg) the controller's phase offsets start from, passed
    as its ``initial_phases`` option (``[controller] init_gait``); None: the controller's own start (Hopf: trot)."""
    randomization: Any = None
    """A :class:`glamdring_core.verify.robustness.RandomizationRanges` whose per-step disturbances (PD gains, latency,
    observation noise, pushes) every training episode draws (``TrainingConfig.randomize``); None: nominal worlds."""


def link_bounds_normaliser(bounds: tuple[tuple[float, float], tuple[float, float]] | None):
    """(l_u, l_l) m → [−1, 1]² over the link bounds (identity-ish default box [0.1, 0.6] when bounds are None)."""
    (ulo, uhi), (llo, lhi) = bounds or ((0.1, 0.6), (0.1, 0.6))

    def norm(lu: float, ll: float) -> tuple[float, float]:
        return (2 * (lu - ulo) / max(uhi - ulo, 1e-9) - 1, 2 * (ll - llo) / max(lhi - llo, 1e-9) - 1)

    return norm


def observation_dim(controller_obs_dim: int, action_dim: int) -> int:
    """Entries of one env's observation: the controller's own state plus the blocks of :data:`OBS_BLOCKS`."""
    last = observation_layout(controller_obs_dim, action_dim)[-1]
    return int(last["start"] + last["size"])


def observation_layout(controller_obs_dim: int, action_dim: int) -> list[dict[str, Any]]:
    """The observation blocks with their ``start`` index and ``size`` (what ``policy.onnx``'s metadata records)."""
    layout, start = [], 0
    for name, size in OBS_BLOCKS:
        n = controller_obs_dim if size == "obs_dim" else action_dim if size == "action_dim" else int(size)
        layout.append({"name": name, "start": start, "size": n})
        start += n
    return layout


def fill_observation(out: np.ndarray, controller_obs: np.ndarray, q_rel: np.ndarray, qd: np.ndarray,
                     base_lin_vel: np.ndarray, base_ang_vel: np.ndarray, projected_gravity: np.ndarray,
                     prev_action: np.ndarray, links: np.ndarray) -> np.ndarray:
    """Write the observation (n, obs_dim) float32 into ``out`` in the order of :data:`OBS_BLOCKS`: the controller's
    own state, q − stance (rad), q̇·:data:`QD_SCALE`, base linear velocity (m/s, body frame), base angular velocity
    (rad/s, body frame)·:data:`ANG_VEL_SCALE`, projected gravity, the previous action and the normalised link
    lengths; NaN → 0, then clipped to ±:data:`OBS_CLIP`."""
    c = controller_obs.shape[1]
    out[:, :c] = controller_obs
    i = c
    for block in (q_rel, qd * QD_SCALE, base_lin_vel, base_ang_vel * ANG_VEL_SCALE, projected_gravity, prev_action):
        out[:, i:i + block.shape[1]] = block
        i += block.shape[1]
    out[:, i:i + 2] = links
    np.nan_to_num(out, copy=False, nan=0.0, posinf=OBS_CLIP, neginf=-OBS_CLIP)
    np.clip(out, -OBS_CLIP, OBS_CLIP, out=out)
    return out


def make_controller(robots: Sequence[Any], env: EnvConfig) -> tuple[Any, np.ndarray]:
    """The controller of a batch, one env per robot: ``env.controller``'s family in ``env.action_mode`` over each
    robot's stance and joint limits, started from the initial gait ``env.init_stroke``/``env.init_omega`` (the
    controller's optional ``set_initial_gait``, :data:`glamdring_core.env.controller.INITIAL_GAIT_HOOK`) with each
    robot's stance height. Returns (controller, stance pose (n, 12) rad). The one setup the training and
    evaluation env (:class:`glamdring_core.env.vec_env.CPGVecEnv`) and the deploy controller
    (:class:`glamdring_core.bundle.deploy.Controller`) both use."""

    layout = robots_layout(robots)
    stance = np.array([list(r.stance) for r in robots], dtype=np.float64)
    low = np.array([[lim[0] for lim in layout.leg_values(r.joint_limits)] for r in robots])
    high = np.array([[lim[1] for lim in layout.leg_values(r.joint_limits)] for r in robots])
    options: dict[str, Any] = {} if env.action_mode == "increment" else {"action_mode": env.action_mode}
    if env.init_phases is not None:
        options["initial_phases"] = tuple(env.init_phases)
    ctrl = plugins.registry("controller").get(env.controller)(len(robots), stance, low, high, **options)
    set_initial_gait = getattr(ctrl, INITIAL_GAIT_HOOK, None)
    if set_initial_gait is not None:
        set_initial_gait(env.init_stroke, np.array([r.stance_height for r in robots]), env.init_omega)
    return ctrl, np.tile(stance, (1, layout.n_legs))
