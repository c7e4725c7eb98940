"""Feasibility of a variant (Algorithm 1 line 17) and the payload margin used by the ``payload`` objective.

A variant is feasible when (i) it stays upright for the whole evaluation, (ii) its mean forward velocity lies in
[v_min, v_max], (iii) every actuator's time-averaged electrical power is ≤ P_max and (iv) for every joint type some
catalogue actuator covers all its logged operating points with the margin and carries the gait's RMS torque
continuously (RMS ≤ rated torque: the winding stays below its limit, :mod:`glamdring_core.actuators.thermal`). Every failed
check is recorded with *how much* it failed by, so an infeasible answer explains itself.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping
from typing import Any

import attrs
import numpy as np

from glamdring_core.actuators.assignment import Assignment, assign, coverage_ratio, covers, runs_cool, torque_headroom
from glamdring_core.actuators.model import Catalog
from glamdring_core.base.layout import JointLayout
from glamdring_core.evaluation.rollouts import VariantMetrics
from glamdring_core.robot.family import default_layout


@attrs.frozen
class Reason:
    """One failed check: ``check`` ∈ {fell, too_slow, too_fast, power, envelope, thermal}, the joint type where it applies,
    the measured ``value``, the ``limit`` it violated, and a human sentence."""

    check: str
    message: str
    joint: str | None = None
    value: float | None = None
    limit: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return attrs.asdict(self)


@attrs.frozen
class Feasibility:
    """The verdict on one variant: ``feasible``, the failed checks, and the cheapest covering assignment."""

    feasible: bool
    reasons: tuple[Reason, ...]
    assignment: Assignment

    def to_dict(self) -> dict[str, Any]:
        return {
            "feasible": self.feasible,
            "reasons": [r.to_dict() for r in self.reasons],
            "actuators": dict(self.assignment.actuators),
            "coverage_ratios": dict(self.assignment.ratios),
        }


def joint_points(m: VariantMetrics, joint: str) -> np.ndarray:
    """A variant's logged operating points of one joint type as an (n, 2) array (|q̇| rad/s, max|τ| N·m)."""
    return np.asarray(m.operating_points.get(joint, []), dtype=float).reshape(-1, 2)


def rms_by_joint_type(m: VariantMetrics, layout: JointLayout | None = None) -> dict[str, float] | None:
    """Per joint type of the robot's ``layout`` (None: the default family's) the largest RMS joint torque (N·m)
    among its actuators over the evaluation; None when the evaluation logged no mean squared torques."""
    if m.joint_stats is None:
        return None
    layout = default_layout() if layout is None else layout
    tau_sq = np.asarray(m.joint_stats["tau_sq"], dtype=float)
    return {j: float(np.sqrt(max(tau_sq[layout.columns(j)].max(), 0.0))) for j in layout.joint_types}


def locomotion_reasons(m: VariantMetrics, v_min: float, v_max: float, p_max: float,
                       layout: JointLayout | None = None) -> list[Reason]:
    """The checks that do not depend on a motor: upright, velocity band, per-actuator power (``layout``: the
    robot's joint layout; None: the default family's)."""
    reasons: list[Reason] = []
    if not m.upright:
        reasons.append(Reason("fell", f"fell after {m.first_fall_time:.2f} s", value=m.first_fall_time))
    if m.velocity < v_min:
        reasons.append(Reason("too_slow", f"v̄ = {m.velocity:.3f} m/s < v_min = {v_min:g} m/s", value=m.velocity, limit=v_min))
    elif m.velocity > v_max:
        reasons.append(Reason("too_fast", f"v̄ = {m.velocity:.3f} m/s > v_max = {v_max:g} m/s", value=m.velocity, limit=v_max))
    for joint, p in m.power_by_joint_type(layout).items():
        if p > p_max:
            reasons.append(Reason("power", f"over power on {joint}: {p:.1f} W > P_max = {p_max:g} W", joint, p, p_max))
    return reasons


