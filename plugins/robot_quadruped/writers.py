"""The box quadruped's MJCF and URDF writers, behind its description's ``to_mjcf`` and ``to_urdf``.

:func:`to_mjcf` and :func:`to_urdf` write the *same numbers* of a
:class:`~glamdring_robot_quadruped.description.RobotDescription` (explicit ``<inertial>`` everywhere, nothing
recomputed by an engine), so MuJoCo and PyBullet simulate the same rigid-body system. The XML number formatting
(:func:`fmt`, :func:`fmt_vec`) is shared with the ``file`` family's writers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING
from xml.sax.saxutils import quoteattr

from glamdring_robot_quadruped.constants import (
    DEFAULT_FRICTION,
    HIP_PITCH,
    HIP_ROLL,
    JOINT_ARMATURE,
    JOINT_TYPES,
    KNEE,
    LEGS,
    MJ_SOLREF,
    MJ_TORSION_ROLL,
)

if TYPE_CHECKING:  # the description calls these writers from its to_mjcf/to_urdf
    from glamdring_robot_quadruped.description import RobotDescription


def fmt(x: float) -> str:
    """A float as XML text: its shortest round-trip repr (no digits lost between the two writers)."""
    return repr(float(x))


def fmt_vec(a) -> str:
    """A vector as space-separated :func:`fmt` numbers."""
    return " ".join(fmt(x) for x in a)


def to_mjcf(desc: RobotDescription, friction: float = DEFAULT_FRICTION, timestep: float = 0.005,
            standalone: bool = False) -> str:
    """MJCF for MuJoCo (one robot on a ground plane).

    ``standalone=False`` is the model glamdring's MuJoCo backend simulates (torque ``motor`` actuators that the
    backend's clipped PD law drives). ``standalone=True`` is the bundle's ``robot.xml`` for use without glamdring:
    the same bodies, joints, contacts and time step, plus

    * ``position`` actuators with the tuned PD gains (``kp`` N·m/rad, ``kv`` N·m·s/rad), ``ctrlrange`` = the joint
      range and ``forcerange`` = ± the assigned motor's peak torque (N·m); ``ctrl`` is a joint-angle target (rad).
      (The speed-dependent envelope τ_max(|q̇|) below the peak is applied by :mod:`glamdring_core.bundle.deploy`, which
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
    fr = f"{fmt(friction)} {tor} {rol}"
    lines = [
        '<mujoco model="glamdring_quadruped">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{fmt(timestep)}" gravity="0 0 -9.81" integrator="Euler"/>',
        f'  <default><geom contype="1" conaffinity="0" condim="3" friction="{fr}" solref="{fmt_vec(MJ_SOLREF)}"/>'
        f'<joint damping="0" armature="{fmt(JOINT_ARMATURE)}" frictionloss="0"/></default>',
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
        f'    <body name="trunk" pos="0 0 {fmt(desc.standing_height)}">',
        "      <freejoint name=\"root\"/>",
        f'      <inertial pos="0 0 0" mass="{fmt(masses["trunk"])}" diaginertia="{fmt_vec(inert["trunk"][1])}"/>',
        f'      <geom name="trunk" type="box" size="{fmt_vec(half)}"{trunk_look}/>',
        f'      <site name="trunk_touch" type="box" size="{fmt_vec([h + 0.005 for h in half])}"/>',
    ]
    if standalone:
        lines.append('      <camera name="track" mode="trackcom" pos="0.6 -1.6 0.55" xyaxes="0.94 0.34 0 -0.1 0.28 0.95"/>')
    for leg, mount, off in zip(LEGS, desc.hip_mounts(), desc.hip_pitch_offsets(), strict=True):
        com_h, i_h = inert[f"{leg}_hip"]
        com_t, i_t = inert[f"{leg}_thigh"]
        com_s, i_s = inert[f"{leg}_shank"]
        lines += [
            f'      <body name="{leg}_hip" pos="{fmt_vec(mount)}">',
            f'        <joint name="{leg}_{HIP_ROLL}" type="hinge" axis="1 0 0" range="{fmt_vec(lim[HIP_ROLL])}"/>',
            f'        <inertial pos="{fmt_vec(com_h)}" mass="{fmt(masses[leg + "_hip"])}" diaginertia="{fmt_vec(i_h)}"/>',
            f'        <body name="{leg}_thigh" pos="{fmt_vec(off)}">',
            f'          <joint name="{leg}_{HIP_PITCH}" type="hinge" axis="0 1 0" range="{fmt_vec(lim[HIP_PITCH])}"/>',
            f'          <inertial pos="{fmt_vec(com_t)}" mass="{fmt(masses[leg + "_thigh"])}" diaginertia="{fmt_vec(i_t)}"/>',
            f'          <geom type="capsule" fromto="0 0 0 0 0 {fmt(-desc.l_upper)}" size="{fmt(desc.link_radius)}" contype="0" '
            f'group="1"{leg_look}/>',
            f'          <body name="{leg}_shank" pos="0 0 {fmt(-desc.l_upper)}">',
            f'            <joint name="{leg}_{KNEE}" type="hinge" axis="0 1 0" range="{fmt_vec(lim[KNEE])}"/>',
            f'            <inertial pos="{fmt_vec(com_s)}" mass="{fmt(masses[leg + "_shank"])}" diaginertia="{fmt_vec(i_s)}"/>',
            f'            <geom type="capsule" fromto="0 0 0 0 0 {fmt(-desc.l_lower)}" size="{fmt(desc.link_radius * 0.8)}"'
            f' contype="0" group="1"{leg_look}/>',
            f'            <geom name="{leg}_foot" type="sphere" pos="0 0 {fmt(-desc.l_lower)}" size="{fmt(desc.foot_radius)}"/>',
            f'            <site name="{leg}_foot_touch" type="sphere" pos="0 0 {fmt(-desc.l_lower)}"'
            f' size="{fmt(desc.foot_radius * 1.25)}"/>',
            "          </body>",
            "        </body>",
            "      </body>",
        ]
    lines += ["    </body>", "  </worldbody>", "  <actuator>"]
    for name, jt in zip(desc.joint_names(), JOINT_TYPES * len(LEGS), strict=True):
        if standalone:
            peak = float(getattr(desc.actuators[jt], "peak_torque", desc.actuators[jt].stall_torque))
            lines.append(f'    <position name="{name}" joint="{name}" kp="{fmt(desc.kp[jt])}" kv="{fmt(desc.kd[jt])}" '
                         f'ctrlrange="{fmt_vec(lim[jt])}" forcerange="{fmt(-peak)} {fmt(peak)}"/>')
        else:
            lines.append(f'    <motor name="{name}" joint="{name}" gear="1" ctrllimited="false"/>')
    lines += ["  </actuator>", "  <sensor>"]
    for leg in LEGS:
        lines.append(f'    <touch name="{leg}_foot_touch" site="{leg}_foot_touch"/>')
    lines += ['    <touch name="trunk_touch" site="trunk_touch"/>', "  </sensor>"]
    if standalone:
        q = desc.q_stance()
        qpos = [0.0, 0.0, desc.standing_height, 1.0, 0.0, 0.0, 0.0, *q]
        lines += ["  <keyframe>", f'    <key name="stance" qpos="{fmt_vec(qpos)}" ctrl="{fmt_vec(q)}"/>', "  </keyframe>"]
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"


def _urdf_inertial(indent: str, com, mass: float, diag) -> list[str]:
    return [
        f"{indent}<inertial>",
        f'{indent}  <origin xyz="{fmt_vec(com)}" rpy="0 0 0"/>',
        f'{indent}  <mass value="{fmt(mass)}"/>',
        f'{indent}  <inertia ixx="{fmt(diag[0])}" ixy="0" ixz="0" iyy="{fmt(diag[1])}" iyz="0" izz="{fmt(diag[2])}"/>',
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
        f'    <visual><geometry><box size="{fmt_vec(half)}"/></geometry></visual>',
        f'    <collision><geometry><box size="{fmt_vec(half)}"/></geometry></collision>',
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
            f'    <origin xyz="{fmt_vec(xyz)}" rpy="0 0 0"/><axis xyz="{fmt_vec(axis)}"/>',
            f'    <limit lower="{fmt(lo)}" upper="{fmt(hi)}" effort="{fmt(effort)}" velocity="{fmt(vel)}"/>',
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
                    f'    <visual><origin xyz="0 0 {fmt(-desc.l_upper / 2)}"/><geometry>'
                    f'<cylinder radius="{fmt(desc.link_radius)}" length="{fmt(desc.l_upper)}"/></geometry></visual>'
                )
            if part == "shank":
                lines += [
                    f'    <visual><origin xyz="0 0 {fmt(-desc.l_lower / 2)}"/><geometry>'
                    f'<cylinder radius="{fmt(desc.link_radius * 0.8)}" length="{fmt(desc.l_lower)}"/></geometry></visual>',
                    f'    <collision><origin xyz="0 0 {fmt(-desc.l_lower)}"/><geometry>'
                    f'<sphere radius="{fmt(desc.foot_radius)}"/></geometry></collision>',
                ]
            lines.append("  </link>")
        lines += joint(f"{leg}_{HIP_ROLL}", "trunk", f"{leg}_hip", mount, (1, 0, 0), HIP_ROLL)
        lines += joint(f"{leg}_{HIP_PITCH}", f"{leg}_hip", f"{leg}_thigh", off, (0, 1, 0), HIP_PITCH)
        lines += joint(f"{leg}_{KNEE}", f"{leg}_thigh", f"{leg}_shank", (0, 0, -desc.l_upper), (0, 1, 0), KNEE)
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
