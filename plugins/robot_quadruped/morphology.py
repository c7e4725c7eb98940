"""The morphology design space: trunk, link-length variants, the admissible box 𝓛, admissibility rules, stance pose.

This module owns Algorithm 1 line 2 (``LinkBounds``) and the geometric rules the sampler (line 3) resamples by:

* :class:`Body` — the trunk box (the paper's Go2-proportioned 0.72 × 0.18 × 0.22 m, 7 kg).
* :class:`Morphology` — one variant ``(l_upper, l_lower)`` in m (iterable, so ``lu, ll = morph`` works).
* :func:`compute_link_bounds` — the rectangular box 𝓛 from geometry and statics alone (paper, §Design Space):
  the lower bound keeps the foot clear of the hip gimbal at the deepest knee flexion, the upper bound keeps the
  torque to hold the robot's weight at the horizontal-leg moment arm, plus a leg-swing reserve, under the stall
  torque of the catalogue's strongest actuator, capped at ``0.75 · L_body``.
* :class:`AdmissibilityRules`, :func:`is_admissible`, :func:`admissible_mask` — stance-centering solvable within
  joint limits and segment aspect ratio ≤ 1.27.
* :func:`stance_pose` — the nominal standing pose (feet under the hips), also the CPG's initial joint-map offset.

The derivation, with numbers, is in ``docs/morphology.md``. Every constant below states why it has its value.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from typing import Any, Protocol

import attrs
import numpy as np
from scipy.optimize import brentq

from glamdring_core.base.errors import FieldError, GlamdringError
from glamdring_core.robot.design import Body, EmptyDesignSpaceError, G, LinkBounds, Morphology, stance_angles
from glamdring_robot_quadruped.constants import (
    FOOT_MASS,
    FOOT_RADIUS,
    HIP_GIMBAL_RADIUS,
    HIP_PITCH,
    HIP_PITCH_LIMITS,
    HIP_ROLL,
    KNEE,
    KNEE_LIMITS,
    LINK_LINEAR_DENSITY,
)

# ---------------------------------------------------------------------------------------------------------
# The admissible box 𝓛
# ---------------------------------------------------------------------------------------------------------


class _ActuatorLike(Protocol):
    @property
    def name(self) -> str: ...
    @property
    def stall_torque(self) -> float: ...
    @property
    def mass(self) -> float: ...


class _CatalogLike(Protocol):
    def strongest(self) -> _ActuatorLike: ...


@attrs.frozen
class BoundsConstants:
    """Constants of :func:`compute_link_bounds`. None is given by the paper; each says why it has its value."""

    knee_flexion_limit: float = KNEE_LIMITS[0]
    """Deepest commanded knee flexion (rad): the knee joint limit, Go2's calf limit −2.7227 rad. The CPG's joint
    map can command any angle and the joint limit clamps it, so the limit is the deepest flexion reached."""
    hip_gimbal_radius: float = HIP_GIMBAL_RADIUS
    """In-plane radius of the hip gimbal the foot must clear (m); see :data:`HIP_GIMBAL_RADIUS`."""
    foot_radius: float = FOOT_RADIUS
    """Foot sphere radius (m); see :data:`FOOT_RADIUS`."""
    clearance_margin: float = 0.005
    """Fixed gap (m) between foot surface and hip gimbal at the deepest flexion: 5 mm covers build tolerance and
    the rubber foot's deformation, the paper's "fixed margin"."""
    supporting_legs: int = 4
    """Legs sharing the robot's weight in the statics check. The paper's bound is "from geometry and statics
    alone": a standing robot holds its weight on four feet. Combined with the horizontal-leg arm (2–3× any real
    stance arm) this is already a worst case; 2 legs (trot support) on top would be a double worst case and gives
    0.40 m for the default library, contradicting the paper's box."""
    swing_amplitude: float = 0.3
    """Hip-pitch swing half-amplitude (rad) of the leg-swing reserve: the trot's joint-map scale 0.3 rad/unit at
    μ = 1 (docs/calibration.md's upright zero-increment trot), a typical ±17° quadruped hip swing."""
    swing_frequency: float = 15.0
    """Swing angular frequency (rad/s) of the reserve: the top of the paper's CPG range ω ∈ [1, 15] rad/s, so the
    reserve covers the fastest gait the policy may learn. Peak swing acceleration = amplitude · frequency²."""
    body_length_cap: float = 0.75
    """Upper bound cap as a fraction of the trunk length (the paper: 0.75 · L_body)."""
    gravity: float = G
    """Gravitational acceleration (m/s²)."""
    link_linear_density: float = LINK_LINEAR_DENSITY
    """Link mass per metre (kg/m); see :data:`LINK_LINEAR_DENSITY`."""
    foot_mass: float = FOOT_MASS
    """Foot mass (kg); see :data:`FOOT_MASS`."""
    actuators_per_leg: int = 3
    """Actuators per leg (hip roll, hip pitch, knee), each counted at the strongest catalogue unit's mass: the
    motors are chosen only after training, and the strongest is what the bound assumes can be fitted."""
    n_legs: int = 4
    """Number of legs (quadruped)."""

    @property
    def swing_acceleration(self) -> float:
        """Peak leg-swing angular acceleration (rad/s²) = ``swing_amplitude · swing_frequency²``."""
        return self.swing_amplitude * self.swing_frequency**2


