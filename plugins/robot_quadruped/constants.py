"""The box quadruped's constants: its joint layout, joint limits, link density, foot, motor housings, hip
geometry and MuJoCo contact settings. Every value states why it has it (none is given by the paper).

The layout (:data:`QUADRUPED`): legs FL, FR, RL, RR (front-left, front-right, rear-left, rear-right) and per leg
hip-roll (axis +x) → hip-pitch (axis +y) → knee (axis +y); joint arrays leg-major (``[FL_hr, FL_hp, FL_k, FR_hr,
…]``). The geometry and sign conventions of those joints are in :mod:`glamdring_robot_quadruped.kinematics`.
"""

from __future__ import annotations

from glamdring_core.base.layout import JointLayout

#: The box quadruped: legs FL, FR, RL, RR; per leg hip-roll, hip-pitch, knee (12 joints).
QUADRUPED = JointLayout(legs=("FL", "FR", "RL", "RR"), leg_joints=("hip_roll", "hip_pitch", "knee"))
#: Its joint types, proximal to distal: the keys of its per-joint-type tables (motors, gains, limits, stance).
HIP_ROLL, HIP_PITCH, KNEE = QUADRUPED.leg_joints
#: Its leg names (FL, FR, RL, RR).
LEGS: tuple[str, ...] = QUADRUPED.legs
#: Its joint types, proximal to distal.
JOINT_TYPES: tuple[str, ...] = QUADRUPED.joint_types

LINK_LINEAR_DENSITY: float = 1.0
"""Mass per metre of a thigh or shank link (kg/m). Go2's calf is 0.154 kg over 0.213 m = 0.72 kg/m (carbon/alu
tube with its belt); a 30 × 2 mm 6061 aluminium tube alone is 0.48 kg/m. 1.0 kg/m adds the fasteners, wiring and
the thigh's knee transmission (the knee motor sits at the hip and drives the knee through the thigh, as on Go2):
a slightly conservative round figure, so that mass (and hence the torque bound) is not underestimated."""

FOOT_RADIUS: float = 0.02
"""Foot sphere radius (m): the rubber ball foot of Unitree-class quadrupeds (A1/Go1 0.02 m, Go2 ≈ 0.022 m)."""

FOOT_MASS: float = 0.05
"""Foot mass (kg), lumped at the end of the shank: a rubber foot with its cap (same value as the robot model)."""

HIP_GIMBAL_RADIUS: float = 0.025
"""Radius (m) of the part of the 2-DoF hip gimbal that lies in the leg's plane: the hip-pitch output hub (flange
plus bearing boss, Ø 50 mm) on which the thigh is mounted. The motor can itself sits inboard of the leg plane
(the thigh is offset laterally from the hip-roll mount, as on Go2), so the folded foot, which moves in the leg
plane, can only meet the hub. Used by the kinematic lower bound of 𝓛; it is not the motor-can radius."""

HIP_ROLL_LIMITS: tuple[float, float] = (-1.0472, 1.0472)
"""Hip-roll (abduction) range (rad): Go2's URDF ±1.0472 rad (±60°)."""

HIP_PITCH_LIMITS: tuple[float, float] = (-0.5236, 3.4907)
"""Hip-pitch range (rad), positive = leg swings backward: the intersection of Go2's front-thigh range
[−1.5708, 3.4907] and rear-thigh range [−0.5236, 4.5379], so one range is valid for all four identical legs."""

KNEE_LIMITS: tuple[float, float] = (-2.7227, -0.1)
"""Knee range (rad), ≤ 0 = shank folds forward under the thigh. Lower end: Go2's calf limit −2.7227 rad (the
deepest commanded flexion used by the lower bound of 𝓛). Upper end −0.1 rad instead of Go2's −0.8378: Go2's limit
comes from its knee linkage, which a co-designed leg need not have; −0.1 keeps the leg off the straight-knee
singularity (knee lever → 0, flexion sign ambiguous) while letting long legs stand and swing nearly straight."""


def leg_link_mass(length: float) -> float:
    """Mass (kg) of one thigh or shank link of ``length`` m: ``LINK_LINEAR_DENSITY · length``."""
    return LINK_LINEAR_DENSITY * float(length)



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
#: Joint limits (rad) per joint type, owned by :mod:`glamdring_robot_quadruped.morphology` (Go2-derived, see there).
DEFAULT_JOINT_LIMITS: dict[str, tuple[float, float]] = {
    HIP_ROLL: (float(HIP_ROLL_LIMITS[0]), float(HIP_ROLL_LIMITS[1])),
    HIP_PITCH: (float(HIP_PITCH_LIMITS[0]), float(HIP_PITCH_LIMITS[1])),
    KNEE: (float(KNEE_LIMITS[0]), float(KNEE_LIMITS[1])),
}

#: Ground sliding friction coefficient default (dimensionless); the backend's SimConfig overrides it.
DEFAULT_FRICTION: float = 1.0

#: Joint armature (kg·m²) written to MJCF: the reflected rotor inertia N²·J_rotor of a geared motor, which every
#: real joint has. No catalogue source gives J_rotor, so we use MuJoCo Menagerie's Unitree Go2 value (0.01 kg·m²
#: on every joint; GO-M8010-6, N = 6.33), because without it the 5 ms explicit step is unstable on short, light
#: shanks (knee inertia ≈ 0.002 kg·m²). PyBullet has no armature; see docs/simulators.md.
JOINT_ARMATURE: float = 0.01

#: MuJoCo contact: soft-constraint time constant 0.02 s (≥ 2 × physics_dt at 5 ms) and damping ratio 1.
MJ_SOLREF = (0.02, 1.0)
#: MuJoCo torsional / rolling friction of the feet (MuJoCo defaults). PyBullet uses 0 for both.
MJ_TORSION_ROLL = (0.005, 0.0001)
