"""The robot description as the core sees it: what a family's :meth:`~glamdring_core.robot.family.RobotFamily.build`
returns and every simulator backend, writer and bundle takes.

A description fixes one built design — its joint layout, the motor on each joint type, PD gains, stance, payload —
and writes itself as MJCF (MuJoCo) and URDF (PyBullet) with the *same numbers*, so both engines simulate the same
rigid-body system. How it is shaped (a box trunk, a robot file's links) is the family's business; the core reads
only the members below.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import attrs
import numpy as np

from glamdring_core.base.errors import FieldError
from glamdring_core.base.layout import JointLayout


@runtime_checkable
class RobotDescription(Protocol):
    """One built robot (SI units: m, kg, rad, N·m/rad, N·m·s/rad)."""

    actuators: Mapping[str, Any]
    """Joint type → the catalogue actuator driving every joint of that type."""
    kp: Mapping[str, float]
    """Joint type → PD stiffness (N·m/rad)."""
    kd: Mapping[str, float]
    """Joint type → PD damping (N·m·s/rad)."""
    stance: tuple[float, ...]
    """One leg's stance joint angles (rad) in ``layout.leg_joints`` order."""
    stance_height: float
    """Hip-pitch axis to foot centre in the stance pose (m)."""
    payload_mass: float
    """Payload carried at the trunk (kg)."""
    l_upper: float
    """Thigh length: hip-pitch axis to knee axis (m)."""
    l_lower: float
    """Shank length: knee axis to foot centre (m)."""
    joint_limits: Mapping[str, tuple[float, float]]
    """Joint type → (lower, upper) range (rad)."""

    @property
    def layout(self) -> JointLayout:
        """The robot's joint layout (legs, joint types, joint-array order)."""
        ...

    @property
    def total_mass(self) -> float:
        """The robot's mass with its payload (kg)."""
        ...

    @property
    def standing_height(self) -> float:
        """Trunk-frame origin height (m) with the feet on the ground in the stance pose."""
        ...

    def joint_names(self) -> list[str]:
        """Every joint's name, leg-major (the layout's ``joint_names``)."""
        ...

    def q_stance(self) -> np.ndarray:
        """The stance pose of every joint (rad), leg-major, shape ``(n_joints,)``."""
        ...

    def kp_vector(self) -> np.ndarray:
        """PD stiffness of every joint (N·m/rad), leg-major, shape ``(n_joints,)``."""
        ...

    def kd_vector(self) -> np.ndarray:
        """PD damping of every joint (N·m·s/rad), leg-major, shape ``(n_joints,)``."""
        ...

    def limits_array(self) -> np.ndarray:
        """Joint ranges (rad), leg-major, shape ``(n_joints, 2)``."""
        ...

    def joint_actuators(self) -> list[Any]:
        """The catalogue actuator of every joint, leg-major."""
        ...

    def to_mjcf(self, friction: float = 1.0, timestep: float = 0.005, standalone: bool = False) -> str:
        """MJCF of the robot on a ground plane. ``standalone=False``: the model glamdring's MuJoCo backend simulates
        (torque actuators driven by the backend's PD law); ``True``: the bundle's ``robot.xml`` for use without
        glamdring (position actuators with the tuned gains and a ``stance`` keyframe)."""
        ...

    def to_urdf(self) -> str:
        """URDF of the same bodies, masses, inertias and joints (PyBullet)."""
        ...


@attrs.frozen(eq=False)
class BuiltRobot:
    """The fields every family's description has, checked when it is built, and what derives from them in its
    layout's joint order (joint names, stance, gains, limits, actuators): the base of a family's description (the
    box quadruped's and a robot file's). A subclass gives ``layout`` and its own fields (SI units throughout)."""

    body_length: float
    """Trunk x edge (m)."""
    body_width: float
    """Trunk y edge (m)."""
    body_height: float
    """Trunk z edge (m)."""
    body_mass: float
    """Trunk mass (kg), as the family counts it."""
    l_upper: float
    """Thigh length: hip-pitch axis to knee (m)."""
    l_lower: float
    """Shank length: knee to foot centre (m)."""
    payload_mass: float
    """Payload at the trunk (kg)."""
    actuators: Mapping[str, Any]
    """Joint type → actuator object."""
    kp: Mapping[str, float]
    """Joint type → proportional gain (N·m/rad)."""
    kd: Mapping[str, float]
    """Joint type → derivative gain (N·m·s/rad)."""
    stance: tuple[float, ...]
    """One leg's stance angles (rad) in ``layout.leg_joints`` order, the same for every leg."""
    stance_height: float
    """Hip-pitch axis to foot centre in the stance pose (m)."""

    def __attrs_post_init__(self) -> None:
        """Refuse lengths or masses that are not finite and > 0, a negative payload, or a joint type of the layout
        without an actuator or a gain (:class:`FieldError`)."""
        for name in ("body_length", "body_width", "body_height", "body_mass", "l_upper", "l_lower"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise FieldError("<robot>", name, v, "a finite number > 0 (SI units)")
        if not (math.isfinite(self.payload_mass) and self.payload_mass >= 0):
            raise FieldError("<robot>", "payload_mass", self.payload_mass, "a finite number >= 0 kg")
        for jt in self.layout.joint_types:
            if jt not in self.actuators:
                raise FieldError("<robot>", f"actuators.{jt}", None, f"an actuator for each of {self.layout.joint_types}")
            if jt not in self.kp or jt not in self.kd:
                raise FieldError("<robot>", f"kp/kd.{jt}", None, "a gain for each joint type")

    @property
    def layout(self) -> JointLayout:
        """The robot's joint layout (the subclass's)."""
        raise NotImplementedError

    def joint_names(self) -> list[str]:
        """Every joint's name, leg-major (the layout's ``joint_names``)."""
        return list(self.layout.joint_names)

    def q_stance(self) -> np.ndarray:
        """(n_joints,) stance joint angles (rad): :attr:`stance` on every leg."""
        return self.layout.tile(np.asarray(self.stance, dtype=float))

    def kp_vector(self) -> np.ndarray:
        """(n_joints,) proportional gains (N·m/rad) in joint order."""
        return np.asarray(self.layout.by_joint(self.kp), dtype=float)

    def kd_vector(self) -> np.ndarray:
        """(n_joints,) derivative gains (N·m·s/rad) in joint order."""
        return np.asarray(self.layout.by_joint(self.kd), dtype=float)

    def limits_array(self) -> np.ndarray:
        """(n_joints, 2) joint limits (rad) in joint order."""
        return np.array(self.layout.by_joint(self.joint_limits), dtype=float)  # type: ignore[attr-defined]  # each subclass has joint_limits (its default differs)

    def joint_actuators(self) -> list[Any]:
        """The actuator object of every joint, in joint order."""
        return self.layout.by_joint(self.actuators)
