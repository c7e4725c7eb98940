"""Motor coverage and assignment: ``Covers(a, E[j], margin)`` (:func:`covers`) and the cheapest-cover assignment
of Algorithm 1 (:func:`assign`) over the operating points logged per joint type.

Operating points are (|q̇| rad/s, |τ| N·m) pairs; the margin semantics are in ``docs/actuators.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import attrs
import numpy as np

from glamdring_core.actuators.model import DEFAULT_MARGIN, Actuator, Catalog, did_you_mean
from glamdring_core.base.errors import GlamdringError
from glamdring_core.base.layout import JointLayout


def as_points(points: Any, what: str = "points") -> np.ndarray:
    """Operating points as an (n, 2) float array of (|q̇| rad/s, |τ| N·m); signs are dropped. Raises on bad shape/NaN."""
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise GlamdringError(f"{what}: expected an (n, 2) array of (|q̇| rad/s, |τ| N·m) numbers") from None
    if arr.size == 0:
        return np.zeros((0, 2))
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise GlamdringError(f"{what}: expected an (n, 2) array of (|q̇| rad/s, |τ| N·m) points, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise GlamdringError(f"{what}: operating points must be finite numbers")
    return np.abs(arr)


def demand_ratios(actuator: Actuator, points: Any) -> np.ndarray:
    """Per point: max(|τ|/τ_max(|q̇|), |q̇|/ω₀), with ω₀ = V/Kt_joint; |τ|>0 where τ_max=0 gives ∞, |τ|=0 gives 0."""
    p = as_points(points)
    if len(p) == 0:
        return np.zeros(0)
    speed, tau = p[:, 0], p[:, 1]
    available = actuator.max_torque(speed)
    with np.errstate(divide="ignore", invalid="ignore"):
        torque_ratio = np.where(tau > 0, tau / available, 0.0)
    torque_ratio = np.where((tau > 0) & (available <= 0), np.inf, torque_ratio)
    return np.maximum(torque_ratio, speed / actuator.no_load_speed_model)


def coverage_ratio(actuator: Actuator, points: Any) -> float:
    """Worst demand/available over the points (0 for no points): ≤ 1/(1+margin) means :func:`covers`."""
    r = demand_ratios(actuator, points)
    return float(r.max()) if len(r) else 0.0


def covers(actuator: Actuator, points: Any, margin: float = DEFAULT_MARGIN) -> bool:
    """Whether the actuator covers every operating point with the safety margin.

    A point (|q̇|, |τ|) is covered when ``|τ|·(1+margin) ≤ τ_max(|q̇|)`` (torque demand inflated by the margin, the
    envelope read at the logged speed) and ``|q̇|·(1+margin) ≤ V/Kt_joint`` (the same margin on speed, so a
    near-zero-torque point cannot sit at the no-load speed). Equivalently ``coverage_ratio·(1+margin) ≤ 1``.
    """
    _check_margin(margin)
    return coverage_ratio(actuator, points) * (1.0 + margin) <= 1.0


def _check_margin(margin: float) -> None:
    if not (isinstance(margin, (int, float)) and 0.0 <= margin < 10.0):
        raise GlamdringError(f"margin = {margin!r}: expected a number in [0, 10) (0.15 = 15 %)")


def torque_headroom(actuator: Actuator, points: Any) -> float:
    """min over loaded points of τ_max(|q̇|)/|τ| (∞ when no point carries torque): the payload-margin reserve."""
    p = as_points(points)
    loaded = p[p[:, 1] > 0] if len(p) else p
    if len(loaded) == 0:
        return math.inf
    return float(np.min(actuator.max_torque(loaded[:, 0]) / loaded[:, 1]))


@attrs.frozen
class Assignment:
    """Result of :func:`assign`: one catalogue actuator name (or None) per joint type."""

    actuators: dict[str, str | None] = attrs.field(hash=False)
    """Joint type → chosen actuator name, ``None`` where no catalogue motor covers the joint."""
    messages: list[str] = attrs.field(hash=False)
    """One line per uncovered joint type, saying how far the best motor is from covering it."""
    ratios: dict[str, float] = attrs.field(factory=dict, hash=False)
    """Joint type → coverage ratio of the chosen (or, if none, the best) actuator."""
    binding: dict[str, tuple[float, float]] = attrs.field(factory=dict, hash=False)
    """Uncovered joint type → its binding operating point (|q̇| rad/s, |τ| N·m): the one farthest outside the
    best motor's envelope, as named in its message."""
    overheating: tuple[str, ...] = attrs.field(default=(), hash=False)
    """Uncovered joint types whose peaks some motor covers but whose RMS torque none carries (:func:`runs_cool`)."""

    @property
    def ok(self) -> bool:
        """True when every joint type got an actuator."""
        return all(v is not None for v in self.actuators.values())

    def names(self) -> dict[str, str]:
        """Joint type → chosen actuator name; raises ValueError when a joint type is uncovered (``not ok``)."""
        if not self.ok:
            raise ValueError("no complete motor assignment: " + "; ".join(self.messages))
        return {j: str(n) for j, n in self.actuators.items()}