def lower_link_bound(constants: BoundsConstants = BoundsConstants()) -> float:
    """Smallest link length (m) for which the folded foot clears the hip gimbal by the margin.

    At knee angle ``q`` the hip-to-foot distance is ``d² = l_u² + l_l² + 2 l_u l_l cos q``. Over the box
    ``[lo, ∞)²`` it is smallest at the corner ``l_u = l_l = lo`` (``∂d²/∂l_u = 2(l_u + l_l cos q) > 0`` there and
    along both edges), where ``d = 2 lo cos(|q|/2)``. Requiring ``d ≥ r_gimbal + r_foot + margin`` at the deepest
    flexion gives ``lo = (r_gimbal + r_foot + margin) / (2 cos(|q|/2))``.
    """
    q = abs(constants.knee_flexion_limit)
    if not 0 < q < math.pi:
        raise FieldError("<bounds>", "knee_flexion_limit", constants.knee_flexion_limit, "an angle in (−π, 0) rad")
    reach = constants.hip_gimbal_radius + constants.foot_radius + constants.clearance_margin
    return reach / (2.0 * math.cos(q / 2.0))


def estimated_robot_mass(l_upper: float, l_lower: float, body: Body, payload_mass: float, actuator_mass: float,
                         constants: BoundsConstants = BoundsConstants()) -> float:
    """Robot mass (kg) used by the statics: trunk + payload + legs.

    Each leg = ``actuators_per_leg`` actuators of ``actuator_mass`` + two links at ``link_linear_density`` + a foot.
    """
    leg = (constants.actuators_per_leg * actuator_mass
           + constants.link_linear_density * (l_upper + l_lower) + constants.foot_mass)
    return body.mass + payload_mass + constants.n_legs * leg


def swing_inertia_about_hip(l_upper: float, l_lower: float, constants: BoundsConstants = BoundsConstants()) -> float:
    """Inertia (kg·m²) of the straight leg about the hip-pitch axis: thigh rod + shank rod + foot point mass.

    The knee motor sits at the hip (driven through the thigh, Go2 style), so it adds mass but no swing inertia.
    The straight leg is the largest inertia over all knee angles.
    """
    rho = constants.link_linear_density
    m_u, m_l = rho * l_upper, rho * l_lower
    i_thigh = m_u * l_upper**2 / 3.0
    i_shank = m_l * ((l_upper + l_lower / 2.0) ** 2 + l_lower**2 / 12.0)
    i_foot = constants.foot_mass * (l_upper + l_lower) ** 2
    return i_thigh + i_shank + i_foot


def required_hip_torque(l_upper: float, l_lower: float, body: Body, payload_mass: float, actuator_mass: float,
                        constants: BoundsConstants = BoundsConstants()) -> float:
    """Worst-case hip torque (N·m) for these link lengths: static + leg-swing reserve.

    ``τ = (m g / n_support) · (l_u + l_l) + I_swing · α_swing``: a leg's share of the weight at the horizontal,
    straight leg's moment arm, plus the torque that accelerates the straight leg at the peak swing acceleration.
    The hip (pitch or roll) sees the longest arm, so it bounds the knee (arm ``l_l``) as well.
    """
    m = estimated_robot_mass(l_upper, l_lower, body, payload_mass, actuator_mass, constants)
    static = m * constants.gravity / constants.supporting_legs * (l_upper + l_lower)
    dynamic = swing_inertia_about_hip(l_upper, l_lower, constants) * constants.swing_acceleration
    return static + dynamic


def torque_link_bound(body: Body, payload_mass: float, stall_torque: float, actuator_mass: float,
                      constants: BoundsConstants = BoundsConstants()) -> float:
    """Largest link length ``l`` (m) with ``required_hip_torque(l, l) ≤ stall_torque`` (before the body cap).

    The required torque grows with both lengths, so the corner ``l_u = l_l = hi`` is the worst case of the box.
    """
    if not (math.isfinite(stall_torque) and stall_torque > 0):
        raise FieldError("<catalog>", "strongest.stall_torque", stall_torque, "a finite torque > 0 N·m")

    def excess(length: float) -> float:
        return required_hip_torque(length, length, body, payload_mass, actuator_mass, constants) - stall_torque

    hi = 0.1
    while excess(hi) < 0:
        hi *= 2.0
        if hi > 1e3:  # pragma: no cover - a torque that holds a 1 km leg: unphysical input
            raise GlamdringError(f"torque bound does not converge for stall torque {stall_torque} N·m")
    return float(brentq(excess, 0.0, hi, xtol=1e-9))


