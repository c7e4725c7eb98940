"""Per-variant, per-payload PD gains (Algorithm 1 line 4, ``TunePD``; re-run by Refine with the chosen motors).

Each joint type ``j`` is treated as a second-order system ``I_eff,j q̈ + kd q̇ + kp q = kp q_target`` with

    I_eff,j = I_leg,j + f_sup · m_tot · h²,

the leg's own inertia about the joint axis in the stance pose plus the supported mass (a fraction ``f_sup`` of the
total robot mass) lumped at the hip-to-foot distance ``h`` of the stance pose (the lever through which trunk motion
reflects onto the stance leg's joints). Gains place every variant's joints at the same natural frequency and
damping ratio:

    kp_j = I_eff,j · ω_n²        kd_j = 2 ζ ω_n · I_eff,j

so tracking is comparable across very different bodies and payloads. The rule and constants are in
``docs/morphology.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import attrs
import numpy as np

from glamdring_core.base.errors import FieldError
from glamdring_core.robot.design import PDGains
from glamdring_robot_quadruped.constants import FOOT_MASS, HIP_PITCH, HIP_ROLL, JOINT_TYPES, KNEE, LINK_LINEAR_DENSITY
from glamdring_robot_quadruped.morphology import AdmissibilityRules, Body, G, Morphology, stance_pose


@attrs.frozen
class PDConstants:
    """Constants of :func:`tune_pd`; none is given by the paper."""

    omega_n: float = 10.0
    """Target closed-loop natural frequency (rad/s): twice the paper's initial CPG frequency ω = 5 rad/s, so a joint
    follows the oscillator at its start-up rhythm with little lag. It lands Go2-like bodies at Go2-class stiffness
    (kp ≈ 40 N·m/rad, the top of the 20–40 used on Go2)."""
    zeta: float = 0.12
    """Damping ratio with respect to the loaded (stance) inertia. It is small on purpose: the same kd acts on the
    unloaded swing leg, whose inertia is 10–100× smaller, and there gives ζ_swing ≈ 0.4–1.5, i.e. a well-damped
    swing without the explicit-integration instability and sluggishness a stance-critical kd (≈ 8× larger) would
    cause. It matches Go2 practice: kd / kp = 2 ζ / ω_n = 0.024 s vs Go2's 0.5 / 20 = 0.025 s."""
    supported_fraction: float = 0.25
    """Fraction of the total mass each leg supports: a quarter (four legs standing, the pose the offsets start at)."""
    link_linear_density: float = LINK_LINEAR_DENSITY
    """Link mass per metre (kg/m), shared with the bounds and the robot model."""
    foot_mass: float = FOOT_MASS
    """Foot mass (kg) at the end of the shank."""
    n_legs: int = 4
    """Number of legs."""
    max_sag: float = 0.10
    """Static stiffness floor: kp is at least the supported weight's moment about the knee (lever ``l_u sin θ_hp``
    in the stance pose) divided by this sag angle (rad), because the inertia rule alone leaves short legs too soft to
    hold the trunk near its standing height. The floor binds only for short legs and Go2-sized ones (Unitree's own
    stand-up example uses kp = 60 on Go2)."""


def _rod_about_point(m: float, a: np.ndarray, b: np.ndarray, o: np.ndarray) -> float:
    """Inertia (kg·m²) of a thin uniform rod a→b of mass m about the in-plane-normal axis through o (2-D points)."""
    c = (a + b) / 2.0
    return m * (float(np.sum((c - o) ** 2)) + float(np.sum((b - a) ** 2)) / 12.0)


