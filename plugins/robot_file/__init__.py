"""A quadruped from the user's own URDF or MJCF file: read it, rescale its thighs and calves, write MJCF and URDF.

:class:`ImportedQuadruped` (:mod:`glamdring_robot_file.quadruped`) is the model builder of the robot family ``file``
(:class:`~glamdring_robot_file.family.FileFamily`, registered here), whose designs are
:class:`~glamdring_robot_file.description.FileRobotDescription` s. See :mod:`glamdring_robot_file.quadruped` for what
is read from a file and how, :func:`glamdring_robot_file.links.scale_link_inertial` for the scaling rule and
:mod:`glamdring_robot_file.writers` for the written models.
"""

from __future__ import annotations

from glamdring_core.extend.hookspecs import hookimpl
from glamdring_robot_file._parse import Geom, RobotFileError
from glamdring_robot_file.assemble import DEFAULT_NAMING
from glamdring_robot_file.description import FileRobotDescription
from glamdring_robot_file.family import FileFamily
from glamdring_robot_file.links import Inertial, JointInfo, Leg, scale_link_inertial
from glamdring_robot_file.quadruped import ImportedQuadruped

__all__ = ["DEFAULT_NAMING", "FileFamily", "FileRobotDescription", "Geom", "ImportedQuadruped", "Inertial", "JointInfo",
           "Leg", "RobotFileError", "scale_link_inertial"]


@hookimpl
def glamdring_register_robots(register):
    register("file", FileFamily())
