"""The built-in robot family ``quadruped``: the paper's box-trunk quadruped (``glamdring_robot_quadruped.morphology``,
``glamdring_robot_quadruped.description``).

A solid-box trunk from the spec's ``[body]``, four legs FL, FR, RL, RR of hip-roll → hip-pitch → knee, thigh and
shank cylinders whose lengths are the design variables, the foot a sphere at the shank's end; the admissible box
from the catalogue's stall torques and the payload (the paper's bounds), the stance at 85 % of the leg's reach, PD
gains from the leg's swing inertia.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from glamdring_core.extend.hookspecs import hookimpl
from glamdring_core.robot.family import DesignVariable
from glamdring_robot_quadruped.constants import QUADRUPED
from glamdring_robot_quadruped.description import build_robot
from glamdring_robot_quadruped.morphology import DEFAULT_RULES, admissible_mask, compute_link_bounds, stance_pose
from glamdring_robot_quadruped.pd import tune_pd


class QuadrupedFamily:
    """The paper's quadruped as a :class:`~glamdring_core.robot.family.RobotFamily`."""

    design_variables = (
        DesignVariable("l_upper", "m", "thigh length: hip-pitch axis to knee axis"),
        DesignVariable("l_lower", "m", "shank length: knee axis to foot centre"),
    )
    layout = QUADRUPED
    joint_types = QUADRUPED.joint_types
    rules = DEFAULT_RULES

    def link_bounds(self, body: Any, catalog: Any, payload_mass: float) -> Any:

        return compute_link_bounds(body, catalog, payload_mass)

    def admissible(self, l_upper: Any, l_lower: Any) -> np.ndarray:

        return np.asarray(admissible_mask(l_upper, l_lower, self.rules), dtype=bool)

    def stance(self, morph: Any) -> Any:

        return stance_pose(morph)

    def tune_pd(self, morph: Any, payload_mass: float, body: Any, actuator_masses: Mapping[str, float]) -> Any:

        return tune_pd(morph, payload_mass, body, actuator_masses)

    def build(self, morph: Any, body: Any, actuators: Mapping[str, Any], payload_mass: float, pd: Any,
              stance: tuple[float, float, float, float]) -> Any:

        return build_robot(morph, body, actuators, payload_mass, pd=pd, stance=stance)


@hookimpl
def glamdring_register_robots(register):
    register("quadruped", QuadrupedFamily())
