"""A quadruped from the user's own URDF or MJCF file: read it, rescale its thighs and calves, write MJCF and URDF.

:class:`ImportedQuadruped` is the model builder of the robot family ``file`` (:mod:`glamdring_robot_file.family`),
registered here.
See :mod:`glamdring_robot_file.quadruped` for what is read from a file and how, and
:func:`glamdring_robot_file.quadruped.scale_link_inertial` for the scaling rule.
"""

from __future__ import annotations

from glamdring_core.extend.hookspecs import hookimpl
from glamdring_robot_file._parse import Geom, RobotFileError
from glamdring_robot_file.quadruped import (
    DEFAULT_NAMING,
    ImportedQuadruped,
    Inertial,
    JointInfo,
    Leg,
    scale_link_inertial,
)

__all__ = ["DEFAULT_NAMING", "Geom", "ImportedQuadruped", "Inertial", "JointInfo", "Leg", "RobotFileError",
           "scale_link_inertial"]


@hookimpl
def glamdring_register_robots(register):
    from glamdring_robot_file.family import FileFamily

    register("file", FileFamily())
