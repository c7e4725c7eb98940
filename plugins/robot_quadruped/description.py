"""The robot description: the single source of truth for every simulator.

A :class:`RobotDescription` fixes everything a simulator needs — trunk box, payload, leg link lengths, the actuator
per joint type, link masses/inertias, foot sphere, joint limits, PD gains, the stance pose and standing height —
and derives per-body masses and inertias from it. :func:`glamdring_robot_quadruped.writers.to_mjcf` and
:func:`~glamdring_robot_quadruped.writers.to_urdf` write the *same numbers*
(explicit ``<inertial>`` everywhere, nothing recomputed by an engine), so MuJoCo and PyBullet simulate the same
rigid-body system.

Geometry (body frame x forward, y left, z up; see :mod:`glamdring_robot_quadruped.kinematics`):

* Trunk: a solid box ``length × width × height`` of ``body_mass``; the payload is a point mass at the trunk centre;
  the four hip-roll motors are solid spheres (radius :data:`MOTOR_RADIUS`) at the hip mounts, on the trunk.
* Hip mount (hip-roll axis, +x) of leg ``i`` at ``x = ±(L/2 − HIP_INSET)``, ``y = ±W/2``, ``z = 0`` (trunk centre
  plane). The hip-pitch axis (+y) is :data:`HIP_LATERAL_OFFSET` further out laterally (``y = ±(W/2 + offset)``).
* Hip body (between hip-roll and hip-pitch joints): the hip-pitch motor **and the knee motor** as one solid sphere
  at the hip-pitch axis. The knee motor is co-located at the hip and drives the knee through a belt/linkage, as on
  Unitree Go2: the leg stays light distally, the same for every catalogue motor.
* Thigh / shank: solid cylinders of radius :data:`LINK_RADIUS` and mass ``LINK_LINEAR_DENSITY × length`` (mass and
  inertia scale with length: ``m = ρ l``, ``I_xx = I_yy = m (3 r² + l²) / 12``, ``I_zz = m r² / 2`` about the
  centre). The shank carries the foot sphere (radius ``FOOT_RADIUS``, mass :data:`FOOT_MASS`) at its end; the
  shank's inertial is the composite of rod + foot.
* Collisions: only the trunk box and the four foot spheres collide, and only with the ground (no self-collision).

Default "nominal actuator" (before assignment): the catalogue's strongest unit on every joint
(:func:`nominal_actuators`), so training is never clipped by a motor that has not been chosen yet; Refine rebuilds
with the chosen motors' masses and envelopes.
"""


from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import attrs
import numpy as np

from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.base.layout import JointLayout
from glamdring_core.robot.description import BuiltRobot
from glamdring_robot_quadruped import writers
from glamdring_robot_quadruped.constants import (
    DEFAULT_FRICTION,
    DEFAULT_JOINT_LIMITS,
    FOOT_MASS,
    FOOT_RADIUS,
    HIP_INSET,
    HIP_LATERAL_OFFSET,
    HIP_PITCH,
    HIP_ROLL,
    JOINT_TYPES,
    KNEE,
    LEGS,
    LINK_LINEAR_DENSITY,
    LINK_RADIUS,
    MOTOR_RADIUS,
    QUADRUPED,
)
from glamdring_robot_quadruped.morphology import Body, Morphology, stance_pose
from glamdring_robot_quadruped.pd import tune_pd


def nominal_actuators(catalog: str = "default") -> dict[str, Any]:
    """The nominal actuator for every joint type before assignment: the catalogue's strongest unit.

    Why the strongest: during training the gait must not be clipped by a motor that has not been chosen yet; the
    logged envelope then selects the real motor and Refine rebuilds with its mass.
    """

    strongest = load_catalog(catalog).strongest()
    return {jt: strongest for jt in JOINT_TYPES}


# ---------------------------------------------------------------------------------------------------------
# Inertia helpers
# ---------------------------------------------------------------------------------------------------------


def box_inertia(m: float, a: float, b: float, c: float) -> np.ndarray:
    """Diagonal inertia (kg·m²) of a solid box of mass m and edges a, b, c (m) about its centre."""
    return m / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])


def sphere_inertia(m: float, r: float) -> np.ndarray:
    """Diagonal inertia (kg·m²) of a solid sphere about its centre."""
    return np.full(3, 0.4 * m * r * r)


def rod_inertia(m: float, length: float, r: float) -> np.ndarray:
    """Diagonal inertia (kg·m²) of a solid cylinder along z about its centre."""
    ixx = m * (3.0 * r * r + length * length) / 12.0
    return np.array([ixx, ixx, 0.5 * m * r * r])


def point_shift(m: float, d: np.ndarray) -> np.ndarray:
    """Diagonal of the parallel-axis term m(|d|² I − d dᵀ) (off-diagonals vanish for the symmetric uses here)."""
    d = np.asarray(d, dtype=float)
    return m * (np.dot(d, d) - d * d)


# ---------------------------------------------------------------------------------------------------------
# The description
# ---------------------------------------------------------------------------------------------------------