def compute_link_bounds(body: Body, catalog: _CatalogLike, payload_mass: float,
                        constants: BoundsConstants = BoundsConstants()) -> LinkBounds:
    """The admissible box 𝓛 (paper, §Design Space and Feasibility; Algorithm 1 line 2).

    :param body: the trunk (its length sets the cap, its mass enters the statics).
    :param catalog: anything with ``strongest()`` returning an actuator with ``stall_torque`` (N·m, joint side)
        and ``mass`` (kg).
    :param payload_mass: payload carried by the trunk (kg, ≥ 0).
    :param constants: the bound's constants (:class:`BoundsConstants`).
    :returns: the same ``(lo, hi)`` interval for the upper and the lower link (the conditions are symmetric in the
        two links at the box corners that decide them).
    :raises EmptyDesignSpaceError: when the upper bound falls below the lower bound.
    """
    if isinstance(payload_mass, bool) or not math.isfinite(payload_mass) or payload_mass < 0:
        raise FieldError("<spec>", "task.payload", payload_mass, "a payload mass ≥ 0 kg")
    strongest = catalog.strongest()
    lo = lower_link_bound(constants)
    torque_hi = torque_link_bound(body, payload_mass, float(strongest.stall_torque), float(strongest.mass), constants)
    cap = constants.body_length_cap * body.length
    hi = min(torque_hi, cap)
    if hi < lo:
        why = (f"the strongest actuator {getattr(strongest, 'name', '?')!r} ({strongest.stall_torque:g} N·m) holds "
               f"the robot with {payload_mass:g} kg payload only up to {torque_hi:.3f} m links"
               if torque_hi < cap else f"0.75 × body length = {cap:.3f} m")
        raise EmptyDesignSpaceError(lo, hi, why)
    return LinkBounds(upper=(lo, hi), lower=(lo, hi))


# ---------------------------------------------------------------------------------------------------------
# Admissibility and stance
# ---------------------------------------------------------------------------------------------------------


