"""The joint layout of a legged robot: its legs, the joints of each leg, and the order of every joint array.

A :class:`JointLayout` is where the core takes every size and joint name from: the length of a joint array, the
number of legs a controller reports phases for, which columns of a joint array belong to one joint type (the
catalogue assigns one motor per joint type), and the joint names a robot file must carry.

Conventions (shared by every joint array in glamdring: targets, angles, speeds, torques, powers, gains, limits):

* Joints are **leg-major**: the joints of the first leg in leg order, then those of the second, and so on. Joint
  ``i`` belongs to leg ``i // joints_per_leg`` and is that leg's joint ``i % joints_per_leg``.
* Every leg has the same joints, in the same order (``leg_joints``), so a flat ``(…, n_joints)`` array reshapes to
  ``(…, n_legs, joints_per_leg)`` and back (:meth:`JointLayout.per_leg`, :meth:`JointLayout.flat`).
* A joint's name is ``<leg>_<joint type>`` (e.g. ``FL_hip_roll``): the names of the robot file's joints and
  actuators.
* Angles are in rad, speeds in rad/s, torques in N·m; a layout itself carries names and counts only.

Every robot family gives its own layout (``family.layout``); the paper's box quadruped's is
in ``glamdring_robot_quadruped.constants``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import attrs
import numpy as np


def _as_names(value: Iterable[str]) -> tuple[str, ...]:
    """Names as a tuple (a list from TOML or JSON is accepted; one string is not a sequence of names)."""
    if isinstance(value, str):
        raise ValueError(f"JointLayout names must be a sequence of names, got the string {value!r}")
    return tuple(value)


def _names(_inst: Any, attribute: attrs.Attribute, value: tuple[str, ...]) -> None:
    """A non-empty tuple of distinct, non-empty strings."""
    if not isinstance(value, tuple) or not value:
        raise ValueError(f"JointLayout.{attribute.name} must be a non-empty tuple of names, got {value!r}")
    if not all(isinstance(v, str) and v for v in value):
        raise ValueError(f"JointLayout.{attribute.name} must hold non-empty strings, got {value!r}")
    if attribute.name == "legs" and len(set(value)) != len(value):
        raise ValueError(f"JointLayout.legs must be distinct, got {value!r}")


@attrs.frozen
class JointLayout:
    """The legs of a legged robot and the joints of each leg, in the order of every joint array.

    :param legs: leg names in leg order (e.g. ``("FL", "FR", "RL", "RR")``); distinct.
    :param leg_joints: the joint type of each joint of one leg, proximal to distal (e.g.
        ``("hip_roll", "hip_pitch", "knee")``); every leg has these joints in this order.
    """

    legs: tuple[str, ...] = attrs.field(converter=_as_names, validator=_names)
    leg_joints: tuple[str, ...] = attrs.field(converter=_as_names, validator=_names)

    def __attrs_post_init__(self) -> None:
        names = self.joint_names
        if len(set(names)) != len(names):
            raise ValueError(f"JointLayout joint names are not distinct: {names}")

    # ----- counts -----
    @property
    def n_legs(self) -> int:
        """Number of legs."""
        return len(self.legs)

    @property
    def joints_per_leg(self) -> int:
        """Number of joints of one leg."""
        return len(self.leg_joints)

    @property
    def n_joints(self) -> int:
        """Number of joints of the robot (``n_legs × joints_per_leg``): the length of every joint array."""
        return self.n_legs * self.joints_per_leg

    # ----- names -----
    @property
    def joint_types(self) -> tuple[str, ...]:
        """The distinct joint types, in their first order along a leg (one catalogue motor is chosen per type)."""
        return tuple(dict.fromkeys(self.leg_joints))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Every joint's name ``<leg>_<joint type>``, leg-major (``FL_hip_roll, FL_hip_pitch, FL_knee, FR_…``)."""
        return tuple(f"{leg}_{jt}" for leg in self.legs for jt in self.leg_joints)

    def _check_index(self, i: int) -> int:
        if not 0 <= i < self.n_joints:
            raise IndexError(f"joint index {i} outside 0..{self.n_joints - 1}")
        return int(i)

    def joint_type_of(self, i: int) -> str:
        """The joint type of joint ``i`` (flat, leg-major index)."""
        return self.leg_joints[self._check_index(i) % self.joints_per_leg]

    def leg_of(self, i: int) -> str:
        """The name of the leg that joint ``i`` (flat, leg-major index) belongs to."""
        return self.legs[self._check_index(i) // self.joints_per_leg]

    def columns(self, joint_type: str) -> list[int]:
        """The flat indices of every joint of type ``joint_type``, in leg order (e.g. the 4 knees)."""
        if joint_type not in self.leg_joints:
            raise KeyError(f"unknown joint type {joint_type!r}; this layout has {', '.join(self.joint_types)}")
        return [i for i in range(self.n_joints) if self.joint_type_of(i) == joint_type]

    def count(self, joint_type: str) -> int:
        """How many joints of the robot are of type ``joint_type`` (how many motors of that type it carries)."""
        return len(self.columns(joint_type))

    # ----- arrays -----
    def per_leg(self, a: Any) -> np.ndarray:
        """A flat joint array ``(…, n_joints)`` as ``(…, n_legs, joints_per_leg)`` (a view where numpy can)."""
        arr = np.asarray(a)
        if arr.ndim < 1 or arr.shape[-1] != self.n_joints:
            raise ValueError(f"a joint array needs {self.n_joints} entries on its last axis, got shape {arr.shape}")
        return arr.reshape(arr.shape[:-1] + (self.n_legs, self.joints_per_leg))

    def flat(self, a: Any) -> np.ndarray:
        """A per-leg joint array ``(…, n_legs, joints_per_leg)`` as the flat ``(…, n_joints)``; inverts :meth:`per_leg`."""
        arr = np.asarray(a)
        if arr.ndim < 2 or arr.shape[-2:] != (self.n_legs, self.joints_per_leg):
            raise ValueError(f"a per-leg joint array needs shape (…, {self.n_legs}, {self.joints_per_leg}), "
                             f"got {arr.shape}")
        return arr.reshape(arr.shape[:-2] + (self.n_joints,))

    def tile(self, per_joint: Any) -> np.ndarray:
        """The flat ``(n_joints,)`` array (or ``(n_joints, …)`` for trailing axes) that repeats one leg's values
        ``per_joint`` (``(joints_per_leg, …)``, in :attr:`leg_joints` order) on every leg."""
        arr = np.asarray(per_joint)
        if arr.ndim < 1 or arr.shape[0] != self.joints_per_leg:
            raise ValueError(f"one leg's values need {self.joints_per_leg} entries, got shape {arr.shape}")
        return np.tile(arr, (self.n_legs,) + (1,) * (arr.ndim - 1))

    def by_joint(self, values: Any) -> list[Any]:
        """The flat list (length ``n_joints``) of ``values[joint type]`` for every joint, leg-major."""
        return [values[self.joint_type_of(i)] for i in range(self.n_joints)]

    def leg_values(self, values: Any) -> tuple[Any, ...]:
        """One leg's ``values[joint type]`` (length ``joints_per_leg``), in :attr:`leg_joints` order."""
        return tuple(values[jt] for jt in self.leg_joints)


def joint_type_label(joint_type: str, sep: str = " ") -> str:
    """A joint type in words for tables and reports: its ``_`` replaced by ``sep`` (``hip_roll`` → ``hip roll``)."""
    return joint_type.replace("_", sep)


def joint_type_abbrev(joint_type: str) -> str:
    """A joint type's short column label: the first letter of each ``_``-separated word (``hip_roll`` → ``hr``)."""
    return "".join(w[0] for w in joint_type.split("_") if w)
