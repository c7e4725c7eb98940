"""The robot family ``file``: a quadruped read from the user's URDF or MJCF file, its thigh and calf the design space.

``[robot] family = "file"`` with ``path`` (and optionally ``thigh``/``calf`` link-name patterns and the box's
``scale_min``/``scale_max``) designs the leg lengths of that robot: the trunk, its mass and inertia, the hips and the
joint limits come from the file (:class:`~glamdring_robot_file.quadruped.ImportedQuadruped`), the thigh and calf are
rescaled to each design (mass ∝ length), and the catalogue assigns one motor per joint type as for the built-in
quadruped. The motors' torque–speed envelopes and electrical models come from the catalogue. Their masses replace
the file's motors where ``[robot] own_motor_mass`` says what those weigh (kg per joint type): each leg's own motors
are taken out of the links that hold them and the chosen ones put in
(:meth:`~glamdring_robot_file.quadruped.ImportedQuadruped.with_motor_masses`); without it the file's motors stay in
its links and the chosen motors' masses do not change the robot. The spec's ``[body]`` table is not used.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import attrs
import numpy as np
import pybullet_data

from glamdring_core.base.errors import SpecError
from glamdring_core.robot.design import EmptyDesignSpaceError, LinkBounds, PDGains
from glamdring_core.robot.family import DesignVariable
from glamdring_core.spec.model import RobotSpec
from glamdring_robot_file._parse import RobotFileError
from glamdring_robot_file.description import FileRobotDescription
from glamdring_robot_file.links import Inertial
from glamdring_robot_file.quadruped import STANCE_HEIGHT_FRACTION, ImportedQuadruped
from glamdring_robot_quadruped.constants import QUADRUPED
from glamdring_robot_quadruped.morphology import DEFAULT_RULES, AdmissibilityRules, StancePose, admissible_mask

#: ``[robot] path`` prefix naming a file that ships with PyBullet (``pybullet_data.getDataPath()``).
PYBULLET_DATA = "pybullet_data:"


def resolve_path(value: str, spec_file: str) -> Path:
    """``[robot] path`` as a file: ``pybullet_data:<path>`` inside PyBullet's data folder, a relative path from
    the spec file's folder, an absolute path as is."""
    if value.startswith(PYBULLET_DATA):
        return Path(pybullet_data.getDataPath()) / value[len(PYBULLET_DATA):]
    p = Path(value).expanduser()
    if not p.is_absolute() and spec_file and not spec_file.startswith("<"):
        p = Path(spec_file).resolve().parent / p
    return p


