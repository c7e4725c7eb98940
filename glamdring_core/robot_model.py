"""The robot description: the single source of truth for every simulator, and its MJCF / URDF writers.

A :class:`RobotDescription` fixes everything a simulator needs — trunk box, payload, leg link lengths, the actuator
per joint type, link masses/inertias, foot sphere, joint limits, PD gains, the stance pose and standing height —
and derives per-body masses and inertias from it. :func:`to_mjcf` and :func:`to_urdf` write the *same numbers*
(explicit ``<inertial>`` everywhere, nothing recomputed by an engine), so MuJoCo and PyBullet simulate the same
rigid-body system.

Geometry (body frame x forward, y left, z up; see :mod:`glamdring_core.kinematics`):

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

import math
from collections.abc import Mapping
from typing import Any
from xml.sax.saxutils import quoteattr

import attrs
import numpy as np

from glamdring_core.errors import FieldError
from glamdring_core.kinematics import JOINT_TYPES, LEGS
from glamdring_core.morphology import (
    FOOT_MASS,
    FOOT_RADIUS,
    HIP_PITCH_LIMITS,
    HIP_ROLL_LIMITS,
    KNEE_LIMITS,
    LINK_LINEAR_DENSITY,
    Body,
    Morphology,
    stance_pose,
)

#: Radius (m) of the solid spheres that model motor housings, for their inertia only: 0.05 m ≈ the can of a
#: 100 mm-class QDD unit (RobStride 04 Ø ≈ 110 mm, GO-M8010-6 Ø 96 mm). Point-mass inertia would be ~0.
MOTOR_RADIUS: float = 0.05
#: Leg-link cylinder radius (m) for the rod inertia. 0.02 m ≈ Go2 thigh/calf section. Only affects I_zz slightly.
LINK_RADIUS: float = 0.02
#: Distance (m) of the hip-roll axis from the trunk's front/rear face: one motor radius, so the hip-roll motor
#: housing sits inside the trunk outline.
HIP_INSET: float = MOTOR_RADIUS
#: Lateral distance (m) from the hip-roll mount (at y = ±W/2) to the hip-pitch axis / thigh plane. Go2 uses
#: 0.0955 m; 0.08 m clears a 0.05 m motor sphere and the trunk side for the paper's 0.18 m wide trunk.
HIP_LATERAL_OFFSET: float = 0.08
#: Joint limits (rad) per joint type, owned by :mod:`glamdring_core.morphology` (Go2-derived, see there).
DEFAULT_JOINT_LIMITS: dict[str, tuple[float, float]] = {
    "hip_roll": (float(HIP_ROLL_LIMITS[0]), float(HIP_ROLL_LIMITS[1])),
    "hip_pitch": (float(HIP_PITCH_LIMITS[0]), float(HIP_PITCH_LIMITS[1])),
    "knee": (float(KNEE_LIMITS[0]), float(KNEE_LIMITS[1])),
}

#: Ground sliding friction coefficient default (dimensionless); the backend's SimConfig overrides it.
DEFAULT_FRICTION: float = 1.0


def nominal_actuators(catalog: str = "default") -> dict[str, Any]:
    """The nominal actuator for every joint type before assignment: the catalogue's strongest unit.

    Why the strongest: during training the gait must not be clipped by a motor that has not been chosen yet; the
    logged envelope then selects the real motor and Refine rebuilds with its mass.
    """
    from glamdring_core.catalog_files import load_catalog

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
class RobotDescription:
    """Every number a simulator needs for one quadruped variant (SI units).

    :param body_length: trunk box x edge (m). :param body_width: y edge (m). :param body_height: z edge (m).
    :param body_mass: trunk mass without motors and payload (kg).
    :param l_upper: thigh length, hip-pitch axis → knee (m). :param l_lower: shank length, knee → foot centre (m).
    :param payload_mass: rigid point mass at the trunk centre (kg).
    :param actuators: joint type (``hip_roll``, ``hip_pitch``, ``knee``) → actuator object (``mass``,
        ``max_torque(|ω|)``, ``electrical_power(τ, ω)``).
    :param kp: joint type → proportional gain (N·m/rad). :param kd: joint type → derivative gain (N·m·s/rad).
    :param stance: (hip_roll, hip_pitch, knee) stance angles (rad), the same for every leg.
    :param stance_height: hip-pitch axis → foot centre height in the stance pose (m).
    :param joint_limits: joint type → (lower, upper) (rad).
    """

    body_length: float
    body_width: float
    body_height: float
    body_mass: float
    l_upper: float
    l_lower: float
    payload_mass: float
    actuators: Mapping[str, Any]
    kp: Mapping[str, float]
    kd: Mapping[str, float]
    stance: tuple[float, float, float]
    stance_height: float
    joint_limits: Mapping[str, tuple[float, float]] = attrs.field(factory=lambda: dict(DEFAULT_JOINT_LIMITS))
    link_density: float = LINK_LINEAR_DENSITY
    link_radius: float = LINK_RADIUS
    foot_radius: float = FOOT_RADIUS
    foot_mass: float = FOOT_MASS
    motor_radius: float = MOTOR_RADIUS
    hip_inset: float = HIP_INSET
    hip_lateral_offset: float = HIP_LATERAL_OFFSET

    def __attrs_post_init__(self) -> None:
        for name in ("body_length", "body_width", "body_height", "body_mass", "l_upper", "l_lower"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise FieldError("<robot>", name, v, "a finite number > 0 (SI units)")
        if not (math.isfinite(self.payload_mass) and self.payload_mass >= 0):
            raise FieldError("<robot>", "payload_mass", self.payload_mass, "a finite number >= 0 kg")
        for jt in JOINT_TYPES:
            if jt not in self.actuators:
                raise FieldError("<robot>", f"actuators.{jt}", None, f"an actuator for each of {JOINT_TYPES}")
            if jt not in self.kp or jt not in self.kd:
                raise FieldError("<robot>", f"kp/kd.{jt}", None, "a gain for each joint type")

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

    def joint_names(self) -> list[str]:
        """The 12 joint names, leg-major: ``FL_hip_roll, FL_hip_pitch, FL_knee, FR_...``."""
        return [f"{leg}_{jt}" for leg in LEGS for jt in JOINT_TYPES]

    def q_stance(self) -> np.ndarray:
        """(12,) stance joint angles (rad)."""
        return np.tile(np.asarray(self.stance, dtype=float), 4)

    def kp_vector(self) -> np.ndarray:
        """(12,) proportional gains (N·m/rad) in joint order."""
        return np.tile([float(self.kp[jt]) for jt in JOINT_TYPES], 4)

    def kd_vector(self) -> np.ndarray:
        """(12,) derivative gains (N·m·s/rad) in joint order."""
        return np.tile([float(self.kd[jt]) for jt in JOINT_TYPES], 4)

    def limits_array(self) -> np.ndarray:
        """(12, 2) joint limits (rad) in joint order."""
        return np.tile(np.array([self.joint_limits[jt] for jt in JOINT_TYPES], dtype=float), (4, 1))

    def joint_actuators(self) -> list[Any]:
        """The 12 actuator objects in joint order."""
        return [self.actuators[jt] for _ in LEGS for jt in JOINT_TYPES]

    # ----- masses and inertias -----
    def _masses(self) -> dict[str, float]:
        m_hr = float(self.actuators["hip_roll"].mass)
        m_hip = float(self.actuators["hip_pitch"].mass) + float(self.actuators["knee"].mass)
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
        m_hr = float(self.actuators["hip_roll"].mass)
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
    """Stance angles (hr, hp, k) in rad and the hip→foot height (m): :func:`glamdring_core.morphology.stance_pose`."""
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
    :param pd: an object with ``kp``/``kd`` dicts (joint type → gain); default :func:`glamdring_core.pd.tune_pd`.
    :param stance: (hip_roll, hip_pitch, knee, height) — angles in rad, hip→foot height in m; default
        :func:`default_stance`.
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
        from glamdring_core.pd import tune_pd

        pd = tune_pd(Morphology(l_u, l_l), desc.payload_mass, body, {jt: float(acts[jt].mass) for jt in JOINT_TYPES})
    kp = {jt: float(pd.kp[jt]) for jt in JOINT_TYPES}
    kd = {jt: float(pd.kd[jt]) for jt in JOINT_TYPES}
    return attrs.evolve(desc, kp=kp, kd=kd)


# ---------------------------------------------------------------------------------------------------------
# Writers
# ---------------------------------------------------------------------------------------------------------


def _f(x: float) -> str:
    return repr(float(x))


def _v(a) -> str:
    return " ".join(_f(x) for x in a)


#: Joint armature (kg·m²) written to MJCF: the reflected rotor inertia N²·J_rotor of a geared motor, which every
#: real joint has. No catalogue source gives J_rotor, so we use MuJoCo Menagerie's Unitree Go2 value (0.01 kg·m²
#: on every joint; GO-M8010-6, N = 6.33). Without it the 5 ms explicit step is unstable on short, light shanks
#: (knee inertia ≈ 0.002 kg·m²): MuJoCo hit bad accelerations within 1 s of a trot on (0.12, 0.13) m legs, and
#: 0.002 kg·m² already removed every one (measured). PyBullet has no armature; see docs/simulators.md.
JOINT_ARMATURE: float = 0.01

#: MuJoCo contact: soft-constraint time constant 0.02 s (≥ 2 × physics_dt at 5 ms) and damping ratio 1.
MJ_SOLREF = (0.02, 1.0)
#: MuJoCo torsional / rolling friction of the feet (MuJoCo defaults). PyBullet uses 0 for both.
MJ_TORSION_ROLL = (0.005, 0.0001)


def to_mjcf(desc: RobotDescription, friction: float = DEFAULT_FRICTION, timestep: float = 0.005,
            standalone: bool = False) -> str:
    """MJCF for MuJoCo (one robot on a ground plane).

    ``standalone=False`` is the model glamdring's MuJoCo backend simulates (torque ``motor`` actuators that the
    backend's clipped PD law drives). ``standalone=True`` is the bundle's ``robot.xml`` for use without glamdring:
    the same bodies, joints, contacts and time step, plus

    * ``position`` actuators with the tuned PD gains (``kp`` N·m/rad, ``kv`` N·m·s/rad), ``ctrlrange`` = the joint
      range and ``forcerange`` = ± the assigned motor's peak torque (N·m); ``ctrl`` is a joint-angle target (rad).
      (The speed-dependent envelope τ_max(|q̇|) below the peak is applied by :mod:`glamdring_core.deploy`, which
      switches these actuators to direct torque for that.)
    * a ``stance`` keyframe (qpos: trunk at the standing height, level, joints at the stance pose; ctrl: the stance
      angles), so ``mj_resetDataKeyframe(model, data, 0)`` puts the robot standing on the floor;
    * a light, a checker floor and a ``track`` camera that follows the trunk.

    * ``<compiler angle="radian" inertiafromgeom="false">``: ranges in rad, every body has an explicit
      ``<inertial>`` (the numbers of :meth:`RobotDescription.body_inertias`).
    * Joints: hinge with the description's range (``limited="true"``), ``damping=0``, ``frictionloss=0`` (the PD law
      supplies all damping) and ``armature`` :data:`JOINT_ARMATURE` (reflected rotor inertia; PyBullet has none).
    * Actuators: ``motor`` (gear 1, unlimited ctrl) per joint in joint order; the backend writes the clipped PD
      torque to ``ctrl`` every physics substep.
    * Contacts: only trunk and feet collide, and only with the floor (robot geoms ``contype=1 conaffinity=0``,
      floor ``contype=0 conaffinity=1``); ``condim=3``, sliding friction ``friction``, ``solref`` :data:`MJ_SOLREF`.
    * Sensors: ``touch`` on a site around each foot and around the trunk (contact flags).
    """
    inert = desc.body_inertias()
    masses = desc.body_masses()
    lim = desc.joint_limits
    half = [desc.body_length / 2, desc.body_width / 2, desc.body_height / 2]  # trunk box half-extents (m)
    tor, rol = MJ_TORSION_ROLL
    fr = f"{_f(friction)} {tor} {rol}"
    lines = [
        '<mujoco model="glamdring_quadruped">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{_f(timestep)}" gravity="0 0 -9.81" integrator="Euler"/>',
        f'  <default><geom contype="1" conaffinity="0" condim="3" friction="{fr}" solref="{_v(MJ_SOLREF)}"/>'
        f'<joint damping="0" armature="{_f(JOINT_ARMATURE)}" frictionloss="0"/></default>',
    ]
    floor_look = trunk_look = leg_look = ""
    if standalone:
        trunk_look, leg_look = ' rgba="0.22 0.3 0.42 1"', ' rgba="0.9 0.5 0.15 1"'
        lines += [
            '  <visual><headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>'
            '<global offwidth="1280" offheight="720"/></visual>',
            '  <asset><texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.62 0.65 0.68" '
            'width="512" height="512"/><material name="grid" texture="grid" texrepeat="8 8" texuniform="true"/>'
            '<texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.88" rgb2="0.95 0.97 1" width="256" '
            'height="256"/></asset>',
        ]
        floor_look = ' material="grid"'
    lines += [
        "  <worldbody>",
        f'    <geom name="floor" type="plane" size="0 0 0.05" contype="0" conaffinity="1" friction="{fr}"{floor_look}/>',
    ]
    if standalone:
        lines.append('    <light name="sun" pos="0 0 4" dir="0 0.3 -1" directional="true" diffuse="0.7 0.7 0.7"/>')
    lines += [
        f'    <body name="trunk" pos="0 0 {_f(desc.standing_height)}">',
        "      <freejoint name=\"root\"/>",
        f'      <inertial pos="0 0 0" mass="{_f(masses["trunk"])}" diaginertia="{_v(inert["trunk"][1])}"/>',
        f'      <geom name="trunk" type="box" size="{_v(half)}"{trunk_look}/>',
        f'      <site name="trunk_touch" type="box" size="{_v([h + 0.005 for h in half])}"/>',
    ]
    if standalone:
        lines.append('      <camera name="track" mode="trackcom" pos="0.6 -1.6 0.55" xyaxes="0.94 0.34 0 -0.1 0.28 0.95"/>')
    for leg, mount, off in zip(LEGS, desc.hip_mounts(), desc.hip_pitch_offsets(), strict=True):
        com_h, i_h = inert[f"{leg}_hip"]
        com_t, i_t = inert[f"{leg}_thigh"]
        com_s, i_s = inert[f"{leg}_shank"]
        lines += [
            f'      <body name="{leg}_hip" pos="{_v(mount)}">',
            f'        <joint name="{leg}_hip_roll" type="hinge" axis="1 0 0" range="{_v(lim["hip_roll"])}"/>',
            f'        <inertial pos="{_v(com_h)}" mass="{_f(masses[leg + "_hip"])}" diaginertia="{_v(i_h)}"/>',
            f'        <body name="{leg}_thigh" pos="{_v(off)}">',
            f'          <joint name="{leg}_hip_pitch" type="hinge" axis="0 1 0" range="{_v(lim["hip_pitch"])}"/>',
            f'          <inertial pos="{_v(com_t)}" mass="{_f(masses[leg + "_thigh"])}" diaginertia="{_v(i_t)}"/>',
            f'          <geom type="capsule" fromto="0 0 0 0 0 {_f(-desc.l_upper)}" size="{_f(desc.link_radius)}" contype="0" '
            f'group="1"{leg_look}/>',
            f'          <body name="{leg}_shank" pos="0 0 {_f(-desc.l_upper)}">',
            f'            <joint name="{leg}_knee" type="hinge" axis="0 1 0" range="{_v(lim["knee"])}"/>',
            f'            <inertial pos="{_v(com_s)}" mass="{_f(masses[leg + "_shank"])}" diaginertia="{_v(i_s)}"/>',
            f'            <geom type="capsule" fromto="0 0 0 0 0 {_f(-desc.l_lower)}" size="{_f(desc.link_radius * 0.8)}"'
            f' contype="0" group="1"{leg_look}/>',
            f'            <geom name="{leg}_foot" type="sphere" pos="0 0 {_f(-desc.l_lower)}" size="{_f(desc.foot_radius)}"/>',
            f'            <site name="{leg}_foot_touch" type="sphere" pos="0 0 {_f(-desc.l_lower)}" size="{_f(desc.foot_radius * 1.25)}"/>',
            "          </body>",
            "        </body>",
            "      </body>",
        ]
    lines += ["    </body>", "  </worldbody>", "  <actuator>"]
    for name, jt in zip(desc.joint_names(), JOINT_TYPES * len(LEGS), strict=True):
        if standalone:
            peak = float(getattr(desc.actuators[jt], "peak_torque", desc.actuators[jt].stall_torque))
            lines.append(f'    <position name="{name}" joint="{name}" kp="{_f(desc.kp[jt])}" kv="{_f(desc.kd[jt])}" '
                         f'ctrlrange="{_v(lim[jt])}" forcerange="{_f(-peak)} {_f(peak)}"/>')
        else:
            lines.append(f'    <motor name="{name}" joint="{name}" gear="1" ctrllimited="false"/>')
    lines += ["  </actuator>", "  <sensor>"]
    for leg in LEGS:
        lines.append(f'    <touch name="{leg}_foot_touch" site="{leg}_foot_touch"/>')
    lines += ['    <touch name="trunk_touch" site="trunk_touch"/>', "  </sensor>"]
    if standalone:
        q = desc.q_stance()
        qpos = [0.0, 0.0, desc.standing_height, 1.0, 0.0, 0.0, 0.0, *q]
        lines += ["  <keyframe>", f'    <key name="stance" qpos="{_v(qpos)}" ctrl="{_v(q)}"/>', "  </keyframe>"]
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"


def _urdf_inertial(indent: str, com, mass: float, diag) -> list[str]:
    return [
        f"{indent}<inertial>",
        f'{indent}  <origin xyz="{_v(com)}" rpy="0 0 0"/>',
        f'{indent}  <mass value="{_f(mass)}"/>',
        f'{indent}  <inertia ixx="{_f(diag[0])}" ixy="0" ixz="0" iyy="{_f(diag[1])}" iyz="0" izz="{_f(diag[2])}"/>',
        f"{indent}</inertial>",
    ]


def to_urdf(desc: RobotDescription) -> str:
    """URDF of the same robot (no ground; the backend loads a plane).

    Same body tree, masses, COMs and diagonal inertias as :func:`to_mjcf` (load with
    ``URDF_USE_INERTIA_FROM_FILE`` so PyBullet does not recompute them). Joints are ``revolute`` with the
    description's limits, ``effort`` = the actuator's stall torque and ``velocity`` = its no-load speed
    (informational; the backend clips torques itself), ``damping=0 friction=0``. Collisions: trunk box and the foot
    sphere on each shank only. The base link's origin is the trunk centre.
    """
    inert = desc.body_inertias()
    masses = desc.body_masses()
    lim = desc.joint_limits
    half = [desc.body_length, desc.body_width, desc.body_height]
    lines = ['<?xml version="1.0"?>', '<robot name="glamdring_quadruped">', '  <link name="trunk">']
    lines += _urdf_inertial("    ", inert["trunk"][0], masses["trunk"], inert["trunk"][1])
    lines += [
        f'    <visual><geometry><box size="{_v(half)}"/></geometry></visual>',
        f'    <collision><geometry><box size="{_v(half)}"/></geometry></collision>',
        "  </link>",
    ]

    def joint(name: str, parent: str, child: str, xyz, axis, jt: str) -> list[str]:
        act = desc.actuators[jt]
        effort = float(getattr(act, "stall_torque", 0.0) or 0.0)
        vel = float(getattr(act, "no_load_speed", 0.0) or 0.0)
        lo, hi = lim[jt]
        return [
            f'  <joint name={quoteattr(name)} type="revolute">',
            f'    <parent link="{parent}"/><child link="{child}"/>',
            f'    <origin xyz="{_v(xyz)}" rpy="0 0 0"/><axis xyz="{_v(axis)}"/>',
            f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort)}" velocity="{_f(vel)}"/>',
            '    <dynamics damping="0" friction="0"/>',
            "  </joint>",
        ]

    for leg, mount, off in zip(LEGS, desc.hip_mounts(), desc.hip_pitch_offsets(), strict=True):
        for part in ("hip", "thigh", "shank"):
            com, diag = inert[f"{leg}_{part}"]
            lines.append(f'  <link name="{leg}_{part}">')
            lines += _urdf_inertial("    ", com, masses[f"{leg}_{part}"], diag)
            if part == "thigh":
                lines.append(
                    f'    <visual><origin xyz="0 0 {_f(-desc.l_upper / 2)}"/><geometry>'
                    f'<cylinder radius="{_f(desc.link_radius)}" length="{_f(desc.l_upper)}"/></geometry></visual>'
                )
            if part == "shank":
                lines += [
                    f'    <visual><origin xyz="0 0 {_f(-desc.l_lower / 2)}"/><geometry>'
                    f'<cylinder radius="{_f(desc.link_radius * 0.8)}" length="{_f(desc.l_lower)}"/></geometry></visual>',
                    f'    <collision><origin xyz="0 0 {_f(-desc.l_lower)}"/><geometry>'
                    f'<sphere radius="{_f(desc.foot_radius)}"/></geometry></collision>',
                ]
            lines.append("  </link>")
        lines += joint(f"{leg}_hip_roll", "trunk", f"{leg}_hip", mount, (1, 0, 0), "hip_roll")
        lines += joint(f"{leg}_hip_pitch", f"{leg}_hip", f"{leg}_thigh", off, (0, 1, 0), "hip_pitch")
        lines += joint(f"{leg}_knee", f"{leg}_thigh", f"{leg}_shank", (0, 0, -desc.l_upper), (0, 1, 0), "knee")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
