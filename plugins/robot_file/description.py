"""The ``file`` family's robot description: one built design of a robot file, as the core and the simulators see it.

:class:`FileRobotDescription` is a :class:`glamdring_core.robot.description.RobotDescription`: the scaled robot
(:class:`~glamdring_robot_file.quadruped.ImportedQuadruped`, the payload in its trunk's inertial) with the motor on
each joint type, PD gains, stance and joint limits, written as MJCF and URDF by :mod:`glamdring_robot_file.writers`
(the same numbers in both). Its ``body_*`` fields are the trunk's collision bounding box and its mass, the ``file``
family's stand-ins for the box quadruped's trunk (:mod:`glamdring_robot_quadruped.description`).
"""

from __future__ import annotations

from collections.abc import Mapping

import attrs

from glamdring_core.base.layout import JointLayout
from glamdring_core.robot.description import BuiltRobot
from glamdring_robot_file import writers
from glamdring_robot_file.quadruped import ImportedQuadruped
from glamdring_robot_quadruped.constants import DEFAULT_FRICTION, QUADRUPED


@attrs.frozen(eq=False)
class FileRobotDescription(BuiltRobot):
    """One design of a robot file (SI units).

    :param body_length: / :param body_width: / :param body_height: the trunk's collision bounding box edges (m).
    :param body_mass: the trunk's mass with the payload (kg), as written.
    :param l_upper: thigh length, hip-pitch joint → knee joint (m). :param l_lower: calf length, knee → foot (m).
    :param payload_mass: payload at the trunk's centre of mass (kg), already in ``imported``'s trunk inertial.
    :param actuators: joint type → actuator object (``mass``, ``peak_torque``/``stall_torque``, ``no_load_speed``,
        ``max_torque(|ω|)``, ``electrical_power(τ, ω)``).
    :param kp: joint type → proportional gain (N·m/rad). :param kd: joint type → derivative gain (N·m·s/rad).
    :param stance: one leg's stance angles (rad) in :attr:`layout` ``leg_joints`` order, the same for every leg.
    :param stance_height: hip-pitch joint → foot centre height in the stance pose (m).
    :param joint_limits: joint type → (lower, upper) (rad), leg FL's from the file.
    :param foot_radius: the smallest foot sphere radius (m).
    :param imported: the scaled robot, payload included, that the writers write.
    :param robot_mass: the scaled robot's mass without the payload (kg).
    """

    joint_limits: Mapping[str, tuple[float, float]]
    foot_radius: float
    imported: ImportedQuadruped
    robot_mass: float

    # ----- layout and masses -----
    @property
    def layout(self) -> JointLayout:
        """The joint layout: the quadruped's (:data:`glamdring_robot_quadruped.constants.QUADRUPED`)."""
        return QUADRUPED

    @property
    def total_mass(self) -> float:
        """The file's robot (scaled) plus the payload (kg)."""
        return float(self.robot_mass) + float(self.payload_mass)

    @property
    def standing_height(self) -> float:
        """Trunk-frame origin height (m) with the feet on the ground in the stance pose."""
        return float(self.imported.standing_height(self.stance))

    # ----- per joint, in joint order -----






    # ----- writers -----
    def to_mjcf(self, friction: float = DEFAULT_FRICTION, timestep: float = 0.005, standalone: bool = False) -> str:
        """MJCF of this robot on a floor plane (:func:`glamdring_robot_file.writers.to_mjcf`) in its stance:
        ``motor`` actuators for glamdring's backend, or (``standalone``) ``position`` actuators with :attr:`kp` /
        :attr:`kd` and :attr:`actuators`' torque limits."""
        if standalone:
            return writers.to_mjcf(self.imported, friction=friction, timestep=timestep, actuators=self.actuators,
                                   kp=dict(self.kp), kd=dict(self.kd), stance=self.stance, standalone=True)
        return writers.to_mjcf(self.imported, friction=friction, timestep=timestep, stance=self.stance)

    def to_urdf(self) -> str:
        """URDF of this robot with :attr:`actuators`' effort and velocity limits
        (:func:`glamdring_robot_file.writers.to_urdf`)."""
        return writers.to_urdf(self.imported, actuators=self.actuators)