@attrs.frozen(eq=False)
class RobotDescription(BuiltRobot):
    """Every number a simulator needs for one quadruped variant (SI units).

    :param body_length: trunk box x edge (m). :param body_width: y edge (m). :param body_height: z edge (m).
    :param body_mass: trunk mass without motors and payload (kg).
    :param l_upper: thigh length, hip-pitch axis → knee (m). :param l_lower: shank length, knee → foot centre (m).
    :param payload_mass: rigid point mass at the trunk centre (kg).
    :param actuators: joint type (each of :attr:`layout`'s) → actuator object (``mass``,
        ``max_torque(|ω|)``, ``electrical_power(τ, ω)``).
    :param kp: joint type → proportional gain (N·m/rad). :param kd: joint type → derivative gain (N·m·s/rad).
    :param stance: one leg's stance angles (rad) in :attr:`layout` ``leg_joints`` order, the same for every leg.
    :param stance_height: hip-pitch axis → foot centre height in the stance pose (m).
    :param joint_limits: joint type → (lower, upper) (rad).
    """

    joint_limits: Mapping[str, tuple[float, float]] = attrs.field(factory=lambda: dict(DEFAULT_JOINT_LIMITS))
    link_density: float = LINK_LINEAR_DENSITY
    link_radius: float = LINK_RADIUS
    foot_radius: float = FOOT_RADIUS
    foot_mass: float = FOOT_MASS
    motor_radius: float = MOTOR_RADIUS
    hip_inset: float = HIP_INSET
    hip_lateral_offset: float = HIP_LATERAL_OFFSET

    # ----- layout -----
    @property
    def layout(self) -> JointLayout:
        """The joint layout (legs, joints per leg, joint order): the built-in quadruped's, :data:`QUADRUPED`."""
        return QUADRUPED

    # ----- geometry -----
    @property
    def standing_height(self) -> float:
        """Base (trunk centre) height above the ground in the stance pose (m): stance height + foot radius."""
        return self.stance_height + self.foot_radius

    def hip_mounts(self) -> np.ndarray:
        """(4, 3) hip-roll axis positions in the trunk frame (m), legs FL, FR, RL, RR."""
        x = self.body_length / 2.0 - self.hip_inset
        y = self.body_width / 2.0
        return np.array([[x, y, 0.0], [x, -y, 0.0], [-x, y, 0.0], [-x, -y, 0.0]])

    def hip_pitch_offsets(self) -> np.ndarray:
        """(4, 3) hip-pitch axis position relative to the hip mount (m)."""
        s = np.array([1.0, -1.0, 1.0, -1.0])
        return np.stack([np.zeros(4), s * self.hip_lateral_offset, np.zeros(4)], axis=1)



    def to_mjcf(self, friction: float = DEFAULT_FRICTION, timestep: float = 0.005, standalone: bool = False) -> str:
        """MJCF of this robot (:func:`glamdring_robot_quadruped.writers.to_mjcf`)."""
        return writers.to_mjcf(self, friction=friction, timestep=timestep, standalone=standalone)

    def to_urdf(self) -> str:
        """URDF of this robot (:func:`glamdring_robot_quadruped.writers.to_urdf`)."""
        return writers.to_urdf(self)





    # ----- masses and inertias -----
    def _masses(self) -> dict[str, float]:
        m_hr = float(self.actuators[HIP_ROLL].mass)
        m_hip = float(self.actuators[HIP_PITCH].mass) + float(self.actuators[KNEE].mass)
        return {
            "trunk": self.body_mass + self.payload_mass + 4.0 * m_hr,
            "hip": m_hip,
            "thigh": self.link_density * self.l_upper,
            "shank": self.link_density * self.l_lower + self.foot_mass,
        }

    def body_masses(self) -> dict[str, float]:
        """Mass (kg) of every rigid body: ``trunk`` (box + payload + 4 hip-roll motors), ``<LEG>_hip`` (hip-pitch
        and knee motors), ``<LEG>_thigh``, ``<LEG>_shank`` (rod + foot)."""
        m = self._masses()
        out = {"trunk": m["trunk"]}
        for leg in LEGS:
            out[f"{leg}_hip"] = m["hip"]
            out[f"{leg}_thigh"] = m["thigh"]
            out[f"{leg}_shank"] = m["shank"]
        return out

    @property
    def total_mass(self) -> float:
        """Total mass (kg), payload included."""
        return float(sum(self.body_masses().values()))

    def body_inertias(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per body: (COM position in the body frame (m), diagonal inertia about the COM (kg·m²)).

        Body frames: trunk at its centre; hip at the hip mount (COM at the hip-pitch axis); thigh at the hip-pitch
        axis (COM at −l_u/2 z); shank at the knee (composite COM of rod + foot).
        """
        m_hr = float(self.actuators[HIP_ROLL].mass)
        m = self._masses()
        i_trunk = box_inertia(self.body_mass, self.body_length, self.body_width, self.body_height)
        for p in self.hip_mounts():
            i_trunk = i_trunk + sphere_inertia(m_hr, self.motor_radius) + point_shift(m_hr, p)
        out: dict[str, tuple[np.ndarray, np.ndarray]] = {"trunk": (np.zeros(3), i_trunk)}
        i_hip = sphere_inertia(m["hip"], self.motor_radius)
        m_tr = self.link_density * self.l_upper
        i_th = rod_inertia(m_tr, self.l_upper, self.link_radius)
        m_rod = self.link_density * self.l_lower
        m_sh = m_rod + self.foot_mass
        z_c = -(m_rod * self.l_lower / 2.0 + self.foot_mass * self.l_lower) / m_sh
        i_sh = (
            rod_inertia(m_rod, self.l_lower, self.link_radius)
            + point_shift(m_rod, np.array([0.0, 0.0, -self.l_lower / 2.0 - z_c]))
            + sphere_inertia(self.foot_mass, self.foot_radius)
            + point_shift(self.foot_mass, np.array([0.0, 0.0, -self.l_lower - z_c]))
        )
        for leg, off in zip(LEGS, self.hip_pitch_offsets(), strict=True):
            out[f"{leg}_hip"] = (off.copy(), i_hip.copy())
            out[f"{leg}_thigh"] = (np.array([0.0, 0.0, -self.l_upper / 2.0]), i_th.copy())
            out[f"{leg}_shank"] = (np.array([0.0, 0.0, z_c]), i_sh.copy())
        return out

    def leg_inertia_about_hip(self) -> float:
        """Inertia (kg·m²) of thigh + shank about the hip-pitch axis with the leg straight (for gain heuristics)."""
        m_tr = self.link_density * self.l_upper
        m_rod = self.link_density * self.l_lower
        return (
            m_tr * self.l_upper**2 / 3.0
            + m_rod * (self.l_lower**2 / 12.0 + (self.l_upper + self.l_lower / 2.0) ** 2)
            + self.foot_mass * (self.l_upper + self.l_lower) ** 2
        )


# ---------------------------------------------------------------------------------------------------------
# Builder
# ---------------------------------------------------------------------------------------------------------


def _link_lengths(morph: Any) -> tuple[float, float]:
    if hasattr(morph, "l_upper"):
        return float(morph.l_upper), float(morph.l_lower)
    lu, ll = morph
    return float(lu), float(ll)


def default_stance(l_upper: float, l_lower: float) -> tuple[tuple[float, float, float], float]:
    """Stance angles (hr, hp, k) in rad and the hip→foot height (m): :func:`glamdring_robot_quadruped.morphology.stance_pose`."""
    hr, hp, k, h = stance_pose(Morphology(l_upper, l_lower))
    return (hr, hp, k), h


def build_robot(
    morph: Any,
    body: Any | None = None,
    actuators: Mapping[str, Any] | None = None,
    payload_mass: float = 0.0,
    pd: Any | None = None,
    stance: tuple[float, float, float, float] | None = None,
) -> RobotDescription:
    """Build the description of one variant, computing defaults for what is omitted.

    :param morph: link lengths: an object with ``l_upper``/``l_lower`` (m) or a pair ``(l_upper, l_lower)``.
    :param body: trunk (``length``, ``width``, ``height`` in m, ``mass`` in kg); default the paper's 0.72×0.18×0.22 m, 7 kg.
    :param actuators: joint type → actuator; default :func:`nominal_actuators` (strongest catalogue unit).
    :param payload_mass: kg at the trunk centre.
    :param pd: an object with ``kp``/``kd`` dicts (joint type → gain); default :func:`glamdring_robot_quadruped.pd.tune_pd`.
    :param stance: one leg's stance angles (rad, :data:`~glamdring_core.base.layout.QUADRUPED` leg order), then the
        hip→foot height (m); default :func:`default_stance`.
    """
    l_u, l_l = _link_lengths(morph)
    body = body if body is not None else Body()
    acts = dict(actuators) if actuators is not None else nominal_actuators()
    if stance is None:
        angles, height = default_stance(l_u, l_l)
    else:
        angles, height = (float(stance[0]), float(stance[1]), float(stance[2])), float(stance[3])
    placeholder = {jt: 1.0 for jt in JOINT_TYPES}
    desc = RobotDescription(
        body_length=float(body.length),
        body_width=float(body.width),
        body_height=float(body.height),
        body_mass=float(body.mass),
        l_upper=l_u,
        l_lower=l_l,
        payload_mass=float(payload_mass),
        actuators=acts,
        kp=placeholder,
        kd=placeholder,
        stance=angles,
        stance_height=height,
    )
    if pd is None:

        pd = tune_pd(Morphology(l_u, l_l), desc.payload_mass, body, {jt: float(acts[jt].mass) for jt in JOINT_TYPES})
    kp = {jt: float(pd.kp[jt]) for jt in JOINT_TYPES}
    kd = {jt: float(pd.kd[jt]) for jt in JOINT_TYPES}
    return attrs.evolve(desc, kp=kp, kd=kd)
