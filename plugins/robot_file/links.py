"""The parts of an imported quadruped: rigid-body inertials, leg joints and legs (trunk frame at zero angles, SI units),
and the pure geometry helpers that build and rescale them.

:class:`Inertial` (mass, COM, inertia about the COM), :class:`JointInfo` (one leg joint in glamdring's convention,
:mod:`glamdring_robot_file.quadruped`), :class:`Leg` (hip, thigh, calf, foot of one leg);
:func:`scale_link_inertial` (the rule that stretches a thigh or calf), :func:`physical_inertia` (a file's inertia made
physical) and :func:`capsule` (the thigh and calf collision shape).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import attrs
import numpy as np
from scipy.spatial.transform import Rotation

from glamdring_robot_file._parse import Geom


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


def capsule(a: np.ndarray, b: np.ndarray, r: float) -> Geom:
    """A capsule from point a to point b (radius r)."""
    v = b - a
    z = v / np.linalg.norm(v)
    rot = Rotation.align_vectors([z], [[0.0, 0.0, 1.0]])[0].as_matrix()
    return Geom("capsule", (r, float(np.linalg.norm(v)) / 2.0), (a + b) / 2.0, rot)
