"""A quadruped read from a URDF or MJCF file, its legs rescaled, written back as MJCF and URDF (SI units).

:meth:`ImportedQuadruped.load` finds in the file

* the **trunk**: the URDF root link (or the child of a ``world`` root through a ``floating`` joint), the MJCF body
  with the free joint; with every link fixed to it merged (composite mass, COM, inertia);
* four **legs**: every movable joint leaving the trunk starts a chain that must be three revolute (hinge) joints,
  links fixed to a chain link merged into it. Legs are named by the hip-roll joint's position in the trunk frame
  (x > 0 front, y > 0 left) and ordered FL, FR, RL, RR;
* per leg the **thigh** (everything between the hip-pitch and knee joints) and the **calf** (after the knee),
  identified by the caller's names / patterns, else by the first default naming pair that fits every leg
  (:data:`DEFAULT_NAMING`), else by chain position (the 2nd and 3rd links);
* the **foot** point: a link fixed to the calf (one named ``*toe*`` / ``*foot*`` first), at its sphere's centre if
  it has one, else its origin; else the calf's sphere collision geom farthest from the knee; else the calf's
  collision geometry point farthest from the knee, moved back by the foot radius. Thigh length = |knee − hip-pitch
  joint|, calf length = |foot − knee joint|;
* the **joint types** in chain order (hip_roll, hip_pitch, knee), checked against the caller's ``joint_types``
  patterns if given, and the axes: hip_roll along ±x, hip_pitch and knee along ±y (within :data:`AXIS_TOLERANCE_DEG`).

The description is kept in the trunk frame at zero joint angles and in glamdring's joint convention
(:mod:`glamdring_robot_quadruped.kinematics`): every axis is flipped to the +x / +y hemisphere, and :attr:`JointInfo.sign`
records the flip (``q_glamdring = sign · q_file``), so the file's joint limits and angles map by that sign. Joints
the file leaves unlimited (URDF ``continuous``) get glamdring's Go2-derived limits
(:data:`glamdring_robot_quadruped.description.DEFAULT_JOINT_LIMITS`).

Written models (:meth:`ImportedQuadruped.to_mjcf`, :meth:`ImportedQuadruped.to_urdf`) follow
:mod:`glamdring_robot_quadruped.writers`: bodies ``trunk`` (free joint ``root``), ``{leg}_hip``, ``{leg}_thigh``,
``{leg}_shank``; joints ``{leg}_hip_roll``, ``{leg}_hip_pitch``, ``{leg}_knee`` leg-major; foot sphere geom
``{leg}_foot`` and touch site ``{leg}_foot_touch``; ``trunk_touch``; explicit inertials; no mesh file (trunk and hip
collision meshes are bounding boxes, thigh and calf are primitives, see :meth:`ImportedQuadruped.scaled`); visual
geometry is not carried over. Robot geoms collide only with the floor.
"""

from __future__ import annotations

import fnmatch
import math
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import attrs
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from glamdring_robot_file._parse import Geom, RawLink, RobotFileError, mat_to_quat, parse_mjcf, parse_urdf
from glamdring_robot_quadruped.description import DEFAULT_JOINT_LIMITS, LINK_RADIUS
from glamdring_robot_quadruped.kinematics import JOINT_TYPES, LEGS, stance_angles
from glamdring_robot_quadruped.morphology import G
from glamdring_robot_quadruped.pd import PDConstants
from glamdring_robot_quadruped.writers import JOINT_ARMATURE, MJ_SOLREF, MJ_TORSION_ROLL

#: Default (thigh, calf) naming patterns, tried in order (``fnmatch``, case-insensitive); the last is glamdring's own.
DEFAULT_NAMING: tuple[tuple[str, str], ...] = (("*_thigh", "*_calf"), ("*_upper", "*_lower"), ("thigh_*", "shank_*"),
                                              ("*_thigh", "*_shank"))
#: Foot link name patterns preferred among the links fixed to the calf.
FOOT_PATTERNS: tuple[str, ...] = ("*toe*", "*foot*")
#: Foot sphere radius (m) where the file has none: glamdring's foot (:data:`glamdring_robot_quadruped.morphology.FOOT_RADIUS`).
DEFAULT_FOOT_RADIUS: float = 0.02
#: Largest angle (deg) between a joint axis and its expected ±x / ±y direction in the trunk frame.
AXIS_TOLERANCE_DEG: float = 20.0
#: Expected axis direction per joint type in the trunk frame (glamdring's convention).
EXPECTED_AXES: dict[str, np.ndarray] = {"hip_roll": np.array([1.0, 0.0, 0.0]), "hip_pitch": np.array([0.0, 1.0, 0.0]),
                                        "knee": np.array([0.0, 1.0, 0.0])}
#: Stance hip→foot height as a fraction of thigh + calf, as :func:`glamdring_robot_quadruped.morphology.stance_pose`.
STANCE_HEIGHT_FRACTION: float = 0.75


