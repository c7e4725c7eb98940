"""The ``file`` family's MJCF and URDF writers: an :class:`~glamdring_robot_file.quadruped.ImportedQuadruped` as a
model for MuJoCo and for PyBullet, behind :meth:`glamdring_robot_file.description.FileRobotDescription.to_mjcf` /
``to_urdf`` (and the robot's own :meth:`~glamdring_robot_file.quadruped.ImportedQuadruped.to_mjcf` / ``to_urdf``).

Written models follow :mod:`glamdring_robot_quadruped.writers`, with its number formatting (:func:`fmt`,
:func:`fmt_vec`): bodies ``trunk`` (free joint ``root``), ``{leg}_hip``, ``{leg}_thigh``, ``{leg}_shank``; joints
``{leg}_hip_roll``, ``{leg}_hip_pitch``, ``{leg}_knee`` leg-major; foot sphere geom ``{leg}_foot`` and touch site
``{leg}_foot_touch``; ``trunk_touch``; explicit inertials; no mesh file (trunk and hip collision meshes are bounding
boxes, thigh and calf are primitives, see :meth:`~glamdring_robot_file.quadruped.ImportedQuadruped.scaled`); visual
geometry is not carried over. Robot geoms collide only with the floor.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any
from xml.sax.saxutils import quoteattr

import numpy as np
from scipy.spatial.transform import Rotation

from glamdring_robot_file._parse import Geom, mat_to_quat
from glamdring_robot_file.links import Inertial, JointInfo, Leg
from glamdring_robot_quadruped.constants import JOINT_ARMATURE, JOINT_TYPES, LEGS, MJ_SOLREF, MJ_TORSION_ROLL
from glamdring_robot_quadruped.writers import fmt, fmt_vec

if TYPE_CHECKING:  # the robot's own to_mjcf/to_urdf call these writers
    from glamdring_robot_file.quadruped import ImportedQuadruped


#: One written body: (name, origin in the trunk frame (m), inertial, collision geoms, the joint above it).
_Body = tuple[str, np.ndarray, Inertial, tuple[Geom, ...], JointInfo]


def _efforts(robot: ImportedQuadruped, actuators: Mapping[str, Any] | None) -> list[tuple[float | None, float | None]]:
    """Per joint (leg-major): (effort N·m, velocity rad/s) from ``actuators`` (peak or stall torque, no-load speed)
    or, without them, the file's limits; None where neither gives one."""
    out = []
    for leg in robot.legs:
        for j in leg.joints:
            if actuators is not None:
                act = actuators[j.joint_type]
                peak = getattr(act, "peak_torque", None) or getattr(act, "stall_torque", None)
                speed = getattr(act, "no_load_speed", None)
                out.append((float(peak) if peak else None, float(speed) if speed else None))
            else:
                out.append((j.effort, j.velocity))
    return out


def _bodies(robot: ImportedQuadruped) -> list[tuple[Leg, list[_Body]]]:
    """Per leg: (body name, body origin in the trunk frame, inertial, geoms, joint) for hip, thigh, shank."""
    out = []
    for leg_name, leg in zip(LEGS, robot.legs, strict=True):
        shank = Inertial.combine([leg.calf] + ([leg.foot_inertial] if leg.foot_inertial is not None else []))
        out.append((leg, [
            (f"{leg_name}_hip", leg.joints[0].anchor, leg.hip, leg.hip_geoms, leg.joints[0]),
            (f"{leg_name}_thigh", leg.joints[1].anchor, leg.thigh, leg.thigh_geoms, leg.joints[1]),
            (f"{leg_name}_shank", leg.joints[2].anchor, shank, leg.calf_geoms, leg.joints[2]),
        ]))
    return out


