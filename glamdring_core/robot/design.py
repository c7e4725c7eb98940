"""The design plane every robot family works in, and the values that cross it.

A design is a point ``(l_upper, l_lower)`` of two leg-link lengths (m) — the space the samplers, the screen and the
morphology-conditioned policy share — inside an admissible box (:class:`LinkBounds`) that the family computes for a
trunk (:class:`Body`), a catalogue and a payload. A built design carries PD gains per joint type (:class:`PDGains`)
and, before motors are assigned, the catalogue's strongest unit on every joint type (:func:`nominal_actuators`).
Every family's leg is a planar two-link chain (hip-pitch → thigh → knee → shank → foot), so the stance solution of
such a leg (:func:`stance_angles`) is here too. Nothing here depends on a robot's shape: that is the family's
(``glamdring_robot_quadruped`` for the paper's box quadruped).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

import attrs
import numpy as np

from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.base.errors import FieldError, GlamdringError

G: float = 9.81
"""Gravitational acceleration (m/s²)."""


def _check_length(name: str, value: Any, file: str = "<morphology>") -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not math.isfinite(value) or value <= 0:
        raise FieldError(file, name, value, "a finite length > 0 m")



@attrs.frozen
class Body:
    """The trunk, a solid box. Defaults: the paper's Go2-proportioned trunk (Experiments)."""

    length: float = 0.72
    """Trunk length along x (m); also sets the cap ``0.75 · length`` of the upper link bound."""
    width: float = 0.18
    """Trunk width along y (m)."""
    height: float = 0.22
    """Trunk height along z (m)."""
    mass: float = 7.0
    """Trunk mass without legs or payload (kg)."""

    def __attrs_post_init__(self) -> None:
        for f in ("length", "width", "height", "mass"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise FieldError("<body>", f"body.{f}", v, "a finite number > 0 (m or kg)")


@attrs.frozen
class Morphology:
    """One link-length variant: thigh ``l_upper`` and shank ``l_lower`` (m), hip-pitch axis → knee → foot centre."""

    l_upper: float = attrs.field(converter=float)
    l_lower: float = attrs.field(converter=float)

    def __attrs_post_init__(self) -> None:
        _check_length("l_upper", self.l_upper)
        _check_length("l_lower", self.l_lower)

    @property
    def aspect_ratio(self) -> float:
        """Segment aspect ratio ``max(l_u, l_l) / min(l_u, l_l)`` (≥ 1, dimensionless)."""
        return max(self.l_upper, self.l_lower) / min(self.l_upper, self.l_lower)

    @property
    def leg_length(self) -> float:
        """Full leg length ``l_upper + l_lower`` (m)."""
        return self.l_upper + self.l_lower

    def as_array(self) -> np.ndarray:
        """``[l_upper, l_lower]`` (m) as a float array of shape (2,)."""
        return np.array([self.l_upper, self.l_lower], dtype=float)

    def to_dict(self) -> dict[str, float]:
        """``{"upper": l_upper, "lower": l_lower}`` in m (the ``result.json`` layout)."""
        return {"upper": self.l_upper, "lower": self.l_lower}

    def __iter__(self) -> Iterator[float]:
        return iter((self.l_upper, self.l_lower))


class EmptyDesignSpaceError(GlamdringError):
    """The upper link bound fell below the lower one: no leg the library can hold up clears its own hip.

    Raised by a family's ``link_bounds``; the synthesis reports the spec infeasible for the library.
    """

    def __init__(self, lower: float, upper: float, reason: str) -> None:
        self.lower, self.upper = lower, upper
        super().__init__(
            f"empty link-length design space: upper bound {upper:.3f} m < lower bound {lower:.3f} m ({reason})"
        )


@attrs.frozen
class LinkBounds:
    """The admissible box 𝓛 = ``upper`` × ``lower``, each a ``(lo, hi)`` pair of link lengths in m."""

    upper: tuple[float, float]
    lower: tuple[float, float]

    def __attrs_post_init__(self) -> None:
        for name in ("upper", "lower"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
                raise FieldError("<bounds>", name, (lo, hi), "0 < lo ≤ hi, finite lengths in m")

    @property
    def lo(self) -> np.ndarray:
        """``[upper_lo, lower_lo]`` (m)."""
        return np.array([self.upper[0], self.lower[0]], dtype=float)

    @property
    def hi(self) -> np.ndarray:
        """``[upper_hi, lower_hi]`` (m)."""
        return np.array([self.upper[1], self.lower[1]], dtype=float)

    def contains(self, morph: Morphology, tol: float = 1e-12) -> bool:
        """Whether ``morph`` lies in the box (inclusive, with tolerance ``tol`` m)."""
        x = morph.as_array()
        return bool(np.all(x >= self.lo - tol) and np.all(x <= self.hi + tol))

    def to_dict(self) -> dict[str, list[float]]:
        """``{"upper": [lo, hi], "lower": [lo, hi]}`` in m (the ``glamdring bounds --json`` output)."""
        return {"upper": [float(v) for v in self.upper], "lower": [float(v) for v in self.lower]}


@attrs.frozen
class PDGains:
    """Joint PD gains per joint type (one entry per joint type of the robot's layout, the same in ``kp`` and ``kd``):
    ``kp`` in N·m/rad, ``kd`` in N·m·s/rad."""

    kp: dict[str, float]
    kd: dict[str, float]

    def __attrs_post_init__(self) -> None:
        for name in ("kp", "kd"):
            d = getattr(self, name)
            if not d or set(d) != set(self.kp):
                raise FieldError("<pd>", name, sorted(d), f"one gain per joint type, the same in kp and kd ({sorted(self.kp)})")
            for jt, v in d.items():
                if not (isinstance(v, float) and math.isfinite(v) and v > 0):
                    raise FieldError("<pd>", f"{name}.{jt}", v, "a finite float > 0")

    def to_dict(self) -> dict[str, dict[str, float]]:
        """``{"kp": {joint_type: N·m/rad}, "kd": {joint_type: N·m·s/rad}}`` as plain floats."""
        return {"kp": {jt: float(v) for jt, v in self.kp.items()}, "kd": {jt: float(self.kd[jt]) for jt in self.kp}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Mapping[str, float]]) -> PDGains:
        """Inverse of :meth:`to_dict`."""
        return cls(kp={k: float(v) for k, v in data["kp"].items()}, kd={k: float(v) for k, v in data["kd"].items()})


def nominal_actuators(joint_types: Iterable[str], catalog: str = "default") -> dict[str, Any]:
    """The nominal actuator for every joint type before assignment: the catalogue's strongest unit.

    Why the strongest: during training the gait must not be clipped by a motor that has not been chosen yet; the
    logged envelope then selects the real motor and Refine rebuilds with its mass.
    """
    strongest = load_catalog(catalog).strongest()
    return {jt: strongest for jt in joint_types}


def stance_angles(l_upper: float, l_lower: float, height: float) -> tuple[float, float] | None:
    """Hip-pitch and knee angles (rad) that put the foot straight under the hip at ``height`` (m) below it.

    Returns ``None`` when no such pose exists (height not in ``(|l_u − l_l|, l_u + l_l)``). The knee is bent
    backward (negative angle), the Go2 convention.
    """
    if height <= abs(l_upper - l_lower) or height >= l_upper + l_lower:
        return None
    c = (height**2 - l_upper**2 - l_lower**2) / (2.0 * l_upper * l_lower)
    knee = -math.acos(min(1.0, max(-1.0, c)))
    px = -l_lower * math.sin(knee)
    pz = -l_upper - l_lower * math.cos(knee)
    hip_pitch = math.atan2(px, -pz)
    return hip_pitch, knee
