"""Configuration and parameter layout of the Hopf CPG.

Values marked *paper* come from the paper's Table "CPG parameters"; every other constant is a choice of ours,
documented here and in ``docs/cpg.md``.
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from glamdring_core.env.gaits import GAIT_NAMES

#: Number of oscillators (one per leg, FL, FR, RL, RR).
N_OSC = 4

#: Action / packed-parameter layout (the paper's Eq. action_out):
#: (Δω, Δμ, Δφ01, Δφ02, Δφ03, Δφ12, Δφ13, Δφ23, Δs_hr, Δb_hr, Δs_hp, Δb_hp, Δs_k, Δb_k).
ACTION_NAMES: tuple[str, ...] = (
    "omega", "mu", "phi01", "phi02", "phi03", "phi12", "phi13", "phi23",
    "s_hr", "b_hr", "s_hp", "b_hp", "s_k", "b_k",
)
ACTION_DIM = len(ACTION_NAMES)
I_OMEGA = 0
I_MU = 1
I_PHI = np.arange(2, 8)
I_S = np.array([8, 10, 12])  # s_hr, s_hp, s_k
I_B = np.array([9, 11, 13])  # b_hr, b_hp, b_k
#: Observation: x (4), y (4), cos φ (6), sin φ (6), then the non-phase parameters relative to their start value in
#: units of ``HopfConfig.obs_spread_increments`` full-action increments, in the order ω, μ, s(3), b(3).
OBS_PARAM_ORDER = np.concatenate([[I_OMEGA, I_MU], I_S, I_B])
OBS_DIM = 2 * N_OSC + 2 * len(I_PHI) + len(OBS_PARAM_ORDER)

#: Hip-roll sign per leg (FL, FR, RL, RR): the whole θ_hr of the right legs is mirrored so that a shared
#: positive offset b_hr abducts (moves the foot outward) on both sides. Hip-roll axis is +x, so a positive
#: angle moves the foot to +y (left): outward for a left leg, inward for a right leg.
HIP_ROLL_SIGN = np.array([1.0, -1.0, 1.0, -1.0])


def _in(lo: float, hi: float):
    def check(inst, attribute, value):
        if not lo <= value <= hi:
            raise ValueError(f"HopfConfig.{attribute.name} = {value!r}: allowed [{lo}, {hi}]")

    return check


def _range(inst, attribute, value):
    if len(value) != 2 or not value[0] < value[1]:
        raise ValueError(f"HopfConfig.{attribute.name} = {value!r}: need (low, high) with low < high")


@attrs.frozen
class HopfConfig:
    """Constants and initial values of the Hopf CPG (rad, rad/s, s; amplitudes dimensionless)."""

    alpha: float = attrs.field(default=10.0, validator=_in(1e-6, 1e3))
    """Hopf convergence rate α (1/s). *Paper*: 10, fixed."""
    coupling: float = attrs.field(default=1.0, validator=_in(0.0, 1e3))
    """Coupling gain k (1/s). *Paper*: 1, fixed."""
    omega_range: tuple[float, float] = attrs.field(default=(1.0, 15.0), validator=_range)
    """Range of the angular frequency ω (rad/s). *Paper*: [1, 15]."""
    omega_init: float = 5.0
    """Initial ω (rad/s). *Paper*: 5."""
    mu_range: tuple[float, float] = attrs.field(default=(0.1, 4.0), validator=_range)
    """Range of the squared amplitude μ. *Paper*: [0.1, 4]."""
    mu_init: float = 1.0
    """Initial μ. *Paper*: 1."""
    scale_range: tuple[float, float] = attrs.field(default=(-1.5, 1.5), validator=_range)
    """Range of the joint-map scales s_hr, s_hp, s_k (rad per unit oscillator state). *Paper*: [−1.5, 1.5]."""
    init_gait: str = attrs.field(default="trot", validator=attrs.validators.in_(GAIT_NAMES))
    """Canonical gait whose phase matrix initialises φ. *Paper*: trot."""
    init_s_hr: float = attrs.field(default=0.0, validator=_in(-1.5, 1.5))
    """Initial hip-roll scale (rad/unit). Ours: 0 (no lateral sway; the paper gives no initial scales)."""
    init_s_hp: float = attrs.field(default=0.25, validator=_in(-1.5, 1.5))
    """Initial hip-pitch scale (rad/unit) of a stand-alone controller. Ours: 0.25 → ±0.29 rad of hip swing on the
    μ = 1 trot cycle (radius 1.14, see docs/cpg.md), a moderate stride for a mid-size leg. The training env replaces
    it per body from a foot-stroke amplitude (``EnvConfig.init_stroke``), because a fixed joint-angle amplitude suits
    only one leg length."""
    init_s_k: float = attrs.field(default=0.35, validator=_in(-1.5, 1.5))
    """Initial knee scale (rad/unit) of a stand-alone controller. Ours: 0.35, the same sign as ``init_s_hp`` so the
    knee flexes while the leg swings forward (the opposite sign walks backwards, docs/cpg.md § knee sign). The
    training env replaces it per body, as ``init_s_hp``."""
    increment_fraction: float = attrs.field(default=0.005, validator=_in(1e-6, 1.0))
    """Largest change of each parameter per control step, as a fraction of its range (|a| = 1 moves it by
    this much). Ours: 0.5 %, small enough that the policy does not run the parameters to their range limits
    (docs/calibration.md)."""
    increment_scale: float = attrs.field(default=0.002, validator=_in(1e-6, 1.0))
    """Largest change of each joint-map scale s per control step (rad/unit). Ours: 0.002, i.e. 0.2 rad/unit per
    second of full action. The range of s is 3 rad/unit but the useful values are 0.05–0.5, so a range-fraction
    step would let exploration noise random-walk s far enough in a few seconds to topple tall bodies."""
    increment_offset: float = attrs.field(default=0.005, validator=_in(1e-6, 1.0))
    """Largest change of each joint-map offset b per control step (rad). Ours: 0.005 rad (0.5 rad/s at full
    action): a range fraction (0.02 rad for the 4 rad hip-pitch range) would let exploration noise drift the stance
    posture far enough in a few seconds to make bodies fall."""
    euler_dt: float = attrs.field(default=0.01, validator=_in(1e-5, 0.05))
    """Largest forward-Euler step (s). *Paper*: 100 Hz. A control period ``dt`` longer than this is split
    into equal substeps."""
    init_phase_noise: float = attrs.field(default=0.05, validator=_in(0.0, math.pi))
    """Std (rad) of the random phase perturbation of each oscillator at reset when an rng is given. Ours."""
    init_radius_noise: float = attrs.field(default=0.02, validator=_in(0.0, 0.5))
    """Std (fraction of the radius) of the random radius perturbation at reset when an rng is given. Ours."""
    init_param_noise: float = attrs.field(default=0.0, validator=_in(0.0, 1.0))
    """Relative std of a random perturbation of the initial ω, μ and joint-map scales at reset when an rng is given
    (each multiplied by 1 + N(0, σ), then clamped). Ours: it starts episodes away from the initial limit cycle so
    that the policy meets drifted parameters during training and learns to steer them back (docs/env.md)."""
    init_offset_noise: float = attrs.field(default=0.0, validator=_in(0.0, 1.0))
    """Std (rad) of a random perturbation of the initial joint-map offsets b at reset when an rng is given. Ours."""
    obs_spread_increments: float = attrs.field(default=50.0, validator=_in(1.0, 1e6))
    """Observation scale of the non-phase parameters: each is observed as (p − p₀) / (this many full-action
    increments), p₀ its start value. Ours: 50 increments (0.5 s of full action) = 3.5 rad/s of ω, 0.98 of μ,
    0.1 rad/unit of each scale s, 0.25 rad of each offset b — the size of the moves that change a gait, where the
    full parameter ranges are 20–40× wider and squeezed those moves into a few hundredths of the input
    (docs/cpg.md § observation)."""
    action_mode: str = attrs.field(default="increment", validator=attrs.validators.in_(("increment", "target")))
    """How an action moves the parameters. ``"increment"`` (*paper*, default): p ← clamp(p + a · increment).
    ``"target"`` (ours, a documented switch): the action names a target p* = p₀ + a · ``target_spread_increments``
    · increment (clamped to the range; phases wrapped) and the parameter moves toward it by at most one increment
    per step, p ← clamp(p + clip(p* − p, −increment, increment)). Every step is still a bounded increment, but a
    constant action holds a parameter instead of ramping it, so exploration noise jitters the target rather
    than random-walking the gait (docs/cpg.md)."""
    target_spread_increments: float = attrs.field(default=100.0, validator=_in(1.0, 1e6))
    """``"target"`` mode: |a| = 1 names a target this many full increments from the start value (ω ± 7 rad/s,
    μ ± 1.95, φ ± π, s ± 0.2 rad/unit, b ± 0.5 rad). Ours."""
    mirror_right_hip_roll: bool = False
    """Mirror the whole hip-roll target of the right legs (FR, RR) so a shared offset is left/right symmetric.
    Default False: the paper's map, where a shared b_hr shifts all feet sideways together (docs/cpg.md)."""
    clip_targets: bool = True
    """Clip joint targets to the joint limits (the paper does not say; a target beyond a limit is unreachable)."""

    def __attrs_post_init__(self) -> None:
        if not self.omega_range[0] <= self.omega_init <= self.omega_range[1]:
            raise ValueError(f"HopfConfig.omega_init = {self.omega_init!r}: allowed {self.omega_range}")
        if not self.mu_range[0] <= self.mu_init <= self.mu_range[1]:
            raise ValueError(f"HopfConfig.mu_init = {self.mu_init!r}: allowed {self.mu_range}")
        for name in ("init_s_hr", "init_s_hp", "init_s_k"):
            v = getattr(self, name)
            if not self.scale_range[0] <= v <= self.scale_range[1]:
                raise ValueError(f"HopfConfig.{name} = {v!r}: allowed {self.scale_range}")

    @property
    def init_scales(self) -> np.ndarray:
        """Initial (s_hr, s_hp, s_k) in rad/unit."""
        return np.array([self.init_s_hr, self.init_s_hp, self.init_s_k])