def _rpy(rot: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (rad) of a rotation; at gimbal lock scipy picks yaw = 0, still the same rotation."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return Rotation.from_matrix(rot).as_euler("xyz")


def to_mjcf(robot: ImportedQuadruped, friction: float = 1.0, timestep: float = 0.005,
            actuators: Mapping[str, Any] | None = None, kp: Mapping[str, float] | None = None,
            kd: Mapping[str, float] | None = None,
            stance: Sequence[float] | np.ndarray | None = None, standalone: bool = False) -> str:
    """MJCF of ``robot`` on a floor plane, :func:`glamdring_robot_quadruped.writers.to_mjcf`'s conventions.

    ``standalone=False``: ``motor`` actuators (gear 1, unlimited ctrl), what glamdring's backend drives with its
    own PD law (``actuators`` unused, ``kp``/``kd`` refused). ``standalone=True``: ``position`` actuators with
    ``kp``/``kd`` per joint type (N·m/rad, N·m·s/rad; default the robot's
    :meth:`~glamdring_robot_file.quadruped.ImportedQuadruped.default_gains`), ``ctrlrange`` the joint range,
    ``forcerange`` ± the actuator's peak (or stall) torque — ``actuators`` maps joint type → an object with
    ``peak_torque`` / ``stall_torque`` (N·m); without it the file's effort limits, where given.

    The ``stance`` keyframe (both modes): trunk level at the robot's
    :meth:`~glamdring_robot_file.quadruped.ImportedQuadruped.standing_height`, joints at ``stance`` (3 angles for
    every leg or 12, rad; default :meth:`~glamdring_robot_file.quadruped.ImportedQuadruped.default_stance`),
    ``ctrl`` = the stance angles in standalone mode.

    Friction ``friction`` (sliding) with MuJoCo's torsional/rolling defaults; time step ``timestep`` (s),
    Euler; joints with :data:`glamdring_robot_quadruped.constants.JOINT_ARMATURE`, no damping or friction loss.
    """
    if not standalone and (kp is not None or kd is not None):
        raise ValueError("kp/kd are the gains of standalone=True position actuators; the motor model's PD law "
                         "is the backend's")
    q = robot.stance_vector(stance)
    z0 = robot.standing_height(q)
    tor, rol = MJ_TORSION_ROLL
    fr = f"{fmt(friction)} {tor} {rol}"
    lines = [
        f"<mujoco model={quoteattr(robot.name)}>",
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{fmt(timestep)}" gravity="0 0 -9.81" integrator="Euler"/>',
        f'  <default><geom contype="1" conaffinity="0" condim="3" friction="{fr}" solref="{fmt_vec(MJ_SOLREF)}"/>'
        f'<joint damping="0" armature="{fmt(JOINT_ARMATURE)}" frictionloss="0"/></default>',
        "  <worldbody>",
        f'    <geom name="floor" type="plane" size="0 0 0.05" contype="0" conaffinity="1" friction="{fr}"/>',
    ]
    if standalone:
        lines.append('    <light name="sun" pos="0 0 4" dir="0 0.3 -1" directional="true"/>')

    def inertial(ind: str, inert: Inertial, origin: np.ndarray) -> str:
        i = inert.inertia
        full = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
        return f'{ind}<inertial pos="{fmt_vec(inert.com - origin)}" mass="{fmt(inert.mass)}" fullinertia="{fmt_vec(full)}"/>'

    def geom(ind: str, g: Geom, origin: np.ndarray, name: str = "") -> str:
        size = g.size if g.kind in ("box", "sphere") else g.size[:2]
        nm = f" name={quoteattr(name)}" if name else ""
        return (f'{ind}<geom{nm} type="{g.kind}" size="{fmt_vec(size)}" pos="{fmt_vec(g.pos - origin)}" '
                f'quat="{fmt_vec(mat_to_quat(g.rot))}"/>')

    centre, half = robot.trunk_box()
    lines += [
        f'    <body name="trunk" pos="0 0 {fmt(z0)}">',
        '      <freejoint name="root"/>',
        inertial("      ", robot.trunk, np.zeros(3)),
        *[geom("      ", g, np.zeros(3), "trunk" if k == 0 else f"trunk_{k}") for k, g in enumerate(robot.trunk_geoms)],
        f'      <site name="trunk_touch" type="box" pos="{fmt_vec(centre)}" size="{fmt_vec(half + 0.005)}"/>',
    ]
    if standalone:
        lines.append('      <camera name="track" mode="trackcom" pos="0.6 -1.6 0.55" xyaxes="0.94 0.34 0 -0.1 0.28 0.95"/>')
    for leg, bodies in _bodies(robot):
        parent_origin = np.zeros(3)
        ind = "      "
        for bname, origin, inert, geoms, j in bodies:
            lines += [
                f'{ind}<body name="{bname}" pos="{fmt_vec(origin - parent_origin)}">',
                f'{ind}  <joint name="{bname[:2]}_{j.joint_type}" type="hinge" axis="{fmt_vec(j.axis)}" '
                f'range="{fmt_vec(j.limits)}"/>',
                inertial(ind + "  ", inert, origin),
                *[geom(ind + "  ", g, origin) for g in geoms],
            ]
            parent_origin = origin
            ind += "  "
        fp = leg.foot - parent_origin
        lines += [
            f'{ind}<geom name="{bodies[0][0][:2]}_foot" type="sphere" pos="{fmt_vec(fp)}" size="{fmt(leg.foot_radius)}"/>',
            f'{ind}<site name="{bodies[0][0][:2]}_foot_touch" type="sphere" pos="{fmt_vec(fp)}" '
            f'size="{fmt(leg.foot_radius * 1.25)}"/>',
        ]
        for _ in bodies:
            ind = ind[:-2]
            lines.append(f"{ind}</body>")
    lines += ["    </body>", "  </worldbody>", "  <actuator>"]
    efforts = _efforts(robot, actuators)
    if standalone and (kp is None or kd is None):
        dkp, dkd = robot.default_gains(q)
        kp, kd = kp or dkp, kd or dkd
    for k, name in enumerate(robot.joint_names()):
        jt = JOINT_TYPES[k % 3]
        if standalone:
            assert kp is not None and kd is not None
            lo, hi = robot.limits_array()[k]
            peak = efforts[k][0]
            frc = f' forcerange="{fmt(-peak)} {fmt(peak)}"' if peak else ""
            lines.append(f'    <position name="{name}" joint="{name}" kp="{fmt(kp[jt])}" kv="{fmt(kd[jt])}" '
                         f'ctrlrange="{fmt(lo)} {fmt(hi)}"{frc}/>')
        else:
            lines.append(f'    <motor name="{name}" joint="{name}" gear="1" ctrllimited="false"/>')
    lines += ["  </actuator>", "  <sensor>"]
    lines += [f'    <touch name="{leg}_foot_touch" site="{leg}_foot_touch"/>' for leg in LEGS]
    lines += ['    <touch name="trunk_touch" site="trunk_touch"/>', "  </sensor>"]
    qpos = [0.0, 0.0, z0, 1.0, 0.0, 0.0, 0.0, *q]
    ctrl = f' ctrl="{fmt_vec(q)}"' if standalone else ""
    lines += ["  <keyframe>", f'    <key name="stance" qpos="{fmt_vec(qpos)}"{ctrl}/>', "  </keyframe>", "</mujoco>"]
    return "\n".join(lines) + "\n"


def to_urdf(robot: ImportedQuadruped, actuators: Mapping[str, Any] | None = None) -> str:
    """URDF of the same bodies, masses, COMs, inertias, joints and collision shapes as :func:`to_mjcf` (no floor).

    Link frames are trunk-aligned at each joint; an inertial is written in its principal axes (``origin rpy``,
    diagonal ``inertia``) so no engine drops off-diagonal terms. Joints are ``revolute`` with glamdring's limits,
    ``effort``/``velocity`` from ``actuators`` (``peak_torque`` or ``stall_torque`` / ``no_load_speed``) or the
    file (0 where neither gives one), ``damping=0 friction=0``. Capsules are written as cylinders (URDF has no
    capsule). Load in PyBullet with ``URDF_USE_INERTIA_FROM_FILE``; place the base at the robot's
    :meth:`~glamdring_robot_file.quadruped.ImportedQuadruped.standing_height`.
    """
    lines = ['<?xml version="1.0"?>', f"<robot name={quoteattr(robot.name)}>"]

    def link(name: str, inert: Inertial, origin: np.ndarray, geoms: Sequence[Geom]) -> list[str]:
        vals, vecs = np.linalg.eigh(0.5 * (inert.inertia + inert.inertia.T))
        if np.linalg.det(vecs) < 0:
            vecs[:, 0] = -vecs[:, 0]
        rpy = _rpy(vecs)
        vals = np.maximum(vals, 1e-9)
        out = [f"  <link name={quoteattr(name)}>", "    <inertial>",
               f'      <origin xyz="{fmt_vec(inert.com - origin)}" rpy="{fmt_vec(rpy)}"/>',
               f'      <mass value="{fmt(inert.mass)}"/>',
               f'      <inertia ixx="{fmt(vals[0])}" ixy="0" ixz="0" iyy="{fmt(vals[1])}" iyz="0" izz="{fmt(vals[2])}"/>',
               "    </inertial>"]
        for g in geoms:
            if g.kind == "box":
                shape = f'<box size="{fmt_vec(2.0 * np.array(g.size))}"/>'
            elif g.kind == "sphere":
                shape = f'<sphere radius="{fmt(g.size[0])}"/>'
            else:
                shape = f'<cylinder radius="{fmt(g.size[0])}" length="{fmt(2.0 * g.size[1])}"/>'
            org = f'<origin xyz="{fmt_vec(g.pos - origin)}" rpy="{fmt_vec(_rpy(g.rot))}"/>'
            out += [f"    <visual>{org}<geometry>{shape}</geometry></visual>",
                    f"    <collision>{org}<geometry>{shape}</geometry></collision>"]
        return out + ["  </link>"]

    lines += link("trunk", robot.trunk, np.zeros(3), robot.trunk_geoms)
    efforts = _efforts(robot, actuators)
    k = 0
    for leg, bodies in _bodies(robot):
        parent, parent_origin = "trunk", np.zeros(3)
        for b, (bname, origin, inert, geoms, j) in enumerate(bodies):
            extra = list(geoms)
            if b == 2:
                extra.append(Geom("sphere", (leg.foot_radius,), leg.foot.copy(), np.eye(3)))
            lines += link(bname, inert, origin, extra)
            effort, vel = efforts[k]
            k += 1
            lo, hi = j.limits
            jname = f"{bname[:2]}_{j.joint_type}"
            lines += [
                f"  <joint name={quoteattr(jname)} type=\"revolute\">",
                f'    <parent link="{parent}"/><child link="{bname}"/>',
                f'    <origin xyz="{fmt_vec(origin - parent_origin)}" rpy="0 0 0"/><axis xyz="{fmt_vec(j.axis)}"/>',
                f'    <limit lower="{fmt(lo)}" upper="{fmt(hi)}" effort="{fmt(effort or 0.0)}" velocity="{fmt(vel or 0.0)}"/>',
                '    <dynamics damping="0" friction="0"/>',
                "  </joint>",
            ]
            parent, parent_origin = bname, origin
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