def _err(path: Path, msg: str) -> RobotFileError:
    return RobotFileError(f"{path.name}: {msg}")


@attrs.frozen(eq=False)
class Inertial:
    """Mass (kg), centre of mass (m) and 3×3 inertia about the COM (kg·m²), in the trunk frame at zero angles."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    @staticmethod
    def combine(parts: Sequence[Inertial]) -> Inertial:
        """The composite rigid body (parallel-axis theorem)."""
        m = float(sum(p.mass for p in parts))
        if m <= 0:
            return Inertial(0.0, np.zeros(3), np.zeros((3, 3)))
        c = sum((p.mass * p.com for p in parts), np.zeros(3)) / m
        i = np.zeros((3, 3))
        for p in parts:
            d = p.com - c
            i += p.inertia + p.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
        return Inertial(m, c, i)

    def translated(self, d: np.ndarray) -> Inertial:
        return Inertial(self.mass, self.com + d, self.inertia.copy())


@attrs.frozen(eq=False)
class JointInfo:
    """One leg joint as written: glamdring's convention (axis in the +x / +y hemisphere).

    :param file_name: the joint's name in the file. :param joint_type: ``hip_roll`` / ``hip_pitch`` / ``knee``.
    :param anchor: a point of the axis, trunk frame at zero angles (m). :param axis: unit axis, trunk frame.
    :param sign: +1 if the file's axis already points that way, −1 if flipped: ``q_glamdring = sign · q_file``.
    :param limits: (lower, upper) in rad, glamdring's convention. :param limits_from_file: False where the file gave
        none and glamdring's defaults were used. :param effort: N·m and :param velocity: rad/s from the file, or None.
    """

    file_name: str
    joint_type: str
    anchor: np.ndarray
    axis: np.ndarray
    sign: int
    limits: tuple[float, float]
    limits_from_file: bool
    effort: float | None
    velocity: float | None


@attrs.frozen(eq=False)
class Leg:
    """One leg: its joints (hip_roll, hip_pitch, knee), link names in the file, bodies and foot (trunk frame, SI).

    ``calf`` excludes the foot link's mass (``foot_inertial``), which moves with the foot without being scaled.
    Geoms: ``hip_geoms`` from the file (meshes as boxes); ``thigh_geoms`` / ``calf_geoms`` the primitives written.
    """

    name: str
    joints: tuple[JointInfo, JointInfo, JointInfo]
    hip_link: str
    thigh_link: str
    calf_link: str
    foot_link: str | None
    hip: Inertial
    thigh: Inertial
    calf: Inertial
    foot_inertial: Inertial | None
    foot: np.ndarray
    foot_radius: float
    hip_geoms: tuple[Geom, ...]
    thigh_geoms: tuple[Geom, ...]
    calf_geoms: tuple[Geom, ...]

    @property
    def thigh_length(self) -> float:
        """Hip-pitch joint → knee joint (m)."""
        return float(np.linalg.norm(self.joints[2].anchor - self.joints[1].anchor))

    @property
    def calf_length(self) -> float:
        """Knee joint → foot centre (m)."""
        return float(np.linalg.norm(self.foot - self.joints[2].anchor))

    @property
    def mass(self) -> float:
        """Hip + thigh + calf + foot (kg)."""
        return self.hip.mass + self.thigh.mass + self.calf.mass + (self.foot_inertial.mass if self.foot_inertial else 0.0)

    def zero_pose_angles(self) -> tuple[float, float]:
        """Sagittal directions (rad) of thigh and calf at zero angles: rotation about +y that takes −z onto them."""
        vt = self.joints[2].anchor - self.joints[1].anchor
        vc = self.foot - self.joints[2].anchor
        return math.atan2(-vt[0], -vt[2]), math.atan2(-vc[0], -vc[2])


def scale_link_inertial(inert: Inertial, origin: np.ndarray, u: np.ndarray, s: float) -> Inertial:
    """A link stretched by ``s`` along its axis ``u`` from ``origin``, keeping its cross-section and linear density.

    Mass ``m' = s m``; COM moved along ``u`` in proportion (``c' = o + S (c − o)``, ``S = 1 + (s − 1) u uᵀ``);
    second moments ``Σ = ∫ r rᵀ dm`` about the COM become ``Σ' = s S Σ S`` and ``I' = tr(Σ') 1 − Σ'``. For a rod along
    ``u`` that is ``I_transverse ∝ m (3 r² + l²)/12`` → its ``l²`` part ∝ s³ and ``I_axial ∝ m`` ∝ s — because mass
    spreads uniformly along a longer link of the same section (the built-in robot's rule, ``m = ρ l``).
    """
    smat = np.eye(3) + (s - 1.0) * np.outer(u, u)
    sigma = 0.5 * np.trace(inert.inertia) * np.eye(3) - inert.inertia
    sigma2 = s * smat @ sigma @ smat
    return Inertial(s * inert.mass, origin + smat @ (inert.com - origin), np.trace(sigma2) * np.eye(3) - sigma2)


def physical_inertia(inertia: np.ndarray) -> tuple[np.ndarray, bool]:
    """The nearest physical inertia (kg·m²) and whether it changed: the second moments ``Σ = tr(I)/2 · 1 − I`` of a
    real body are ≥ 0 (the triangle inequality ``I_a + I_b ≥ I_c``), which MuJoCo enforces; negative ones
    (rounding in the file) are raised to a floor of 1e-4 · tr(Σ), which keeps a rescaled link strictly physical."""
    i = 0.5 * (inertia + inertia.T)
    sigma = 0.5 * np.trace(i) * np.eye(3) - i
    vals, vecs = np.linalg.eigh(sigma)
    if vals.min() >= -1e-12 * max(1.0, float(np.trace(i))):
        return i, False
    sigma = vecs @ np.diag(np.maximum(vals, 1e-4 * max(float(vals.sum()), 1e-12))) @ vecs.T
    return np.trace(sigma) * np.eye(3) - sigma, True


def _capsule(a: np.ndarray, b: np.ndarray, r: float) -> Geom:
    """A capsule from point a to point b (radius r)."""
    v = b - a
    z = v / np.linalg.norm(v)
    rot = Rotation.align_vectors([z], [[0.0, 0.0, 1.0]])[0].as_matrix()
    return Geom("capsule", (r, float(np.linalg.norm(v)) / 2.0), (a + b) / 2.0, rot)


def _f(x: float) -> str:
    return repr(float(x))


def _v(a: Any) -> str:
    return " ".join(_f(x) for x in a)


def _rpy(rot: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (rad) of a rotation; at gimbal lock scipy picks yaw = 0, still the same rotation."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return Rotation.from_matrix(rot).as_euler("xyz")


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
            the four link names (any order); default :data:`DEFAULT_NAMING`, then chain position.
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
        return _build(p, kind, links, notes, thigh, calf, joint_types)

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
        :data:`STANCE_HEIGHT_FRACTION` × (thigh + calf), knee bent backward (:func:`glamdring_robot_quadruped.kinematics.
        stance_angles`), corrected for the file's zero pose and clipped to the joint limits."""
        q = []
        for leg in self.legs:
            lt, lc = leg.thigh_length, leg.calf_length
            sol = stance_angles(lt, lc, STANCE_HEIGHT_FRACTION * (lt + lc))
            hp, kn = sol if sol is not None else (0.0, 0.0)
            a_t, a_c = leg.zero_pose_angles()
            angles = [0.0, hp - a_t, kn - (a_c - a_t)]
            q += [float(np.clip(a, *j.limits)) for a, j in zip(angles, leg.joints, strict=True)]
        return np.array(q)

    def _stance_vector(self, stance: Sequence[float] | np.ndarray | None) -> np.ndarray:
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
        q = self._stance_vector(stance)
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
        q = self._stance_vector(stance)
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
        foot (radius :data:`glamdring_robot_quadruped.description.LINK_RADIUS`; the calf's no wider than the foot so the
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
                thigh_geoms=(_capsule(hp.anchor, knee_new, LINK_RADIUS),),
                calf_geoms=(_capsule(knee_new, foot_new, min(0.8 * LINK_RADIUS, leg.foot_radius)),)))
        s0 = self.legs[0]
        return attrs.evolve(self, legs=(legs[0], legs[1], legs[2], legs[3]),
                            scale=(self.scale[0] * l_thigh / s0.thigh_length, self.scale[1] * l_calf / s0.calf_length))

    # ------------------------------------------------------------------ writers
    def _efforts(self, actuators: Mapping[str, Any] | None) -> list[tuple[float | None, float | None]]:
        out = []
        for leg in self.legs:
            for j in leg.joints:
                if actuators is not None:
                    act = actuators[j.joint_type]
                    peak = getattr(act, "peak_torque", None) or getattr(act, "stall_torque", None)
                    speed = getattr(act, "no_load_speed", None)
                    out.append((float(peak) if peak else None, float(speed) if speed else None))
                else:
                    out.append((j.effort, j.velocity))
        return out

    def _bodies(self) -> list[tuple[Leg, list[tuple[str, np.ndarray, Inertial, tuple[Geom, ...], JointInfo]]]]:
        """Per leg: (body name, body origin in the trunk frame, inertial, geoms, joint) for hip, thigh, shank."""
        out = []
        for leg_name, leg in zip(LEGS, self.legs, strict=True):
            shank = Inertial.combine([leg.calf] + ([leg.foot_inertial] if leg.foot_inertial is not None else []))
            out.append((leg, [
                (f"{leg_name}_hip", leg.joints[0].anchor, leg.hip, leg.hip_geoms, leg.joints[0]),
                (f"{leg_name}_thigh", leg.joints[1].anchor, leg.thigh, leg.thigh_geoms, leg.joints[1]),
                (f"{leg_name}_shank", leg.joints[2].anchor, shank, leg.calf_geoms, leg.joints[2]),
            ]))
        return out

    def _trunk_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Centre and half-extents (m) of the trunk collision geometry's bounding box (or of a 5 cm cube)."""
        if not self.trunk_geoms:
            return self.trunk.com.copy(), np.full(3, 0.05)
        pts = np.vstack([g.points() for g in self.trunk_geoms])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return (lo + hi) / 2.0, (hi - lo) / 2.0

    def to_mjcf(self, friction: float = 1.0, timestep: float = 0.005, actuators: Mapping[str, Any] | None = None,
                kp: Mapping[str, float] | None = None, kd: Mapping[str, float] | None = None,
                stance: Sequence[float] | np.ndarray | None = None, standalone: bool = False) -> str:
        """MJCF of the robot on a floor plane, :func:`glamdring_robot_quadruped.writers.to_mjcf`'s conventions.

        ``standalone=False``: ``motor`` actuators (gear 1, unlimited ctrl), what glamdring's backend drives with its
        own PD law (``actuators`` unused, ``kp``/``kd`` refused). ``standalone=True``: ``position`` actuators with
        ``kp``/``kd`` per joint type (N·m/rad, N·m·s/rad; default :meth:`default_gains`), ``ctrlrange`` the joint
        range, ``forcerange`` ± the actuator's peak (or stall) torque — ``actuators`` maps joint type → an object
        with ``peak_torque`` / ``stall_torque`` (N·m); without it the file's effort limits, where given.

        The ``stance`` keyframe (both modes): trunk level at :meth:`standing_height`, joints at ``stance`` (3 angles
        for every leg or 12, rad; default :meth:`default_stance`), ``ctrl`` = the stance angles in standalone mode.

        Friction ``friction`` (sliding) with MuJoCo's torsional/rolling defaults; time step ``timestep`` (s),
        Euler; joints with :data:`glamdring_robot_quadruped.writers.JOINT_ARMATURE`, no damping or friction loss.
        """
        if not standalone and (kp is not None or kd is not None):
            raise ValueError("kp/kd are the gains of standalone=True position actuators; the motor model's PD law "
                             "is the backend's")
        q = self._stance_vector(stance)
        z0 = self.standing_height(q)
        tor, rol = MJ_TORSION_ROLL
        fr = f"{_f(friction)} {tor} {rol}"
        lines = [
            f"<mujoco model={quoteattr(self.name)}>",
            '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
            f'  <option timestep="{_f(timestep)}" gravity="0 0 -9.81" integrator="Euler"/>',
            f'  <default><geom contype="1" conaffinity="0" condim="3" friction="{fr}" solref="{_v(MJ_SOLREF)}"/>'
            f'<joint damping="0" armature="{_f(JOINT_ARMATURE)}" frictionloss="0"/></default>',
            "  <worldbody>",
            f'    <geom name="floor" type="plane" size="0 0 0.05" contype="0" conaffinity="1" friction="{fr}"/>',
        ]
        if standalone:
            lines.append('    <light name="sun" pos="0 0 4" dir="0 0.3 -1" directional="true"/>')

        def inertial(ind: str, inert: Inertial, origin: np.ndarray) -> str:
            i = inert.inertia
            full = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
            return f'{ind}<inertial pos="{_v(inert.com - origin)}" mass="{_f(inert.mass)}" fullinertia="{_v(full)}"/>'

        def geom(ind: str, g: Geom, origin: np.ndarray, name: str = "") -> str:
            size = g.size if g.kind in ("box", "sphere") else g.size[:2]
            nm = f" name={quoteattr(name)}" if name else ""
            return (f'{ind}<geom{nm} type="{g.kind}" size="{_v(size)}" pos="{_v(g.pos - origin)}" '
                    f'quat="{_v(mat_to_quat(g.rot))}"/>')

        centre, half = self._trunk_box()
        lines += [
            f'    <body name="trunk" pos="0 0 {_f(z0)}">',
            '      <freejoint name="root"/>',
            inertial("      ", self.trunk, np.zeros(3)),
            *[geom("      ", g, np.zeros(3), "trunk" if k == 0 else f"trunk_{k}") for k, g in enumerate(self.trunk_geoms)],
            f'      <site name="trunk_touch" type="box" pos="{_v(centre)}" size="{_v(half + 0.005)}"/>',
        ]
        if standalone:
            lines.append('      <camera name="track" mode="trackcom" pos="0.6 -1.6 0.55" xyaxes="0.94 0.34 0 -0.1 0.28 0.95"/>')
        for leg, bodies in self._bodies():
            parent_origin = np.zeros(3)
            ind = "      "
            for bname, origin, inert, geoms, j in bodies:
                lines += [
                    f'{ind}<body name="{bname}" pos="{_v(origin - parent_origin)}">',
                    f'{ind}  <joint name="{bname[:2]}_{j.joint_type}" type="hinge" axis="{_v(j.axis)}" '
                    f'range="{_v(j.limits)}"/>',
                    inertial(ind + "  ", inert, origin),
                    *[geom(ind + "  ", g, origin) for g in geoms],
                ]
                parent_origin = origin
                ind += "  "
            fp = leg.foot - parent_origin
            lines += [
                f'{ind}<geom name="{bodies[0][0][:2]}_foot" type="sphere" pos="{_v(fp)}" size="{_f(leg.foot_radius)}"/>',
                f'{ind}<site name="{bodies[0][0][:2]}_foot_touch" type="sphere" pos="{_v(fp)}" '
                f'size="{_f(leg.foot_radius * 1.25)}"/>',
            ]
            for _ in bodies:
                ind = ind[:-2]
                lines.append(f"{ind}</body>")
        lines += ["    </body>", "  </worldbody>", "  <actuator>"]
        efforts = self._efforts(actuators)
        if standalone and (kp is None or kd is None):
            dkp, dkd = self.default_gains(q)
            kp, kd = kp or dkp, kd or dkd
        for k, name in enumerate(self.joint_names()):
            jt = JOINT_TYPES[k % 3]
            if standalone:
                assert kp is not None and kd is not None
                lo, hi = self.limits_array()[k]
                peak = efforts[k][0]
                frc = f' forcerange="{_f(-peak)} {_f(peak)}"' if peak else ""
                lines.append(f'    <position name="{name}" joint="{name}" kp="{_f(kp[jt])}" kv="{_f(kd[jt])}" '
                             f'ctrlrange="{_f(lo)} {_f(hi)}"{frc}/>')
            else:
                lines.append(f'    <motor name="{name}" joint="{name}" gear="1" ctrllimited="false"/>')
        lines += ["  </actuator>", "  <sensor>"]
        lines += [f'    <touch name="{leg}_foot_touch" site="{leg}_foot_touch"/>' for leg in LEGS]
        lines += ['    <touch name="trunk_touch" site="trunk_touch"/>', "  </sensor>"]
        qpos = [0.0, 0.0, z0, 1.0, 0.0, 0.0, 0.0, *q]
        ctrl = f' ctrl="{_v(q)}"' if standalone else ""
        lines += ["  <keyframe>", f'    <key name="stance" qpos="{_v(qpos)}"{ctrl}/>', "  </keyframe>", "</mujoco>"]
        return "\n".join(lines) + "\n"

    def to_urdf(self, actuators: Mapping[str, Any] | None = None) -> str:
        """URDF of the same bodies, masses, COMs, inertias, joints and collision shapes as :meth:`to_mjcf` (no floor).

        Link frames are trunk-aligned at each joint; an inertial is written in its principal axes (``origin rpy``,
        diagonal ``inertia``) so no engine drops off-diagonal terms. Joints are ``revolute`` with glamdring's limits,
        ``effort``/``velocity`` from ``actuators`` (``stall_torque`` / ``no_load_speed``) or the file (0 where
        neither gives one), ``damping=0 friction=0``. Capsules are written as cylinders (URDF has no capsule). Load
        in PyBullet with ``URDF_USE_INERTIA_FROM_FILE``; place the base at :meth:`standing_height`.
        """
        lines = ['<?xml version="1.0"?>', f"<robot name={quoteattr(self.name)}>"]

        def link(name: str, inert: Inertial, origin: np.ndarray, geoms: Sequence[Geom]) -> list[str]:
            vals, vecs = np.linalg.eigh(0.5 * (inert.inertia + inert.inertia.T))
            if np.linalg.det(vecs) < 0:
                vecs[:, 0] = -vecs[:, 0]
            rpy = _rpy(vecs)
            vals = np.maximum(vals, 1e-9)
            out = [f"  <link name={quoteattr(name)}>", "    <inertial>",
                   f'      <origin xyz="{_v(inert.com - origin)}" rpy="{_v(rpy)}"/>',
                   f'      <mass value="{_f(inert.mass)}"/>',
                   f'      <inertia ixx="{_f(vals[0])}" ixy="0" ixz="0" iyy="{_f(vals[1])}" iyz="0" izz="{_f(vals[2])}"/>',
                   "    </inertial>"]
            for g in geoms:
                if g.kind == "box":
                    shape = f'<box size="{_v(2.0 * np.array(g.size))}"/>'
                elif g.kind == "sphere":
                    shape = f'<sphere radius="{_f(g.size[0])}"/>'
                else:
                    shape = f'<cylinder radius="{_f(g.size[0])}" length="{_f(2.0 * g.size[1])}"/>'
                org = f'<origin xyz="{_v(g.pos - origin)}" rpy="{_v(_rpy(g.rot))}"/>'
                out += [f"    <visual>{org}<geometry>{shape}</geometry></visual>",
                        f"    <collision>{org}<geometry>{shape}</geometry></collision>"]
            return out + ["  </link>"]

        lines += link("trunk", self.trunk, np.zeros(3), self.trunk_geoms)
        efforts = self._efforts(actuators)
        k = 0
        for leg, bodies in self._bodies():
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
                    f'    <origin xyz="{_v(origin - parent_origin)}" rpy="0 0 0"/><axis xyz="{_v(j.axis)}"/>',
                    f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort or 0.0)}" velocity="{_f(vel or 0.0)}"/>',
                    '    <dynamics damping="0" friction="0"/>',
                    "  </joint>",
                ]
                parent, parent_origin = bname, origin
        lines.append("</robot>")
        return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------------------------