def runs_cool(actuator: Actuator, rms_torque: float | None, margin: float = 0.0) -> bool:
    """Whether the actuator carries an RMS joint torque (N·m) continuously: ``rms·(1+margin) ≤ rated_torque``, the
    torque whose copper loss holds the winding at its limit in steady state (:mod:`glamdring_core.actuators.thermal`); True
    when the RMS torque is unknown (None). Motor choice uses the envelope's margin, because Refine retunes the gait
    on the chosen motors afterwards; the verdict with the assigned motors uses none (the rating is the limit)."""
    return rms_torque is None or rms_torque * (1.0 + margin) <= actuator.rated_torque


def assign(points_by_joint: Mapping[str, Any], catalog: Catalog, margin: float = DEFAULT_MARGIN,
           rms_by_joint: Mapping[str, float] | None = None, joint_types: Sequence[str] | None = None) -> Assignment:
    """Per joint type, the lowest-cost actuator that :func:`covers` its points and :func:`runs_cool` at its RMS
    torque (ties: lighter, then file order).

    :param points_by_joint: joint type → (n, 2) points (|q̇| rad/s, |τ| N·m).
        An empty point set is covered by the cheapest motor.
    :param rms_by_joint: joint type → the largest RMS torque (N·m) among its actuators; None: peaks only.
    :param joint_types: the robot's joint types (its layout's ``joint_types``): a key of ``points_by_joint`` outside
        them is an error, and messages follow their order; None: the keys of ``points_by_joint``, in their order.
    """
    _check_margin(margin)
    order_types = tuple(points_by_joint) if joint_types is None else tuple(joint_types)
    unknown = [j for j in points_by_joint if j not in order_types]
    if unknown:
        raise GlamdringError(f"unknown joint type {unknown[0]!r}{did_you_mean(unknown[0], list(order_types))}; "
                             f"expected {', '.join(order_types)}")
    order = sorted(range(len(catalog.actuators)),
                   key=lambda k: (catalog.actuators[k].cost, catalog.actuators[k].mass, k))
    ranked = [catalog.actuators[k] for k in order]
    chosen: dict[str, str | None] = {}
    ratios: dict[str, float] = {}
    messages: list[str] = []
    binding: dict[str, tuple[float, float]] = {}
    overheating: list[str] = []
    for joint in (j for j in order_types if j in points_by_joint):  # messages in joint-type order
        p = as_points(points_by_joint[joint], what=f"points for {joint}")
        r = {a.name: coverage_ratio(a, p) for a in ranked}
        rms = None if rms_by_joint is None else rms_by_joint.get(joint)
        pick = next((a for a in ranked if r[a.name] * (1.0 + margin) <= 1.0 and runs_cool(a, rms, margin)), None)
        if pick is not None:
            chosen[joint], ratios[joint] = pick.name, r[pick.name]
            continue
        peak_ok = [a for a in ranked if r[a.name] * (1.0 + margin) <= 1.0]
        if peak_ok and rms is not None:  # the peaks fit some motor, the continuous torque none of them
            best = max(peak_ok, key=lambda a: a.rated_torque)
            chosen[joint], ratios[joint] = None, r[best.name]
            messages.append(f"no catalogue motor covers joint {joint} continuously: RMS torque {rms:.1f} N·m with "
                            f"{margin:.0%} margin is above the rated torque of every motor that covers its peaks "
                            f"(largest: {best.name}, {best.rated_torque:.1f} N·m); it would overheat")
            overheating.append(joint)
            continue
        best = min(ranked, key=lambda a: (r[a.name], -a.no_load_speed_model, a.cost))  # all-inf ties → fastest
        chosen[joint], ratios[joint] = None, r[best.name]
        messages.append(_infeasible_message(joint, p, best, margin))
        if len(p):
            speed, tau = p[int(np.argmax(demand_ratios(best, p)))]
            binding[joint] = (float(speed), float(tau))
    return Assignment(chosen, messages, ratios, binding, tuple(overheating))


def _infeasible_message(joint: str, points: np.ndarray, best: Actuator, margin: float) -> str:
    k = int(np.argmax(demand_ratios(best, points)))
    speed, tau = points[k]
    avail = best.max_torque(speed)
    ratio = coverage_ratio(best, points)
    if not np.isfinite(ratio):
        return (
            f"no catalogue motor covers joint {joint}: demand {tau:.1f} N·m at {speed:.1f} rad/s is beyond the "
            f"speed of every unit (fastest no-load with {margin:.0%} margin: {best.name}, "
            f"{best.no_load_speed_model / (1 + margin):.1f} rad/s)"
        )
    return (
        f"no catalogue motor covers joint {joint}: peak demand {tau:.1f} N·m at {speed:.1f} rad/s vs best available "
        f"{best.name} ({avail:.1f} N·m at that speed, no-load {best.no_load_speed_model:.1f} rad/s; "
        f"demand/available {ratio:.2f} > {1 / (1 + margin):.2f} allowed with {margin:.0%} margin)"
    )


def motor_cost(actuators: Mapping[str, Actuator], layout: JointLayout) -> float:
    """What the motors of one robot cost (USD): each joint type's motor times the joints of that type in ``layout``."""
    return float(sum(layout.count(j) * actuators[j].cost for j in layout.joint_types))