def leg_inertias(morph: Morphology, rules: AdmissibilityRules | None = None,
                 constants: PDConstants = PDConstants()) -> dict[str, float]:
    """The leg's own inertia (kg·m²) about each joint axis in the stance pose: thigh + shank rods + foot.

    The hip-pitch and knee motors sit at the hip-pitch axis (the knee is driven through the thigh, Go2 style), so
    they add mass but no inertia about the leg joints; the hip-pitch axis is taken on the hip-roll axis (a lateral
    hip offset adds ``m · offset²`` to hip roll, which the robot model's exact inertias carry).
    """
    pose = stance_pose(morph, rules)
    lu, ll = morph.l_upper, morph.l_lower
    _, hp, k = pose.angles
    o = np.zeros(2)
    knee_pt = np.array([-lu * math.sin(hp), -lu * math.cos(hp)])  # (x, z)
    foot_pt = knee_pt + np.array([-ll * math.sin(hp + k), -ll * math.cos(hp + k)])
    m_u, m_l, m_f = constants.link_linear_density * lu, constants.link_linear_density * ll, constants.foot_mass
    i_hp = (_rod_about_point(m_u, o, knee_pt, o) + _rod_about_point(m_l, knee_pt, foot_pt, o)
            + m_f * float(np.sum(foot_pt**2)))
    i_k = _rod_about_point(m_l, knee_pt, foot_pt, knee_pt) + m_f * ll**2

    def rod_about_x(m: float, za: float, zb: float) -> float:  # distance to the x axis is |z| (leg plane y = 0)
        return m * (((za + zb) / 2.0) ** 2 + (zb - za) ** 2 / 12.0)

    i_hr = rod_about_x(m_u, 0.0, knee_pt[1]) + rod_about_x(m_l, knee_pt[1], foot_pt[1]) + m_f * foot_pt[1] ** 2
    return {HIP_ROLL: float(i_hr), HIP_PITCH: float(i_hp), KNEE: float(i_k)}


def total_mass(morph: Morphology, payload_mass: float, body: Body, actuator_masses: Mapping[str, float],
               constants: PDConstants = PDConstants()) -> float:
    """Robot mass (kg): trunk + payload + per leg (one actuator per joint type + two links + foot)."""
    leg = (sum(float(actuator_masses[jt]) for jt in JOINT_TYPES)
           + constants.link_linear_density * morph.leg_length + constants.foot_mass)
    return body.mass + payload_mass + constants.n_legs * leg


def tune_pd(morph: Morphology, payload_mass: float, body: Body, actuator_masses: Mapping[str, float],
            constants: PDConstants = PDConstants(), rules: AdmissibilityRules | None = None) -> PDGains:
    """PD gains for one variant and payload (see the module docstring for the rule).

    :param morph: link lengths (m); must admit a stance pose.
    :param payload_mass: payload on the trunk (kg, ≥ 0).
    :param body: the trunk.
    :param actuator_masses: joint type → mass (kg) of the motor on that joint (before assignment: the catalogue's
        strongest unit on every joint, as the bounds assume; Refine passes the chosen motors).
    :param constants: ω_n, ζ, supported fraction, link density.
    :param rules: admissibility rules fixing the stance pose (default rules when ``None``).
    """
    missing = [jt for jt in JOINT_TYPES if jt not in actuator_masses]
    if missing:
        raise FieldError("<pd>", "actuator_masses", sorted(actuator_masses), f"a mass (kg) for each of {list(JOINT_TYPES)}")
    for jt in JOINT_TYPES:
        v = actuator_masses[jt]
        if isinstance(v, bool) or not math.isfinite(float(v)) or float(v) < 0:
            raise FieldError("<pd>", f"actuator_masses.{jt}", v, "a finite mass ≥ 0 kg")
    if isinstance(payload_mass, bool) or not math.isfinite(payload_mass) or payload_mass < 0:
        raise FieldError("<spec>", "task.payload", payload_mass, "a payload mass ≥ 0 kg")
    pose = stance_pose(morph, rules)
    m_sup = constants.supported_fraction * total_mass(morph, payload_mass, body, actuator_masses, constants)
    i_sup = m_sup * pose.height**2
    leg = leg_inertias(morph, rules, constants)
    w = constants.omega_n
    i_eff = {jt: leg[jt] + i_sup for jt in JOINT_TYPES}
    lever = morph.l_upper * math.sin(abs(pose.to_dict()[HIP_PITCH]))
    kp_static = m_sup * G * lever / constants.max_sag
    return PDGains(kp={jt: float(max(i_eff[jt] * w * w, kp_static)) for jt in JOINT_TYPES},
                   kd={jt: float(2.0 * constants.zeta * w * i_eff[jt]) for jt in JOINT_TYPES})
