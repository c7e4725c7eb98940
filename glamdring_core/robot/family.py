"""The ``robot`` plugin kind: a family of legged robots, its design variables and how to build one of them.

A family (registered with ``glamdring_register_robots``, chosen by ``[robot] family`` in a spec) owns everything that
depends on the robot's shape: the design variables and their admissible box, the admissibility rules, the stance
pose, PD tuning and the robot description a simulator builds from. The synthesis pipeline calls only this
protocol; the built-in ``quadruped`` family (``plugins/robot_quadruped``) is the paper's box-trunk quadruped.

Today every family's design variables are the two link lengths of its legs (thigh ``l_upper`` and shank
``l_lower``, m), the space the samplers, the screen and the morphology-conditioned policy work in; a family names
them for the user (``design_variables``) and decides their box.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import attrs
import numpy as np

from glamdring_core.base.layout import JointLayout
from glamdring_core.extend.registry import registry


@attrs.frozen
class DesignVariable:
    """One design variable of a family: ``name`` (as in ``result.json``), ``unit`` (SI) and what it is."""

    name: str
    unit: str
    description: str


@runtime_checkable
class RobotFamily(Protocol):
    """What the core calls of a robot family (every method pure: no files written).

    :ivar design_variables: the family's design variables, in the order of a design point ``(l_upper, l_lower)``.
    :ivar joint_types: the joint types of one leg, proximal first (the catalogue assigns one motor per type).
    :ivar rules: the admissibility rules of its designs.
    """

    design_variables: tuple[DesignVariable, ...]
    layout: JointLayout
    """The robot's joint layout (legs, joint types, joint names)."""
    joint_types: tuple[str, ...]
    rules: Any
    """The geometric admissibility rules the samplers and the screen draw designs under: ``rules.mask(l_upper,
    l_lower)`` is the elementwise admissibility (a boolean array), ``rules.explain(l_upper, l_lower)`` says why one
    design is not admissible (``""`` when it is); :meth:`admissible` applies them."""

    def link_bounds(self, body: Any, catalog: Any, payload_mass: float) -> Any:
        """The admissible box of the design variables (:class:`~glamdring_core.robot.design.LinkBounds`, m) for this
        trunk, catalogue and payload (kg); raises :class:`~glamdring_core.robot.design.EmptyDesignSpaceError` when
        no design is admissible."""
        ...

    def admissible(self, l_upper: Any, l_lower: Any) -> np.ndarray:
        """Elementwise: may a robot be built at these link lengths (m)? A boolean array of their broadcast shape."""
        ...

    def stance(self, morph: Any) -> Any:
        """The standing pose of an admissible design (:class:`~glamdring_robot_quadruped.morphology.StancePose`: joint angles
        in rad and the hip-to-foot height in m)."""
        ...

    def tune_pd(self, morph: Any, payload_mass: float, body: Any, actuator_masses: Mapping[str, float]) -> Any:
        """PD gains per joint type (:class:`~glamdring_core.robot.design.PDGains`: kp N·m/rad, kd N·m·s/rad) for a design
        with these motors (joint type → mass, kg) and payload (kg)."""
        ...

    def build(self, morph: Any, body: Any, actuators: Mapping[str, Any], payload_mass: float, pd: Any,
              stance: tuple[float, float, float, float]) -> Any:
        """The robot description of one design (:class:`~glamdring_core.robot.description.RobotDescription`, what every
        simulator backend and writer takes) with these motors (joint type → actuator), payload (kg), gains and
        stance (one leg's joint angles in :attr:`layout` ``leg_joints`` order in rad, then the height in m)."""
        ...


#: Optional family method (not part of :class:`RobotFamily`): ``configure(robot, spec_file)`` takes the spec's
#: ``[robot]`` table (:class:`~glamdring_core.spec.model.RobotSpec`) and the spec file's path and returns the family
#: configured for it (e.g. with the robot read from ``[robot] path``), raising
#: :class:`~glamdring_core.base.errors.SpecError` for a table it cannot use. Families without it take no settings; a
#: family with it also gives ``contract_example``, a ``[robot]`` table the contract check configures it with.
CONFIGURE_HOOK = "configure"

#: The family a spec without ``[robot] family`` builds (the paper's box quadruped, ``glamdring_robot_quadruped``).
DEFAULT_FAMILY = "quadruped"


def default_layout() -> JointLayout:
    """The joint layout of :data:`DEFAULT_FAMILY`, looked up in the robot registry: the layout of an input that
    names no robot (a points file, a controller checked on its own, an evaluation given no layout)."""
    return registry("robot").get(DEFAULT_FAMILY).layout


@functools.lru_cache(maxsize=16)
def family_for(robot: Any, spec_file: str) -> Any:
    """The registered family ``robot.family``, configured with the ``[robot]`` table when it takes settings
    (:data:`CONFIGURE_HOOK`); cached, since configuring may read a robot file."""
    family = registry("robot").get(robot.family)
    configure = getattr(family, CONFIGURE_HOOK, None)
    return family if configure is None else configure(robot, spec_file)


