"""The robot description as the core sees it: what a family's :meth:`~glamdring_core.robot.family.RobotFamily.build`
returns and every simulator backend, writer and bundle takes.

A description fixes one built design — its joint layout, the motor on each joint type, PD gains, stance, payload —
and writes itself as MJCF (MuJoCo) and URDF (PyBullet) with the *same numbers*, so both engines simulate the same
rigid-body system. How it is shaped (a box trunk, a robot file's links) is the family's business; the core reads
only the members below.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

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