class FileFamily:
    """The ``file`` family (:class:`~glamdring_core.robot.family.RobotFamily`); registered unconfigured, it is
    configured from a spec's ``[robot]`` table by :meth:`configure`."""

    design_variables = (
        DesignVariable("l_upper", "m", "thigh length of the file's legs: hip-pitch joint to knee joint"),
        DesignVariable("l_lower", "m", "calf length of the file's legs: knee joint to foot centre"),
    )
    layout = QUADRUPED
    joint_types = QUADRUPED.joint_types
    contract_example = RobotSpec(family="file", path=PYBULLET_DATA + "a1/a1.urdf")
    """What the registry-wide contract test configures this family with: the Unitree A1 that ships with PyBullet."""

    def __init__(self, robot: ImportedQuadruped | None = None, scale: tuple[float, float] = (0.6, 1.5),
                 own_motor_mass: Mapping[str, float] | None = None) -> None:
        self.robot, self.scale = robot, scale
        self.own_motor_mass = None if own_motor_mass is None else dict(own_motor_mass)
        """The file's own motor mass per joint type (kg), or None: the file's motors stay and the chosen motors'
        masses do not change the robot."""
        self.bare = None if robot is None or own_motor_mass is None else robot.with_motor_masses(
            {j: -float(m) for j, m in own_motor_mass.items()})
        """The file's robot without its own motors (None without ``own_motor_mass``)."""

    # ----- configuration
    def configure(self, spec: Any, spec_file: str) -> FileFamily:
        """This family for the spec's ``[robot]`` table (:class:`~glamdring_core.spec.model.RobotSpec`): reads
        ``path``; :class:`SpecError` (exit 2) naming the file and what is missing when it is not a quadruped."""
        if not spec.path:
            raise SpecError(spec_file, "robot.path", None, "a URDF or MJCF file (or pybullet_data:<path>)",
                            'family "file" needs a robot file')
        path = resolve_path(spec.path, spec_file)
        if not path.is_file():
            raise SpecError(spec_file, "robot.path", spec.path, "an existing URDF or MJCF file", f"no such file {path}")
        if spec.scale_min >= spec.scale_max:
            raise SpecError(spec_file, "robot.scale_min", spec.scale_min, f"< robot.scale_max = {spec.scale_max}",
                            "empty scale range")
        try:
            robot = ImportedQuadruped.load(path, thigh=spec.thigh, calf=spec.calf)
        except RobotFileError as exc:
            raise SpecError(spec_file, "robot.path", spec.path, "a quadruped URDF/MJCF file", str(exc)) from None
        own = None if spec.own_motor_mass is None else dict(spec.own_motor_mass)
        try:
            return FileFamily(robot, (float(spec.scale_min), float(spec.scale_max)), own)
        except ValueError as exc:
            raise SpecError(spec_file, "robot.own_motor_mass", own,
                            "each motor lighter than the link of the file that holds it", str(exc)) from None

    @property
    def motor_note(self) -> str:
        """One line for the run log: whether the chosen motors' masses replace the file's."""
        if self.own_motor_mass is None:
            return ("motors: the file's own stay in its links and the chosen motors' masses do not change the robot "
                    "(set [robot] own_motor_mass to swap them mass for mass)")
        own = ", ".join(f"{j} {m:.3f} kg" for j, m in self.own_motor_mass.items())
        return f"motors: the chosen motors replace the file's own ({own}) mass for mass"

    def _robot(self) -> ImportedQuadruped:
        if self.robot is None:
            raise RobotFileError('the "file" robot family needs [robot] path (configure it from a spec)')
        return self.robot

    @property
    def rules(self) -> AdmissibilityRules:
        """The quadruped's rules with the file's hip-pitch and knee limits (leg FL, glamdring's convention)."""
        if self.robot is None:
            return DEFAULT_RULES
        hp, kn = self.robot.legs[0].joints[1].limits, self.robot.legs[0].joints[2].limits
        return attrs.evolve(DEFAULT_RULES, hip_pitch_limits=(float(hp[0]), float(hp[1])),
                            knee_limits=(float(kn[0]), float(kn[1])), stance_height_fraction=STANCE_HEIGHT_FRACTION)

    # ----- the design space
    def link_bounds(self, body: Any, catalog: Any, payload_mass: float) -> LinkBounds:
        """``[scale_min, scale_max]`` × the file's thigh and calf lengths (m)."""
        r = self._robot()
        lo, hi = self.scale
        bounds = LinkBounds((lo * r.thigh_length, hi * r.thigh_length), (lo * r.calf_length, hi * r.calf_length))
        u, ll = np.meshgrid(np.linspace(*bounds.upper, 9), np.linspace(*bounds.lower, 9))
        if not self.admissible(u, ll).any():
            raise EmptyDesignSpaceError(bounds.upper[0], bounds.upper[1],
                                        f"{r.path.name}: no thigh/calf pair of the box admits a stance inside the "
                                        "file's joint limits")
        return bounds

    def admissible(self, l_upper: Any, l_lower: Any) -> np.ndarray:
        return np.asarray(admissible_mask(l_upper, l_lower, self.rules), dtype=bool)

    # ----- one design
    def _scaled(self, morph: Any) -> ImportedQuadruped:
        return self._robot().scaled(float(morph.l_upper), float(morph.l_lower))

    def _built(self, morph: Any, motor_masses: Mapping[str, float]) -> ImportedQuadruped:
        """The scaled robot with ``motor_masses`` (kg per joint type) in place of the file's own motors (the file's
        as they are without ``own_motor_mass``). The links are scaled bare, so a motor's mass is not stretched."""
        if self.bare is None:
            return self._scaled(morph)
        scaled = self.bare.scaled(float(morph.l_upper), float(morph.l_lower))
        return scaled.with_motor_masses({j: float(motor_masses[j]) for j in self.joint_types}, where=self._robot())

    def stance(self, morph: Any) -> StancePose:
        """Leg FL's stance of the scaled robot (the file's zero pose accounted for) at
        ``STANCE_HEIGHT_FRACTION`` × (thigh + calf) below the hip-pitch joint."""
        q = self._scaled(morph).default_stance()
        height = STANCE_HEIGHT_FRACTION * (float(morph.l_upper) + float(morph.l_lower))
        return StancePose(float(q[0]), float(q[1]), float(q[2]), height)

    def tune_pd(self, morph: Any, payload_mass: float, body: Any, actuator_masses: Mapping[str, float]) -> PDGains:
        """The quadruped's PD rule on the scaled robot's own mass matrix in its stance, with ``actuator_masses`` in
        place of the file's motors where ``own_motor_mass`` is known (see the module docstring)."""
        kp, kd = self._built(morph, actuator_masses).default_gains()
        return PDGains(kp=kp, kd=kd)

    def build(self, morph: Any, body: Any, actuators: Mapping[str, Any], payload_mass: float, pd: Any,
              stance: tuple[float, float, float, float]) -> FileRobotDescription:
        """The scaled robot with the chosen motors' masses (where ``own_motor_mass`` is known) and the payload as a
        point mass at the trunk's centre of mass (in its written inertial, so both engines carry it)."""
        robot = self._built(morph, {j: float(actuators[j].mass) for j in self.joint_types})
        mass_without_payload = float(robot.total_mass)
        if payload_mass > 0:
            point = Inertial(float(payload_mass), robot.trunk.com.copy(), np.zeros((3, 3)))
            robot = attrs.evolve(robot, trunk=Inertial.combine([robot.trunk, point]))
        _, half = robot.trunk_box()
        leg = robot.legs[0]
        limits = {jt: (float(j.limits[0]), float(j.limits[1])) for jt, j in zip(QUADRUPED.joint_types, leg.joints,
                                                                                   strict=True)}
        return FileRobotDescription(
            body_length=float(2 * half[0]), body_width=float(2 * half[1]), body_height=float(2 * half[2]),
            body_mass=float(robot.trunk.mass), l_upper=float(morph.l_upper), l_lower=float(morph.l_lower),
            payload_mass=float(payload_mass), actuators=dict(actuators), kp=dict(pd.kp), kd=dict(pd.kd),
            stance=(float(stance[0]), float(stance[1]), float(stance[2])), stance_height=float(stance[3]),
            joint_limits=limits, foot_radius=float(robot.foot_radius), imported=robot,
            robot_mass=mass_without_payload)
