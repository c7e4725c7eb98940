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
    layout: Any
    """The robot's joint layout (:class:`~glamdring_core.base.layout.JointLayout`: legs, joint types, joint names)."""
    joint_types: tuple[str, ...]
    rules: Any
    """The geometric admissibility rules (:class:`~glamdring_robot_quadruped.morphology.AdmissibilityRules`) the samplers and
    the screen draw designs under; :meth:`admissible` applies them."""

    def link_bounds(self, body: Any, catalog: Any, payload_mass: float) -> Any:
        """The admissible box of the design variables (:class:`~glamdring_robot_quadruped.morphology.LinkBounds`, m) for this
        trunk, catalogue and payload (kg); raises :class:`~glamdring_robot_quadruped.morphology.EmptyDesignSpaceError` when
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
        """PD gains per joint type (:class:`~glamdring_robot_quadruped.pd.PDGains`: kp N·m/rad, kd N·m·s/rad) for a design
        with these motors (joint type → mass, kg) and payload (kg)."""
        ...

    def build(self, morph: Any, body: Any, actuators: Mapping[str, Any], payload_mass: float, pd: Any,
              stance: tuple[float, float, float, float]) -> Any:
        """The robot description of one design (:class:`~glamdring_robot_quadruped.writers.RobotDescription`, what every
        simulator backend and writer takes) with these motors (joint type → actuator), payload (kg), gains and
        stance (one leg's joint angles in :attr:`layout` ``leg_joints`` order in rad, then the height in m)."""
        ...


#: Optional family method (not part of :class:`RobotFamily`): ``configure(robot, spec_file)`` takes the spec's
#: ``[robot]`` table (:class:`~glamdring_core.spec.model.RobotSpec`) and the spec file's path and returns the family
#: configured for it (e.g. with the robot read from ``[robot] path``), raising
#: :class:`~glamdring_core.base.errors.SpecError` for a table it cannot use. Families without it take no settings; a
#: family with it also gives ``contract_example``, a ``[robot]`` table the contract check configures it with.
CONFIGURE_HOOK = "configure"


@functools.lru_cache(maxsize=16)
def family_for(robot: Any, spec_file: str) -> Any:
    """The registered family ``robot.family``, configured with the ``[robot]`` table when it takes settings
    (:data:`CONFIGURE_HOOK`); cached, since configuring may read a robot file."""
    from glamdring_core.extend import registry as plugins

    family = plugins.registry("robot").get(robot.family)
    configure = getattr(family, CONFIGURE_HOOK, None)
    return family if configure is None else configure(robot, spec_file)


def check_robot_family(family: Any) -> None:
    """Contract check for a robot family: design variables named with units, a non-empty box whose centre region
    holds an admissible design, and a robot built there that both writers describe and MuJoCo loads standing.
    Raises ``AssertionError`` naming the violated clause."""
    import mujoco

    from glamdring_core.actuators import load_catalog
    from glamdring_robot_quadruped.morphology import Body, Morphology
    from glamdring_robot_quadruped.writers import nominal_actuators, to_mjcf, to_urdf

    configure = getattr(family, CONFIGURE_HOOK, None)
    if configure is not None:  # a family that takes settings is checked as configured by its own example
        example = getattr(family, "contract_example", None)
        assert example is not None, "a family with configure() must give a contract_example [robot] table"
        family = configure(example, "<contract>")
    assert isinstance(family, RobotFamily), "object does not implement the RobotFamily protocol"
    names = [v.name for v in family.design_variables]
    assert len(names) == 2 and len(set(names)) == 2, f"two distinct design variables expected, got {names}"
    assert all(v.unit and v.description for v in family.design_variables), "every design variable needs a unit and a description"
    assert family.joint_types and len(set(family.joint_types)) == len(family.joint_types), "joint types must be distinct"
    assert tuple(family.layout.joint_types) == tuple(family.joint_types), "joint_types must be the layout's"
    body = Body()
    catalog = load_catalog("default")
    bounds = family.link_bounds(body, catalog, 0.0)
    (ulo, uhi), (llo, lhi) = bounds.upper, bounds.lower
    assert 0 < ulo <= uhi and 0 < llo <= lhi, f"link bounds must be positive intervals, got {bounds}"
    grid_u, grid_l = np.meshgrid(np.linspace(ulo, uhi, 7), np.linspace(llo, lhi, 7))
    mask = np.asarray(family.admissible(grid_u, grid_l))
    assert mask.shape == grid_u.shape and mask.dtype == bool, "admissible must return a boolean array of the input shape"
    assert mask.any(), "no admissible design on a 7 × 7 grid of the box"
    i, j = np.argwhere(mask)[len(np.argwhere(mask)) // 2]
    morph = Morphology(float(grid_u[i, j]), float(grid_l[i, j]))
    pose = family.stance(morph)
    acts = nominal_actuators("default")
    gains = family.tune_pd(morph, 0.0, body, {jt: float(acts[jt].mass) for jt in family.joint_types})
    assert all(gains.kp[jt] > 0 and gains.kd[jt] > 0 for jt in family.joint_types), "PD gains must be positive"
    desc = family.build(morph, body, acts, 0.0, gains, pose.as_tuple())
    assert desc.total_mass > 0, "a built robot must have a positive mass"
    model = mujoco.MjModel.from_xml_string(to_mjcf(desc, standalone=True))
    joints = desc.joint_names()
    assert list(joints) == list(family.layout.joint_names), "the robot's joints must be the layout's, in its order"
    assert model.nu == len(joints), f"one actuator per joint expected ({model.nu} for {len(joints)} joints)"
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stance") >= 0, "the MJCF needs a 'stance' keyframe"
    assert "<robot" in to_urdf(desc), "to_urdf must write a URDF robot"