# Building the description from the link tree
# ---------------------------------------------------------------------------------------------------------------


def _match(name: str, pattern: str) -> bool:
    return fnmatch.fnmatchcase(name.lower(), pattern.lower())


def _build(path: Path, kind: str, links: dict[str, RawLink], notes: list[str], thigh: str | Sequence[str] | None,
           calf: str | Sequence[str] | None, joint_types: Mapping[str, str | Sequence[str]] | None) -> ImportedQuadruped:
    children: dict[str, list[str]] = {}
    for ln in links.values():
        if ln.parent is not None:
            children.setdefault(ln.parent, []).append(ln.name)
    roots = [ln.name for ln in links.values() if ln.parent is None]
    if not roots:
        raise _err(path, "no root link (the joints form a cycle), so no trunk")
    if len(roots) > 1:
        raise _err(path, f"{len(roots)} root links ({', '.join(roots[:8])}); a robot has one trunk")
    trunk_name = roots[0]
    if trunk_name.lower() == "world":
        kids = children.get(trunk_name, [])
        floating = [c for c in kids if links[c].joint_type == "free"]
        if not floating:
            how = ", ".join(f"{links[c].joint_name!r} ({links[c].joint_type})" for c in kids) or "nothing"
            raise _err(path, f"no floating base: the root link 'world' holds {how}, which fixes the robot to the "
                             "world; a quadruped's trunk must be free")
        trunk_name = floating[0]
    # Zero-pose frames of every link in the trunk frame, walking down from the trunk.
    frames: dict[str, tuple[np.ndarray, np.ndarray]] = {trunk_name: (np.zeros(3), np.eye(3))}
    stack = [trunk_name]
    while stack:
        cur = stack.pop()
        p, r = frames[cur]
        for c in children.get(cur, []):
            ln = links[c]
            frames[c] = (p + r @ ln.pos, r @ ln.rot)
            stack.append(c)

    def inert_of(name: str) -> Inertial:
        ln = links[name]
        p, r = frames[name]
        inertia, fixed = physical_inertia(ln.inertia)
        if fixed:
            notes.append(f"link {name!r}: inertia violates the triangle inequality; made physical (negative second "
                         "moments raised to a floor)")
        return Inertial(ln.mass, p + r @ ln.com, r @ inertia @ r.T)

    def geoms_of(name: str) -> list[Geom]:
        p, r = frames[name]
        return [g.transformed(p, r) for g in links[name].geoms]

    def group(name: str) -> list[str]:
        """The link and every link fixed to it (recursively)."""
        out, todo = [], [name]
        while todo:
            cur = todo.pop(0)
            out.append(cur)
            todo += [c for c in children.get(cur, []) if links[c].joint_type == "fixed"]
        return out

    def movable_children(grp: list[str]) -> list[str]:
        return [c for g in grp for c in children.get(g, []) if links[c].joint_type != "fixed"]

    trunk_group = group(trunk_name)
    trunk_inert = Inertial.combine([inert_of(n) for n in trunk_group])
    if trunk_inert.mass <= 0:
        raise _err(path, f"no trunk: the root link {trunk_name!r} (with the links fixed to it) has no mass")
    starts = movable_children(trunk_group)
    if not starts:
        raise _err(path, f"no legs: no movable joint leaves the trunk {trunk_name!r}")
    chains: list[list[str]] = []
    for s in starts:
        chain = [s]
        while True:
            nxt = movable_children(group(chain[-1]))
            if len(nxt) > 1:
                raise _err(path, f"the leg from joint {links[s].joint_name!r} branches after joint "
                                 f"{links[chain[-1]].joint_name!r} (into {', '.join(links[n].joint_name or n for n in nxt)})")
            if not nxt:
                break
            chain.append(nxt[0])
        bad = [links[c] for c in chain if c != trunk_name and links[c].joint_type != "hinge"]
        if bad:
            raise _err(path, f"the leg from joint {links[s].joint_name!r} has a {bad[0].joint_type} joint "
                             f"{bad[0].joint_name!r}; a leg's joints must be revolute")
        if len(chain) != 3:
            names = ", ".join(repr(links[c].joint_name) for c in chain)
            raise _err(path, f"the chain from the trunk at joint {links[s].joint_name!r} has {len(chain)} revolute "
                             f"joint(s) ({names}); a leg needs 3 (hip_roll, hip_pitch, knee)")
        chains.append(chain)

    def anchor(name: str) -> np.ndarray:
        p, r = frames[name]
        return p + r @ links[name].anchor

    labelled: dict[str, list[str]] = {}
    for chain in chains:
        a = anchor(chain[0])
        if abs(a[0]) < 1e-9 or abs(a[1]) < 1e-9:
            raise _err(path, f"the hip joint {links[chain[0]].joint_name!r} at {np.round(a, 4).tolist()} m lies on the "
                             "trunk's x or y axis, so front/rear or left/right is undefined")
        lab = ("F" if a[0] > 0 else "R") + ("L" if a[1] > 0 else "R")
        if lab in labelled:
            raise _err(path, f"two legs in the {lab} quadrant (joints {links[labelled[lab][0]].joint_name!r} and "
                             f"{links[chain[0]].joint_name!r})")
        labelled[lab] = chain
    found = [lab for lab in LEGS if lab in labelled]
    if len(found) != 4:
        raise _err(path, f"found {len(found)} legs ({', '.join(found)}), a quadruped needs 4")

    def resolve(role: str, spec: str | Sequence[str] | None, pick: int) -> dict[str, str] | None:
        """Leg → link name for the thigh (pick=1) or calf (pick=2) group; None if a default pattern does not fit."""
        groups = {lab: group(labelled[lab][pick]) for lab in LEGS}
        if spec is not None and not isinstance(spec, str):
            names = list(spec)
            missing = [n for n in names if n not in links]
            if missing:
                raise _err(path, f"{role} link(s) {', '.join(map(repr, missing))} do not exist in the file")
            out: dict[str, str] = {}
            for n in names:
                owner = [lab for lab, grp in groups.items() if n in grp]
                if not owner:
                    between = "hip_pitch and knee joints" if pick == 1 else "knee joint and the foot"
                    raise _err(path, f"link {n!r} given as a {role} is not between a leg's {between}")
                if owner[0] in out:
                    raise _err(path, f"two {role} links given for leg {owner[0]}: {out[owner[0]]!r}, {n!r}")
                out[owner[0]] = n
            lacking = [lab for lab in LEGS if lab not in out]
            if lacking:
                raise _err(path, f"no {role} link given for leg(s) {', '.join(lacking)}")
            return out
        patterns = [spec] if isinstance(spec, str) else None
        if patterns is None:
            return None
        out = {}
        for lab, grp in groups.items():
            hits = [n for n in grp if _match(n, patterns[0])]
            if len(hits) != 1:
                raise _err(path, f"{role} pattern {patterns[0]!r} matches {len(hits)} link(s) of leg {lab} "
                                 f"({', '.join(hits) or 'none'}; links there: {', '.join(grp)}); it must match one")
            out[lab] = hits[0]
        return out

    thighs = resolve("thigh", thigh, 1)
    calves = resolve("calf", calf, 2)
    if thighs is None or calves is None:
        chosen: tuple[dict[str, str] | None, dict[str, str] | None] | None = None
        for tp, cp in DEFAULT_NAMING:
            try:
                chosen = (thighs if thighs is not None else resolve("thigh", tp, 1),
                          calves if calves is not None else resolve("calf", cp, 2))
            except RobotFileError:
                continue
            break
        if chosen is None:
            chosen = (thighs or {lab: labelled[lab][1] for lab in LEGS}, calves or {lab: labelled[lab][2] for lab in LEGS})
            notes.append("thigh/calf: no default naming fits every leg; took the 2nd and 3rd links of each chain")
        thighs, calves = chosen
    assert thighs is not None and calves is not None

    legs = []
    for lab in LEGS:
        chain = labelled[lab]
        order = list(JOINT_TYPES)
        if joint_types is not None:
            for jt, pat in joint_types.items():
                if jt not in JOINT_TYPES:
                    raise ValueError(f"joint_types: unknown joint type {jt!r}; use {list(JOINT_TYPES)}")
                jn = [links[c].joint_name or "" for c in chain]
                hits = [k for k, n in enumerate(jn) if (_match(n, pat) if isinstance(pat, str) else n in pat)]
                if len(hits) != 1:
                    raise _err(path, f"joint_types[{jt!r}] = {pat!r} matches {len(hits)} joint(s) of leg {lab} "
                                     f"({', '.join(jn)}); it must match one")
                if hits[0] != JOINT_TYPES.index(jt):
                    raise _err(path, f"leg {lab}: joint {jn[hits[0]]!r} is the {jt} by joint_types but sits at "
                                     f"chain position {hits[0] + 1}; glamdring needs hip_roll → hip_pitch → knee")
        joints = []
        for k, c in enumerate(chain):
            ln = links[c]
            jt = order[k]
            ax = frames[c][1] @ ln.axis
            ax = ax / np.linalg.norm(ax)
            dot = float(ax @ EXPECTED_AXES[jt])
            if abs(dot) < math.cos(math.radians(AXIS_TOLERANCE_DEG)):
                want = "±x" if jt == "hip_roll" else "±y"
                raise _err(path, f"leg {lab}: the {jt} joint {ln.joint_name!r} has axis {np.round(ax, 3).tolist()} in "
                                 f"the trunk frame, not along {want}")
            sign = 1 if dot > 0 else -1
            if ln.limits is not None:
                lo, hi = sorted((sign * ln.limits[0], sign * ln.limits[1]))
                limits, from_file = (float(lo), float(hi)), True
            else:
                limits, from_file = DEFAULT_JOINT_LIMITS[jt], False
            joints.append(JointInfo(ln.joint_name or c, jt, anchor(c), sign * ax, sign, limits, from_file,
                                    ln.effort, ln.velocity))
        kn = joints[2]
        hip_grp, thigh_grp, calf_grp = (group(c) for c in chain)
        # Foot: a link fixed to the calf, else the calf's farthest sphere, else its farthest collision point.
        fixed_kids = [n for n in calf_grp if n != chain[2]]
        named = [n for n in fixed_kids if any(_match(n, p) for p in FOOT_PATTERNS)]
        foot_link: str | None = None
        foot_inert: Inertial | None = None
        calf_parts = list(calf_grp)
        calf_geoms = [g for n in calf_grp for g in geoms_of(n)]
        if named or fixed_kids:
            cands = named or fixed_kids
            foot_link = max(cands, key=lambda n: float(np.linalg.norm(frames[n][0] - kn.anchor)))
            foot_parts = group(foot_link)
            spheres = [g for n in foot_parts for g in geoms_of(n) if g.kind == "sphere"]
            if spheres:
                sph = max(spheres, key=lambda g: g.size[0])
                foot, radius = sph.pos.copy(), float(sph.size[0])
            else:
                foot, radius = frames[foot_link][0].copy(), DEFAULT_FOOT_RADIUS
            foot_inert = Inertial.combine([inert_of(n) for n in foot_parts])
            calf_parts = [n for n in calf_grp if n not in foot_parts]
        else:
            spheres = [g for g in calf_geoms if g.kind == "sphere"]
            if spheres:
                sph = max(spheres, key=lambda g: float(np.linalg.norm(g.pos - kn.anchor)))
                foot, radius = sph.pos.copy(), float(sph.size[0])
            elif calf_geoms:
                pts = np.vstack([g.points() for g in calf_geoms])
                far = pts[int(np.argmax(np.linalg.norm(pts - kn.anchor, axis=1)))]
                d = far - kn.anchor
                radius = DEFAULT_FOOT_RADIUS
                foot = far - radius * d / np.linalg.norm(d)
            else:
                raise _err(path, f"leg {lab}: no foot: the calf {calves[lab]!r} has no link fixed to it and no "
                                 "collision geometry to find its end")
        if np.linalg.norm(foot - kn.anchor) < 1e-6 or np.linalg.norm(kn.anchor - joints[1].anchor) < 1e-6:
            raise _err(path, f"leg {lab}: zero-length thigh or calf (knee joint at the hip-pitch joint or the foot)")
        thigh_in = Inertial.combine([inert_of(n) for n in thigh_grp])
        calf_in = Inertial.combine([inert_of(n) for n in calf_parts])
        hip_in = Inertial.combine([inert_of(n) for n in hip_grp])
        shank_mass = calf_in.mass + (foot_inert.mass if foot_inert is not None else 0.0)
        for part, link_name, m in (("hip", chain[0], hip_in.mass), ("thigh", thighs[lab], thigh_in.mass),
                                   ("calf", calves[lab], shank_mass)):
            if m <= 0:
                raise _err(path, f"leg {lab}: the {part} {link_name!r} has no mass (no <inertial>); every moving "
                                 "link needs one")
        legs.append(Leg(lab, (joints[0], joints[1], joints[2]), chain[0], thighs[lab], calves[lab], foot_link,
                        hip_in, thigh_in, calf_in, foot_inert, foot, radius,
                        tuple(g for n in hip_grp for g in geoms_of(n)),
                        (_capsule(joints[1].anchor, kn.anchor, LINK_RADIUS),),
                        (_capsule(kn.anchor, foot, min(0.8 * LINK_RADIUS, radius)),)))
    name = links[trunk_name].name
    robot_name = path.stem if kind == "mjcf" else _urdf_robot_name(path) or path.stem
    return ImportedQuadruped(path=path, name=robot_name, trunk_link=name, trunk=trunk_inert,
                             trunk_geoms=tuple(g for n in trunk_group for g in geoms_of(n)),
                             legs=(legs[0], legs[1], legs[2], legs[3]), notes=tuple(notes))


def _urdf_robot_name(path: Path) -> str | None:
    return ET.parse(path).getroot().get("name")