def check_variant(m: VariantMetrics, v_min: float, v_max: float, p_max: float, catalog: Catalog,
                  margin: float, layout: JointLayout | None = None, thermal: bool = True) -> Feasibility:
    """Run every check on one variant's metrics (``layout``: the robot's joint layout; None: the default family's;
    ``thermal``: False leaves out the continuous-duty check, as the paper's pipeline does)."""
    layout = default_layout() if layout is None else layout
    reasons = locomotion_reasons(m, v_min, v_max, p_max, layout)
    points = {j: joint_points(m, j) for j in layout.joint_types}
    rms = rms_by_joint_type(m, layout) if thermal else None
    assignment = assign(points, catalog, margin, rms, layout.joint_types)
    uncovered = [j for j in layout.joint_types if assignment.actuators[j] is None]
    for joint, msg in zip(uncovered, assignment.messages, strict=True):
        speed, tau = assignment.binding.get(joint, (None, None))
        reasons.append(Reason("thermal" if joint in assignment.overheating else "envelope", msg, joint, tau, speed))
    return Feasibility(not reasons, tuple(reasons), assignment)


def check_with_actuators(m: VariantMetrics, actuators: Mapping[str, Any], v_min: float, v_max: float, p_max: float,
                         margin: float, layout: JointLayout | None = None,
                         thermal: bool = True) -> tuple[bool, list[Reason]]:
    """Re-check a refined design against the *assigned* actuators (not the whole catalogue): ``actuators`` maps
    every joint type of the robot's ``layout`` (None: the default family's) to its motor; ``thermal``: False
    leaves out the continuous-duty check (the paper's pipeline)."""

    layout = default_layout() if layout is None else layout
    reasons = locomotion_reasons(m, v_min, v_max, p_max, layout)
    for joint in layout.joint_types:
        pts = joint_points(m, joint)
        act = actuators[joint]
        if len(pts) and not covers(act, pts, margin):
            ratio = coverage_ratio(act, pts)
            reasons.append(Reason("envelope", f"{act.name} no longer covers joint {joint} with {margin:.0%} margin "
                                              f"(demand/available {ratio:.2f})", joint, ratio, 1.0 / (1.0 + margin)))
    for joint, rms in ((rms_by_joint_type(m, layout) if thermal else None) or {}).items():
        act = actuators[joint]
        if not runs_cool(act, rms):
            reasons.append(Reason("thermal", f"{act.name} overheats on joint {joint}: RMS torque {rms:.1f} N·m > "
                                             f"rated {act.rated_torque:.1f} N·m", joint, rms, act.rated_torque))
    return not reasons, reasons


def payload_margin(m: VariantMetrics, actuators: Mapping[str, Any], margin: float) -> float:
    """Extra payload (kg) the assigned actuators could carry before an operating point leaves its envelope.

    Model: joint torques scale with the carried mass at the same gait (quasi-static legs), so the torque headroom
    ``h = min_j min_points τ_max(|q̇|) / ((1 + margin)|τ|)`` over all joint types allows a total mass ``h · m_tot``;
    the margin is ``(h − 1) · m_tot`` (negative when already outside). Documented in ``docs/synthesis.md``.
    """
    h = math.inf
    for joint in actuators:  # every joint type of the robot
        pts = joint_points(m, joint)
        if len(pts):
            h = min(h, torque_headroom(actuators[joint], pts) / (1.0 + margin))
    if not math.isfinite(h):
        return 0.0
    return float((h - 1.0) * m.total_mass)


def summarise(verdicts: list[Feasibility]) -> str:
    """One line: "0/32 variants feasible: 21 too slow, 9 over power on <joint type>, 2 no motor covers <joint type> ..." """
    n_ok = sum(v.feasible for v in verdicts)
    counts: Counter[str] = Counter()
    envelope_examples: dict[str, str] = {}
    for v in verdicts:
        for r in v.reasons:
            if r.check == "power":
                counts[f"over power on {r.joint}"] += 1
            elif r.check == "thermal":
                counts[f"overheats {r.joint}"] += 1
            elif r.check == "envelope":
                key = f"no motor covers {r.joint}"
                counts[key] += 1
                if r.value is not None and key not in envelope_examples:
                    envelope_examples[key] = f"{key} demand {r.value:.1f} N·m at {r.limit:.1f} rad/s"
            else:
                counts[{"fell": "fell", "too_slow": "too slow", "too_fast": "too fast"}.get(r.check, r.message)] += 1
    parts = [f"{c} {envelope_examples.get(k, k)}" for k, c in counts.most_common()]
    head = f"{n_ok}/{len(verdicts)} variants feasible"
    return head + (": " + ", ".join(parts) if parts else "")
