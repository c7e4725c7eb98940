"""A quadruped read from a URDF or MJCF file, its legs rescaled, written back as MJCF and URDF (SI units).

:meth:`ImportedQuadruped.load` finds in the file (:func:`glamdring_robot_file.assemble.assemble`)

* the **trunk**: the URDF root link (or the child of a ``world`` root through a ``floating`` joint), the MJCF body
  with the free joint; with every link fixed to it merged (composite mass, COM, inertia);
* four **legs**: every movable joint leaving the trunk starts a chain that must be three revolute (hinge) joints,
  links fixed to a chain link merged into it. Legs are named by the hip-roll joint's position in the trunk frame
  (x > 0 front, y > 0 left) and ordered FL, FR, RL, RR;
* per leg the **thigh** (everything between the hip-pitch and knee joints) and the **calf** (after the knee),
  identified by the caller's names / patterns, else by the first default naming pair that fits every leg
  (:data:`~glamdring_robot_file.assemble.DEFAULT_NAMING`), else by chain position (the 2nd and 3rd links);
* the **foot** point: a link fixed to the calf (one named ``*toe*`` / ``*foot*`` first), at its sphere's centre if
  it has one, else its origin; else the calf's sphere collision geom farthest from the knee; else the calf's
  collision geometry point farthest from the knee, moved back by the foot radius. Thigh length = |knee − hip-pitch
  joint|, calf length = |foot − knee joint|;
* the **joint types** in chain order (hip_roll, hip_pitch, knee), checked against the caller's ``joint_types``
  patterns if given, and the axes: hip_roll along ±x, hip_pitch and knee along ±y (within
  :data:`~glamdring_robot_file.assemble.AXIS_TOLERANCE_DEG`).

The description is kept in the trunk frame at zero joint angles and in glamdring's joint convention
(:mod:`glamdring_robot_quadruped.kinematics`): every axis is flipped to the +x / +y hemisphere, and
:attr:`~glamdring_robot_file.links.JointInfo.sign` records the flip (``q_glamdring = sign · q_file``), so the file's
joint limits and angles map by that sign. Joints the file leaves unlimited (URDF ``continuous``) get glamdring's
Go2-derived limits (:data:`glamdring_robot_quadruped.constants.DEFAULT_JOINT_LIMITS`).

The parts (inertials, joints, legs) are in :mod:`glamdring_robot_file.links`; the written models
(:meth:`ImportedQuadruped.to_mjcf`, :meth:`ImportedQuadruped.to_urdf`) come from :mod:`glamdring_robot_file.writers`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import attrs
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from glamdring_core.robot.design import G, stance_angles
from glamdring_robot_file import writers
from glamdring_robot_file._parse import Geom, RobotFileError, parse_mjcf, parse_urdf
from glamdring_robot_file.assemble import assemble
from glamdring_robot_file.links import Inertial, Leg, capsule, physical_inertia, scale_link_inertial
from glamdring_robot_quadruped.constants import JOINT_TYPES, LEGS, LINK_RADIUS
from glamdring_robot_quadruped.pd import PDConstants

#: Stance hip→foot height as a fraction of thigh + calf, as :func:`glamdring_robot_quadruped.morphology.stance_pose`.
STANCE_HEIGHT_FRACTION: float = 0.75


def _rot_about(axis: np.ndarray, q: float) -> np.ndarray:
    return Rotation.from_rotvec(axis * q).as_matrix()


@attrs.frozen(eq=False)
class ImportedQuadruped:
    """A quadruped from a robot file (see the module docstring for what is read and how).

    :param path: the file. :param name: robot name. :param trunk_link: the trunk's name in the file.
    :param trunk: trunk inertial (links fixed to it merged), trunk frame. :param trunk_geoms: its collision shapes.
    :param legs: FL, FR, RL, RR. :param notes: what was dropped or defaulted while reading.
    :param scale: (thigh, calf) length ratio of leg FL to the file's (1, 1 as loaded).
    """

    path: Path
    name: str
    trunk_link: str
    trunk: Inertial
    trunk_geoms: tuple[Geom, ...]
    legs: tuple[Leg, Leg, Leg, Leg]
    notes: tuple[str, ...] = ()
    scale: tuple[float, float] = (1.0, 1.0)

    # ------------------------------------------------------------------ reading
    @classmethod
    def load(cls, path: str | Path, *, thigh: str | Sequence[str] | None = None,
             calf: str | Sequence[str] | None = None,
             joint_types: Mapping[str, str | Sequence[str]] | None = None) -> ImportedQuadruped:
        """Read a quadruped URDF (``.urdf``) or MJCF (``.xml`` / ``.mjcf``).

        :param thigh: / :param calf: a name pattern (``fnmatch``, case-insensitive) matching one link per leg, or
            the four link names (any order); default :data:`~glamdring_robot_file.assemble.DEFAULT_NAMING`, then chain
            position.
        :param joint_types: joint type → pattern or joint names, checked against chain order hip_roll → hip_pitch
            → knee; default: chain order.
        :raises RobotFileError: the file is not a quadruped as described (the message names the file and what is
            missing or found).

        The thigh's and calf's collision shapes are replaced by capsules right away (as :meth:`scaled` does), so
        the feet are what touches the ground at any scale; trunk and hip shapes are the file's (meshes as boxes).
        """
        p = Path(path)
        if not p.is_file():
            raise RobotFileError(f"{p.name}: no such file ({p})")
        notes: list[str] = []
        text_head = p.read_text(errors="replace")[:4096]
        if p.suffix.lower() == ".urdf" or ("<robot" in text_head and "<mujoco" not in text_head):
            links = parse_urdf(p, notes)
            kind = "urdf"
        else:
            links = parse_mjcf(p, notes)
            kind = "mjcf"
        a = assemble(p, kind, links, notes, thigh, calf, joint_types)
        return cls(path=p, name=a.name, trunk_link=a.trunk_link, trunk=a.trunk, trunk_geoms=a.trunk_geoms,
                   legs=a.legs, notes=tuple(notes))

    # ------------------------------------------------------------------ geometry
    @property
    def thigh_length(self) -> float:
        """Mean thigh length over the legs (m)."""
        return float(np.mean([leg.thigh_length for leg in self.legs]))

    @property
    def calf_length(self) -> float:
        """Mean calf length over the legs (m)."""
        return float(np.mean([leg.calf_length for leg in self.legs]))

    @property
    def total_mass(self) -> float:
        """Robot mass (kg)."""
        return self.trunk.mass + sum(leg.mass for leg in self.legs)

    @property
    def foot_radius(self) -> float:
        """Smallest foot radius (m)."""
        return min(leg.foot_radius for leg in self.legs)

    def joint_names(self) -> list[str]:
        """The 12 written joint names, leg-major: ``FL_hip_roll, FL_hip_pitch, FL_knee, FR_...``."""
        return [f"{leg}_{jt}" for leg in LEGS for jt in JOINT_TYPES]

    def file_joint_names(self) -> list[str]:
        """The file's names of the same 12 joints."""
        return [j.file_name for leg in self.legs for j in leg.joints]

    def joint_signs(self) -> np.ndarray:
        """(12,) ±1: ``q_glamdring = sign · q_file`` per joint."""
        return np.array([j.sign for leg in self.legs for j in leg.joints], dtype=float)

    def limits_array(self) -> np.ndarray:
        """(12, 2) joint limits (rad), glamdring's convention."""
        return np.array([j.limits for leg in self.legs for j in leg.joints], dtype=float)

    def trunk_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Centre and half-extents (m) of the trunk collision geometry's bounding box (or of a 5 cm cube)."""
        if not self.trunk_geoms:
            return self.trunk.com.copy(), np.full(3, 0.05)
        pts = np.vstack([g.points() for g in self.trunk_geoms])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return (lo + hi) / 2.0, (hi - lo) / 2.0

    def foot_positions(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """(4, 3) foot centres in the trunk frame (m) at joint angles ``q`` (12, rad, glamdring's convention)."""
        q = np.asarray(q, dtype=float).reshape(len(self.legs), len(JOINT_TYPES))
        out = []
        for leg, ql in zip(self.legs, q, strict=True):
            hr, hp, kn = leg.joints
            v = _rot_about(kn.axis, ql[2]) @ (leg.foot - kn.anchor)
            v = _rot_about(hp.axis, ql[1]) @ (kn.anchor - hp.anchor + v)
            v = _rot_about(hr.axis, ql[0]) @ (hp.anchor - hr.anchor + v)
            out.append(hr.anchor + v)
        return np.array(out)

    def default_stance(self) -> np.ndarray:
        """(12,) stance angles (rad): each foot straight under its hip-pitch joint at
        :data:`STANCE_HEIGHT_FRACTION` × (thigh + calf), knee bent backward
        (:func:`glamdring_core.robot.design.stance_angles`), corrected for the file's zero pose and clipped to the joint limits."""
        q = []
        for leg in self.legs:
            lt, lc = leg.thigh_length, leg.calf_length
            sol = stance_angles(lt, lc, STANCE_HEIGHT_FRACTION * (lt + lc))
            hp, kn = sol if sol is not None else (0.0, 0.0)
            a_t, a_c = leg.zero_pose_angles()
            angles = [0.0, hp - a_t, kn - (a_c - a_t)]
            q += [float(np.clip(a, *j.limits)) for a, j in zip(angles, leg.joints, strict=True)]
        return np.array(q)

    def stance_vector(self, stance: Sequence[float] | np.ndarray | None) -> np.ndarray:
        """(12,) joint angles (rad) of ``stance``: None → :meth:`default_stance`, 3 angles → every leg, 12 as is."""
        if stance is None:
            return self.default_stance()
        s = np.asarray(stance, dtype=float).ravel()
        if s.size == len(JOINT_TYPES):
            return np.tile(s, len(self.legs))
        if s.size != len(self.legs) * len(JOINT_TYPES):
            raise ValueError(f"stance: 3 angles (every leg) or 12 (leg-major) in rad, got {s.size}")
        return s

    def standing_height(self, stance: Sequence[float] | np.ndarray | None = None) -> float:
        """Trunk-frame origin height (m) with the lowest foot sphere on the ground in the stance pose, level trunk."""
        q = self.stance_vector(stance)
        feet = self.foot_positions(q)
        radii = np.array([leg.foot_radius for leg in self.legs])
        return float(np.max(radii - feet[:, 2]))

    def default_gains(self, stance: Sequence[float] | np.ndarray | None = None) -> tuple[dict[str, float], dict[str, float]]:
        """PD gains per joint type (kp N·m/rad, kd N·m·s/rad) by :func:`glamdring_robot_quadruped.pd.tune_pd`'s rule.

        ``I_eff = I_leg + f_sup m_tot h²`` with ``I_leg`` the joint's diagonal of MuJoCo's mass matrix in the stance
        pose (the distal links' inertia about its axis) and ``h`` the hip→foot distance; ``kp = max(I_eff ω_n²,
        f_sup m_tot g l_thigh sin|θ_thigh| / max_sag)``, ``kd = 2 ζ ω_n I_eff`` (constants
        :class:`glamdring_robot_quadruped.pd.PDConstants`), averaged over the legs.
        """
        c = PDConstants()
        q = self.stance_vector(stance)
        model = mujoco.MjModel.from_xml_string(self.to_mjcf(stance=q))
        data = mujoco.MjData(model)
        data.qpos[7:] = q
        mujoco.mj_forward(model, data)
        diag = np.zeros(model.nv)
        unit, col = np.zeros(model.nv), np.zeros(model.nv)
        for i in range(6, model.nv):  # M e_i (mj_mulM's signature is the same across MuJoCo 3 and 4)
            unit[:] = 0.0
            unit[i] = 1.0
            mujoco.mj_mulM(model, data, col, unit)
            diag[i] = col[i]
        i_leg = (diag[6:] - model.dof_armature[6:]).reshape(len(self.legs), len(JOINT_TYPES))
        m_sup = c.supported_fraction * self.total_mass
        feet = self.foot_positions(q)
        kp: dict[str, float] = {}
        kd: dict[str, float] = {}
        for k, jt in enumerate(JOINT_TYPES):
            kps, kds = [], []
            for li, leg in enumerate(self.legs):
                h = float(np.linalg.norm(feet[li] - leg.joints[1].anchor))
                i_eff = float(i_leg[li, k]) + m_sup * h * h
                theta = abs(q[li * 3 + 1] + leg.zero_pose_angles()[0])
                kp_static = m_sup * G * leg.thigh_length * math.sin(theta) / c.max_sag
                kps.append(max(i_eff * c.omega_n**2, kp_static))
                kds.append(2.0 * c.zeta * c.omega_n * i_eff)
            kp[jt], kd[jt] = float(np.mean(kps)), float(np.mean(kds))
        return kp, kd

    # ------------------------------------------------------------------ scaling
    def scaled(self, l_thigh: float, l_calf: float) -> ImportedQuadruped:
        """Every leg's thigh and calf set to ``l_thigh`` / ``l_calf`` (m); trunk and hips unchanged.

        Each link is stretched along its own axis (thigh: hip-pitch → knee joint; calf: knee → foot) by the length
        ratio with :func:`scale_link_inertial` (mass ∝ length, COM moved in proportion, inertia by the stretched
        second moments); the knee joint and everything below the thigh, and the foot (its mass and inertia not
        scaled), move along that axis. Collision geometry of thigh and calf: a capsule joint → joint / joint →
        foot (radius :data:`glamdring_robot_quadruped.constants.LINK_RADIUS`; the calf's no wider than the foot so the
        foot sphere touches first); the foot a sphere of its file radius.
        """
        for name, v in (("l_thigh", l_thigh), ("l_calf", l_calf)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: a finite length > 0 m, got {v!r}")
        legs = []
        for leg in self.legs:
            hr, hp, kn = leg.joints
            ut = (kn.anchor - hp.anchor) / leg.thigh_length
            uc = (leg.foot - kn.anchor) / leg.calf_length
            st, sc = l_thigh / leg.thigh_length, l_calf / leg.calf_length
            thigh = scale_link_inertial(leg.thigh, hp.anchor, ut, st)
            knee_new = hp.anchor + ut * l_thigh
            shift = knee_new - kn.anchor
            calf = scale_link_inertial(leg.calf.translated(shift), knee_new, uc, sc)
            foot_new = knee_new + uc * l_calf
            foot_in = leg.foot_inertial.translated(foot_new - leg.foot) if leg.foot_inertial is not None else None
            legs.append(attrs.evolve(
                leg, joints=(hr, hp, attrs.evolve(kn, anchor=knee_new)), thigh=thigh, calf=calf,
                foot_inertial=foot_in, foot=foot_new,
                thigh_geoms=(capsule(hp.anchor, knee_new, LINK_RADIUS),),
                calf_geoms=(capsule(knee_new, foot_new, min(0.8 * LINK_RADIUS, leg.foot_radius)),)))
        s0 = self.legs[0]
        return attrs.evolve(self, legs=(legs[0], legs[1], legs[2], legs[3]),
                            scale=(self.scale[0] * l_thigh / s0.thigh_length, self.scale[1] * l_calf / s0.calf_length))

    # ------------------------------------------------------------------ motors
    def with_motor_masses(self, delta: Mapping[str, float], where: ImportedQuadruped | None = None
                          ) -> ImportedQuadruped:
        """Every leg's motors made heavier by ``delta`` (kg per joint type; negative: lighter): the hip-roll motors
        in the trunk, the hip-pitch motor in the hip link, the knee motor in the thigh link (coaxial with the hip,
        driving the knee through a linkage, as on the A1, the Go2 and the Mini Cheetah). Each change is a point mass
        at the centre of mass of that link in ``where`` (default: this robot; the file's robot for a scaled one):
        a file gives no motor position, and a joint axis fixes none along itself, while a link that holds a motor
        has its centre of mass near it — so taking a motor out leaves the link's centre of mass and rotational
        inertia as they were, and putting one back at the same point restores the file's link exactly.
        ``ValueError`` when a link would keep less than 5 % of its mass."""
        ref = self if where is None else where

        def moved(inert: Inertial, at: np.ndarray, dm: float, what: str) -> Inertial:
            if dm == 0.0:
                return inert
            if inert.mass + dm <= 0.05 * inert.mass:
                raise ValueError(f"{what}: the file's motors ({-dm:.3f} kg) weigh as much as the link "
                                 f"({inert.mass:.3f} kg)")
            out = Inertial.combine([inert, Inertial(float(dm), at.copy(), np.zeros((3, 3)))])
            return Inertial(out.mass, out.com, physical_inertia(out.inertia)[0])

        d_hr, d_hp, d_kn = (float(delta.get(j, 0.0)) for j in ("hip_roll", "hip_pitch", "knee"))
        trunk = moved(self.trunk, ref.trunk.com, 4.0 * d_hr, f"trunk '{self.trunk_link}'")
        legs = [attrs.evolve(leg, hip=moved(leg.hip, r.hip.com, d_hp, f"hip link '{leg.hip_link}'"),
                             thigh=moved(leg.thigh, r.thigh.com, d_kn, f"thigh link '{leg.thigh_link}'"))
                for leg, r in zip(self.legs, ref.legs, strict=True)]
        return attrs.evolve(self, trunk=trunk, legs=(legs[0], legs[1], legs[2], legs[3]))

    # ------------------------------------------------------------------ writers
    def to_mjcf(self, friction: float = 1.0, timestep: float = 0.005, actuators: Mapping[str, Any] | None = None,
                kp: Mapping[str, float] | None = None, kd: Mapping[str, float] | None = None,
                stance: Sequence[float] | np.ndarray | None = None, standalone: bool = False) -> str:
        """MJCF of this robot on a floor plane (:func:`glamdring_robot_file.writers.to_mjcf`, which says how)."""
        return writers.to_mjcf(self, friction=friction, timestep=timestep, actuators=actuators, kp=kp, kd=kd,
                               stance=stance, standalone=standalone)

    def to_urdf(self, actuators: Mapping[str, Any] | None = None) -> str:
        """URDF of this robot, the same bodies as :meth:`to_mjcf` (:func:`glamdring_robot_file.writers.to_urdf`)."""
        return writers.to_urdf(self, actuators=actuators)