@attrs.frozen
class AdmissibilityRules:
    """Geometric rules a sampled variant must satisfy (else it is resampled)."""

    max_aspect_ratio: float = 1.27
    """Largest allowed ``max(l_u, l_l) / min(l_u, l_l)`` (the paper's 1.27:1)."""
    stance_height_fraction: float = 0.75
    """Nominal standing height as a fraction of the leg length ``l_u + l_l``. Go2 stands at thigh 0.8 rad, calf
    −1.5 rad with 0.213 m links: ``h = 0.213 (cos 0.8 + cos 0.7) = 0.311 m = 0.73 · 0.426 m``. 0.75 is that posture
    rounded: knees well bent (≈ −1.45 rad for equal links), far from both the straight-leg singularity and the fold."""
    knee_limits: tuple[float, float] = KNEE_LIMITS
    """Knee range (rad) the stance pose must respect; see :data:`KNEE_LIMITS`."""
    hip_pitch_limits: tuple[float, float] = HIP_PITCH_LIMITS
    """Hip-pitch range (rad) the stance pose must respect; see :data:`HIP_PITCH_LIMITS`."""

    def __attrs_post_init__(self) -> None:
        if not self.max_aspect_ratio >= 1.0:  # also rejects NaN; inf = no aspect rule
            raise FieldError("<rules>", "max_aspect_ratio", self.max_aspect_ratio, "a number ≥ 1")
        if not 0.0 < self.stance_height_fraction < 1.0:
            raise FieldError("<rules>", "stance_height_fraction", self.stance_height_fraction, "a number in (0, 1)")
        for name in ("knee_limits", "hip_pitch_limits"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise FieldError("<rules>", name, (lo, hi), "lo < hi (rad)")

    def mask(self, l_upper: Any, l_lower: Any) -> np.ndarray:
        """Elementwise admissibility under these rules (:func:`admissible_mask`): what a sampler asks of the rules
        a family hands it."""
        return admissible_mask(l_upper, l_lower, self)

    def explain(self, l_upper: float, l_lower: float) -> str:
        """Why a design (m) is not admissible under these rules (:func:`is_admissible`), or ``""`` when it is."""
        return is_admissible(Morphology(l_upper, l_lower), self)[1]


DEFAULT_RULES = AdmissibilityRules()


@attrs.frozen
class StancePose:
    """Nominal standing pose: joint angles (rad) putting the foot straight under the hip at ``height`` (m).

    Iterable as ``(hip_roll, hip_pitch, knee, height)``; the CPG's initial joint-map offsets ``b``.
    """

    hip_roll: float
    hip_pitch: float
    knee: float
    height: float

    @property
    def angles(self) -> tuple[float, float, float]:
        """``(hip_roll, hip_pitch, knee)`` in rad, one leg's joint order."""
        return (self.hip_roll, self.hip_pitch, self.knee)

    def to_dict(self) -> dict[str, float]:
        """Plain floats: ``hip_roll``, ``hip_pitch``, ``knee`` (rad) and ``height`` (m, hip-pitch axis → foot centre)."""
        return {HIP_ROLL: self.hip_roll, HIP_PITCH: self.hip_pitch, KNEE: self.knee, "height": self.height}

    def __iter__(self) -> Iterator[float]:
        return iter(self.as_tuple())

    def as_tuple(self) -> tuple[float, float, float, float]:
        """``(hip_roll, hip_pitch, knee, height)``: rad, rad, rad, m."""
        return (self.hip_roll, self.hip_pitch, self.knee, self.height)


def _stance_arrays(lu: np.ndarray, ll: np.ndarray, frac: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Vectorised :func:`kinematics.stance_angles`: (solvable, hip_pitch, knee, height)."""
    h = frac * (lu + ll)
    solvable = (h > np.abs(lu - ll)) & (h < lu + ll)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.clip((h**2 - lu**2 - ll**2) / (2.0 * lu * ll), -1.0, 1.0)
    knee = -np.arccos(c)
    hip_pitch = np.arctan2(-ll * np.sin(knee), lu + ll * np.cos(knee))
    return solvable, hip_pitch, knee, h


def admissible_mask(l_upper: Any, l_lower: Any, rules: AdmissibilityRules = DEFAULT_RULES) -> np.ndarray:
    """Vectorised admissibility (bool array): aspect ratio ≤ max and a stance pose within the joint limits."""
    lu = np.asarray(l_upper, dtype=float)
    ll = np.asarray(l_lower, dtype=float)
    positive = (lu > 0) & (ll > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        aspect = np.maximum(lu, ll) / np.minimum(lu, ll)
    ok, hp, k, _ = _stance_arrays(lu, ll, rules.stance_height_fraction)
    in_limits = ((k >= rules.knee_limits[0]) & (k <= rules.knee_limits[1])
                 & (hp >= rules.hip_pitch_limits[0]) & (hp <= rules.hip_pitch_limits[1]))
    return positive & (aspect <= rules.max_aspect_ratio * (1 + 1e-12)) & ok & in_limits


def is_admissible(morph: Morphology, rules: AdmissibilityRules = DEFAULT_RULES) -> tuple[bool, str]:
    """Whether ``morph`` is admissible, and why not: ``(True, "")`` or ``(False, reason)``."""
    if morph.aspect_ratio > rules.max_aspect_ratio * (1 + 1e-12):
        return False, f"aspect ratio {morph.aspect_ratio:.3f} > {rules.max_aspect_ratio:g}"
    h = rules.stance_height_fraction * morph.leg_length
    sol = stance_angles(morph.l_upper, morph.l_lower, h)
    if sol is None:
        return False, f"no stance pose puts the foot under the hip at height {h:.3f} m"
    hp, k = sol
    if not rules.knee_limits[0] <= k <= rules.knee_limits[1]:
        return False, f"stance knee {k:.3f} rad outside {rules.knee_limits}"
    if not rules.hip_pitch_limits[0] <= hp <= rules.hip_pitch_limits[1]:
        return False, f"stance hip pitch {hp:.3f} rad outside {rules.hip_pitch_limits}"
    return True, ""


def stance_pose(morph: Morphology | Sequence[float], rules: AdmissibilityRules | None = None) -> StancePose:
    """The nominal standing pose: foot straight under the hip at ``stance_height_fraction · (l_u + l_l)``.

    :raises FieldError: when no such pose exists within the joint limits (an inadmissible variant).
    """
    rules = DEFAULT_RULES if rules is None else rules
    if not isinstance(morph, Morphology):
        morph = Morphology(*morph)
    ok, why = is_admissible(morph, attrs.evolve(rules, max_aspect_ratio=math.inf))
    if not ok:
        raise FieldError("<morphology>", "l_upper/l_lower", (morph.l_upper, morph.l_lower),
                         "link lengths admitting a stance pose within the joint limits", why)
    h = rules.stance_height_fraction * morph.leg_length
    hp, k = stance_angles(morph.l_upper, morph.l_lower, h)  # type: ignore[misc]
    return StancePose(hip_roll=0.0, hip_pitch=float(hp), knee=float(k), height=float(h))
