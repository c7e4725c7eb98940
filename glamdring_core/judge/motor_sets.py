"""Motors chosen by the objective: every catalogue motor set priced on one evaluated gait.

A design's evaluation logs, per actuator, the time averages of τ², max(τ·q̇, 0) and τ·q̇ while upright
(:attr:`VariantMetrics.joint_stats`) and, per joint type, the operating points (|q̇|, max|τ|). From these the same gait
is priced on any motor set A' (one catalogue motor per joint type) without simulating it again:

* **Mass.** The robot's mass changes by 4·Σ_j (m'_j − m_j); the joint torques are taken to scale with the total
  mass at the same gait (quasi-static legs, the rule :func:`glamdring_core.judge.feasibility.payload_margin` uses):
  τ' = k·τ with k = m'_tot/m_tot, joint speeds unchanged.
* **Power.** Each actuator's electrical power is :meth:`Actuator.electrical_power` averaged over the gait:
  P' = k·⟨max(τq̇, 0)⟩/η' + k²·⟨τ²⟩·R'/(η'·Kt'_joint)² (⟨τq̇⟩ in place of the positive part for a ``regen`` motor),
  multiplied by the ratio of the simulated to the same formula's power for the motors the gait was evaluated with,
  which carries the substep-rate detail the control-rate averages miss (exactly 1 × the simulated power for the
  evaluated set).
* **Checks.** The spec's checks on the priced gait: velocity band and upright (unchanged), every joint type's
  highest actuator power ≤ P_max, every operating point (|q̇|, k·|τ|) inside the motor's envelope with the margin,
  every actuator's RMS torque k·√⟨τ²⟩, with the margin, at most the motor's rated torque (it runs cool,
  :func:`glamdring_core.actuators.assignment.runs_cool`),
  and the motor cost (USD, 12 motors) ≤ ``task.max_cost_usd`` when the spec sets one.

A set other than the evaluated one is an **estimate** (:attr:`MotorSetEstimate.estimated`): its masses move the gait
itself, and PD gains are re-tuned when it is built. Synthesis therefore rebuilds the chosen sets and evaluates them
again before it trusts them (docs/synthesis.md § design search reports the estimate's error).

The set an objective chooses is the one with the best score; equal scores go to the lower cost, then the lower mass
(for ``speed``, whose score the motors do not move, that is the paper's cheapest-covering rule).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from typing import Any

import attrs
import numpy as np

from glamdring_core.actuators.assignment import as_points, assign
from glamdring_core.actuators.model import Actuator, Catalog
from glamdring_core.base.layout import JointLayout
from glamdring_core.base.pareto import pareto_mask
from glamdring_core.evaluation.rollouts import VariantMetrics
from glamdring_core.extend import registry as plugins
from glamdring_core.judge.feasibility import rms_by_joint_type
from glamdring_core.robot.design import G
from glamdring_core.robot.family import default_layout

ASSIGNMENTS = ("objective", "cheapest")
"""``[search] assignment`` values: ``objective`` (ours: the set that scores best) or ``cheapest`` (the paper's rule:
the cheapest motor that covers each joint type, judged one joint at a time)."""


@attrs.frozen
class MotorSetEstimate:
    """One motor set priced on one evaluated gait (SI units; ``cost_usd`` for all 12 motors)."""

    actuators: dict[str, str]
    """Joint type → catalogue motor name."""
    velocity: float
    cot: float | None
    cot_mechanical: float | None
    max_actuator_power: float
    power_by_joint_type: dict[str, float]
    payload_margin: float
    total_mass: float
    cost_usd: float
    feasible: bool
    reasons: tuple[str, ...]
    estimated: bool
    """False only for the set the gait was evaluated with (its numbers are the simulation's)."""

    def objective_metrics(self, upright: bool, in_band: bool) -> dict[str, Any]:
        """The :class:`~glamdring_core.extend.contracts.ObjectiveMetrics` an objective scores for this set."""
        return {"velocity": self.velocity, "cot": self.cot, "upright": upright, "in_band": in_band,
                "payload_margin": self.payload_margin, "max_actuator_power": self.max_actuator_power,
                "motor_cost": self.cost_usd, "total_mass": self.total_mass}

    def to_dict(self) -> dict[str, Any]:
        return {**attrs.asdict(self), "reasons": list(self.reasons)}


@attrs.frozen
class Limits:
    """The spec's checks a priced motor set must pass: velocity band (m/s), P_max (W), envelope margin, and an
    optional motor budget (USD, all 12 motors)."""

    v_min: float
    v_max: float
    p_max: float
    margin: float
    max_cost_usd: float | None = None


def _ratios(act: Actuator, points: np.ndarray) -> tuple[float, float, float]:
    """(worst torque demand/available, worst speed/no-load, min available/demand) over the loaded points."""
    if len(points) == 0:
        return 0.0, 0.0, np.inf
    speed, tau = points[:, 0], points[:, 1]
    avail = np.asarray(act.max_torque(speed), dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        tr = np.where(tau > 0, np.where(avail > 0, tau / avail, np.inf), 0.0)
        head = np.where(tau > 0, avail / tau, np.inf)
    return float(tr.max()), float((speed / act.no_load_speed_model).max()), float(head.min())


def _power_coefficients(act: Actuator, stats: Mapping[str, np.ndarray], cols: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) per actuator of ``cols``: P(k) = k·A + k²·B for this motor."""
    mech = stats["mech"][cols] if act.regen else stats["mech_pos"][cols]
    a = mech / act.efficiency
    b = stats["tau_sq"][cols] * act.terminal_resistance / (act.efficiency * act.kt_joint) ** 2
    return a, b


def price_motor_sets(m: VariantMetrics, built: Mapping[str, Actuator], catalog: Catalog, limits: Limits,
                     feasible_only: bool = True, layout: JointLayout | None = None) -> list[MotorSetEstimate]:
    """Every motor set of ``catalog`` priced on the gait ``m`` evaluated with the motors ``built`` (see the module
    docstring), vectorised over the sets; only those passing every check unless ``feasible_only`` is False. Empty
    when the gait has no :attr:`~VariantMetrics.joint_stats` (an evaluation logged before them). ``layout``: the
    robot's joint layout, one motor per joint type on every leg (None: the default family's)."""
    if m.joint_stats is None:
        return []
    layout = default_layout() if layout is None else layout
    joint_types = layout.joint_types
    stats = {k: np.asarray(v, dtype=float) for k, v in m.joint_stats.items()}
    acts = list(catalog)
    n_legs, n_act = layout.n_legs, len(acts)
    cols = {j: layout.columns(j) for j in joint_types}
    sim_power = np.asarray(m.actuator_power, dtype=float)
    combos = np.array(list(itertools.product(range(n_act), repeat=len(joint_types))), dtype=int)  # (C, 3)
    motor_mass = np.array([a.mass for a in acts])
    motor_cost = np.array([a.cost for a in acts])
    built_mass = n_legs * sum(built[j].mass for j in joint_types)
    mass = m.total_mass - built_mass + n_legs * motor_mass[combos].sum(axis=1)  # (C,)
    k = mass / m.total_mass
    cost = n_legs * motor_cost[combos].sum(axis=1)
    power = np.zeros((len(combos), layout.n_joints))
    covered = np.ones((len(combos), len(joint_types)), dtype=bool)
    cool = np.ones((len(combos), len(joint_types)), dtype=bool)
    headroom = np.full(len(combos), np.inf)
    points = {j: as_points(m.operating_points.get(j, [])) for j in joint_types}
    rated = np.array([a.rated_torque for a in acts])
    rms = rms_by_joint_type(m, layout) or {}
    for t, j in enumerate(joint_types):
        a0, b0 = _power_coefficients(built[j], stats, cols[j])
        model = a0 + b0
        correction = np.where(model > 1e-9, sim_power[cols[j]] / np.maximum(model, 1e-12), 1.0)  # (4,)
        coef = np.array([np.stack(_power_coefficients(a, stats, cols[j])) for a in acts])  # (M, 2, 4)
        ratio = np.array([_ratios(a, points[j]) for a in acts])  # (M, 3)
        c = combos[:, t]
        power[:, cols[j]] = correction * (k[:, None] * coef[c, 0] + (k * k)[:, None] * coef[c, 1])
        covered[:, t] = np.maximum(k * ratio[c, 0], ratio[c, 1]) * (1.0 + limits.margin) <= 1.0
        cool[:, t] = k * rms[j] * (1.0 + limits.margin) <= rated[c]  # the choice keeps the margin (runs_cool)
        headroom = np.minimum(headroom, ratio[c, 2] / k / (1.0 + limits.margin))
    by_type = np.stack([power[:, cols[j]].max(axis=1) for j in joint_types], axis=1)  # (C, 3)
    in_band = limits.v_min <= m.velocity <= limits.v_max
    ok: np.ndarray = np.all(covered, axis=1) & np.all(cool, axis=1) & np.all(by_type <= limits.p_max, axis=1) & bool(m.upright and in_band)
    if limits.max_cost_usd is not None:
        ok &= cost <= limits.max_cost_usd
    v = m.velocity
    out: list[MotorSetEstimate] = []
    for i in (np.nonzero(ok)[0] if feasible_only else range(len(combos))):
        chosen = {j: acts[combos[i, t]] for t, j in enumerate(joint_types)}
        reasons: list[str] = []
        if not ok[i]:
            if not m.upright:
                reasons.append("fell")
            if not in_band:
                reasons.append(f"v̄ = {v:.3f} m/s outside [{limits.v_min:g}, {limits.v_max:g}] m/s")
            for t, j in enumerate(joint_types):
                if not covered[i, t]:
                    reasons.append(f"{chosen[j].name} does not cover {j} with {limits.margin:.0%} margin")
                if not cool[i, t]:
                    reasons.append(f"{chosen[j].name} overheats on {j} (RMS torque above its rating)")
                if by_type[i, t] > limits.p_max:
                    reasons.append(f"over power on {j}: {by_type[i, t]:.1f} W > P_max = {limits.p_max:g} W")
            if limits.max_cost_usd is not None and cost[i] > limits.max_cost_usd:
                reasons.append(f"motor cost {cost[i]:.0f} USD > max_cost_usd = {limits.max_cost_usd:g} USD")
        total = float(power[i].sum())
        out.append(MotorSetEstimate(
            actuators={j: a.name for j, a in chosen.items()}, velocity=v,
            cot=float(total / (mass[i] * G * v)) if v > 1e-6 else None,
            cot_mechanical=m.cot_mechanical, max_actuator_power=float(power[i].max()),
            power_by_joint_type={j: float(by_type[i, t]) for t, j in enumerate(joint_types)},
            payload_margin=float((headroom[i] - 1.0) * mass[i]) if np.isfinite(headroom[i]) else 0.0,
            total_mass=float(mass[i]), cost_usd=float(cost[i]), feasible=bool(ok[i]), reasons=tuple(reasons),
            estimated=any(chosen[j].name != built[j].name for j in joint_types)))
    return out


def best_motor_set(objective_name: str, estimates: Sequence[MotorSetEstimate], upright: bool = True,
                   in_band: bool = True) -> tuple[MotorSetEstimate, float] | None:
    """The feasible set the objective scores best (ties: lower cost, then lower mass) and its score; None when no
    set is feasible or the objective is undefined on all of them."""

    obj = plugins.registry("objective").get(objective_name)
    sign = -1.0 if obj.direction == "max" else 1.0
    best: tuple[tuple[float, float, float], MotorSetEstimate, float] | None = None
    for e in estimates:
        if not e.feasible:
            continue
        s = obj.score(e.objective_metrics(upright, in_band))
        if s is None:
            continue
        key = (sign * s, e.cost_usd, e.total_mass)
        if best is None or key < best[0]:
            best = (key, e, s)
    return None if best is None else (best[1], best[2])


def non_dominated(estimates: Sequence[MotorSetEstimate]) -> list[MotorSetEstimate]:
    """The sets no other set beats on every one of CoT (lower), cost (lower) and payload margin (higher)."""

    if not estimates:
        return []
    vals = np.array([[np.inf if e.cot is None else e.cot, e.cost_usd, -e.payload_margin] for e in estimates])
    return [e for e, keep in zip(estimates, pareto_mask(vals), strict=True) if keep]


def cheapest_covering(m: VariantMetrics, catalog: Catalog, margin: float,
                      layout: JointLayout | None = None) -> dict[str, str] | None:
    """The paper's rule: per joint type the cheapest motor covering its points (None when one is uncovered)."""

    layout = default_layout() if layout is None else layout
    a = assign({j: as_points(m.operating_points.get(j, [])) for j in layout.joint_types}, catalog, margin,
               rms_by_joint_type(m, layout), layout.joint_types)
    return a.names() if a.ok else None
