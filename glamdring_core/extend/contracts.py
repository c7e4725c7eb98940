"""Typed contracts of every plugin kind, and the checks a registered plugin must pass.

Each ``glamdring_register_<kind>s`` hook (:mod:`glamdring_core.extend.hookspecs`) registers ``(name, object)``; the object
must satisfy the protocol below, which lists exactly what the core calls:

============  ==========================================  ============================================
kind          registered object                           called by
============  ==========================================  ============================================
simulator     :class:`SimulatorFactory` → ``Backend``      env, evaluation, crosscheck
controller    :class:`ControllerFactory` → ``Controller``  env, evaluation (gait phases), deploy docs
painter       :class:`PainterFactory` → :class:`Painter`    render (software fallback), gym_env rgb_array
robot         :class:`~glamdring_core.robot.family.RobotFamily`  synthesis (bounds, variants, PD, robot builds)
sampler       :class:`Sampler`                             synthesis (stage_variants)
objective     :class:`Objective`                           ranking (:func:`glamdring_core.judge.ranking.rank`)
catalog       :data:`CatalogSource`                        actuators.load_catalog
executor      :class:`ExecutorFactory` → :class:`Executor`  synthesis, experiments (group trainings)
============  ==========================================  ============================================

``tests/test_contracts.py`` runs the ``check_*`` function of each kind over every registered plugin of that kind,
so a new plugin gets the whole suite for free. A check raises ``AssertionError`` naming the violated clause.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any, Protocol, TypedDict, TypeVar, runtime_checkable

import numpy as np

from glamdring_core.env.controller import Controller, check_controller
from glamdring_core.robot.family import RobotFamily as RobotFamily
from glamdring_core.robot.family import check_robot_family as check_robot_family
from glamdring_core.sim.backend import Backend, SimConfig, robots_layout

T = TypeVar("T")
R = TypeVar("R")


# ---------------------------------------------------------------------------------------------------------
# simulator
# ---------------------------------------------------------------------------------------------------------


class SimulatorFactory(Protocol):
    """``factory(robots, sim_config, seed)``: one env per :class:`~glamdring_robot_quadruped.writers.RobotDescription`
    (different link lengths allowed), returning a :class:`~glamdring_core.sim.backend.Backend` (batched
    ``reset``/``step``/``set_gains``/``close`` over numpy arrays, ``state`` a ``BatchState``)."""

    def __call__(self, robots: Sequence[Any], sim_config: SimConfig, seed: int) -> Backend: ...


def check_simulator(factory: SimulatorFactory, robots: Sequence[Any], seconds: float = 0.5) -> None:
    """Build a batch, reset, hold the stance for ``seconds`` and check shapes, dtypes and finiteness (joint arrays
    ``(n, n_joints)`` and foot contacts ``(n, n_legs)`` of the robots' joint layout)."""
    layout = robots_layout(robots)
    sim = factory(list(robots), SimConfig(), 0)
    try:
        n, nj = len(robots), layout.n_joints
        for attr in ("n_envs", "state", "reset", "step", "set_gains", "close"):
            assert hasattr(sim, attr), f"backend lacks {attr!r}"
        assert sim.n_envs == n, f"n_envs {sim.n_envs} ≠ {n} robots"
        st = sim.reset()
        target = np.stack([np.asarray(r.q_stance(), dtype=np.float64) for r in robots])
        for _ in range(max(1, int(seconds / sim.sim_config.control_dt))):
            st = sim.step(target)
        shapes: list[tuple[str, tuple[int, ...]]] = [
            ("q", (n, nj)), ("qd", (n, nj)), ("tau", (n, nj)), ("power", (n, nj)),
            ("base_pos", (n, 3)), ("base_lin_vel", (n, 3)), ("projected_gravity", (n, 3))]
        for name, shape in shapes:
            a = np.asarray(getattr(st, name))
            assert a.shape == shape, f"state.{name} has shape {a.shape}, expected {shape}"
            assert np.all(np.isfinite(a)), f"state.{name} is not finite after holding the stance"
        flags: list[tuple[str, tuple[int, ...]]] = [("foot_contact", (n, layout.n_legs)), ("fallen", (n,))]
        for name, shape in flags:
            a = np.asarray(getattr(st, name))
            assert a.shape == shape and a.dtype == bool, f"state.{name}: expected bool {shape}"
    finally:
        sim.close()


# ---------------------------------------------------------------------------------------------------------
# controller
# ---------------------------------------------------------------------------------------------------------


class ControllerFactory(Protocol):
    """``factory(n_envs, stance, joint_low, joint_high, **options)``: stance and joint limits as
    ``(n, joints per leg)`` arrays, one column per joint type in the layout's leg order, in rad; ``options`` may
    carry ``action_mode`` and ``initial_phases`` (the start pattern of a CPG's phase offsets: one relative phase per
    leg, cycles behind the first; only passed when a spec sets ``[controller] init_gait``, so a family without phase
    offsets may refuse it). Returns a :class:`~glamdring_core.env.controller.Controller`."""

    def __call__(self, n_envs: int, stance: np.ndarray, joint_low: np.ndarray, joint_high: np.ndarray,
                 **options: Any) -> Controller: ...


def check_controller_factory(factory: ControllerFactory, n: int = 3) -> None:
    """Build a controller for ``n`` envs around a mid-range stance and run :func:`check_controller` on it."""
    stance = np.tile([0.0, 0.8, -1.5], (n, 1))
    low, high = np.tile([-0.8, -1.5, -2.7], (n, 1)), np.tile([0.8, 3.4, -0.8], (n, 1))
    ctrl = factory(n, stance, low, high)
    check_controller(ctrl)


# ---------------------------------------------------------------------------------------------------------
# sampler
# ---------------------------------------------------------------------------------------------------------


class Sampler(Protocol):
    """``sampler(bounds, k, seed, rules)``: ``k`` admissible link-length pairs ``(l_upper, l_lower)`` in m inside
    ``bounds`` (a :class:`~glamdring_robot_quadruped.morphology.LinkBounds`), deterministic for a seed. Items are
    :class:`~glamdring_robot_quadruped.morphology.Morphology` or plain pairs."""

    def __call__(self, bounds: Any, k: int, seed: int, rules: Any) -> Sequence[Any]: ...


def check_sampler(sampler: Sampler, k: int = 8) -> None:
    """Sample ``k`` bodies from the default box twice: inside the box, admissible, deterministic per seed."""
    from glamdring_core.actuators.catalog import load_catalog
    from glamdring_robot_quadruped.morphology import DEFAULT_RULES, Body, admissible_mask, compute_link_bounds

    bounds = compute_link_bounds(Body(), load_catalog("default"), 0.0)
    first = [tuple(map(float, p)) for p in sampler(bounds, k, 0, DEFAULT_RULES)]
    again = [tuple(map(float, p)) for p in sampler(bounds, k, 0, DEFAULT_RULES)]
    assert len(first) == k, f"sampler returned {len(first)} bodies, expected {k}"
    assert first == again, "sampler is not deterministic for a seed"
    pts = np.array(first)
    assert np.all(pts >= bounds.lo - 1e-12) and np.all(pts <= bounds.hi + 1e-12), "a sample lies outside the bounds"
    assert np.all(admissible_mask(pts[:, 0], pts[:, 1], DEFAULT_RULES)), "a sample is not admissible"


# ---------------------------------------------------------------------------------------------------------
# objective
# ---------------------------------------------------------------------------------------------------------


class ObjectiveMetrics(TypedDict):
    """What an objective scores for one feasible variant (:func:`glamdring_core.judge.ranking.objective_metrics`)."""

    velocity: float
    """Mean forward velocity while upright (m/s)."""
    cot: float | None
    """Electrical cost of transport P/(m_tot·g·v̄) (dimensionless; None when v̄ ≈ 0)."""
    upright: bool
    in_band: bool
    """v_min ≤ v̄ ≤ v_max of the spec."""
    payload_margin: float | None
    """Extra payload (kg) the assigned motors could carry (None without a full assignment)."""
    max_actuator_power: float
    """Highest mean electrical power of one actuator (W)."""
    motor_cost: float | None
    """Sum of the assigned motors' unit costs over the 12 joints (USD; None without a full assignment)."""
    total_mass: float
    """Robot mass including motors and payload (kg)."""


@runtime_checkable
class Objective(Protocol):
    """A design objective: ``score(metrics)`` (``None`` where undefined: such a variant is never selected), ranked
    best first in ``direction`` (``"max"`` or ``"min"``) by :func:`glamdring_core.judge.ranking.rank`."""

    @property
    def name(self) -> str: ...

    @property
    def direction(self) -> str: ...

    def score(self, metrics: Mapping[str, Any]) -> float | None: ...


def sample_metrics() -> list[dict[str, Any]]:
    """A few plausible :class:`ObjectiveMetrics` (and one degenerate) for contract checks."""
    base = {"velocity": 0.6, "cot": 1.2, "upright": True, "in_band": True, "payload_margin": 3.0,
            "max_actuator_power": 20.0, "motor_cost": 1200.0, "total_mass": 15.0}
    return [base, {**base, "velocity": 0.9, "cot": 0.8, "motor_cost": 2400.0},
            {**base, "velocity": 0.0, "cot": None, "upright": False, "in_band": False, "payload_margin": None,
             "motor_cost": None}]


def check_objective(objective: Any) -> None:
    """Name, direction and a score that is a finite float or None for plausible and degenerate metrics."""
    assert isinstance(objective, Objective), "objective lacks name, direction or score(metrics)"
    assert isinstance(objective.name, str) and objective.name, "objective.name must be a non-empty string"
    assert objective.direction in ("max", "min"), f"direction {objective.direction!r} must be 'max' or 'min'"
    for m in sample_metrics():
        s = objective.score(m)
        assert s is None or (isinstance(s, float) and math.isfinite(s)), f"score({m}) = {s!r}: not a finite float"


# ---------------------------------------------------------------------------------------------------------
# catalogue
# ---------------------------------------------------------------------------------------------------------

#: A catalogue plugin registers a TOML file (path or ``importlib.resources`` traversable) or a ready ``Catalog``.
CatalogSource = Path | Traversable | Any


def check_catalog(name: str) -> None:
    """The registered catalogue loads, has unique names and positive motor data, and its motors' no-load speeds
    agree with their own electrical model (within 10 %)."""
    from glamdring_core.actuators.catalog import load_catalog, no_load_check

    cat = load_catalog(name)
    names = cat.names()
    assert names and len(names) == len(set(names)), "catalogue names must be unique and non-empty"
    for a in cat:
        for f in ("stall_torque", "mass", "kt", "resistance", "gear_ratio", "voltage"):
            v = float(getattr(a, f))
            assert math.isfinite(v) and v > 0, f"{a.name}: {f} = {v} must be positive and finite"
    assert all(r["ok"] for r in no_load_check(cat)), "a motor's no-load speed contradicts its electrical model"


# ---------------------------------------------------------------------------------------------------------
# painter
# ---------------------------------------------------------------------------------------------------------


@runtime_checkable
class Painter(Protocol):
    """Draws one robot in given poses: ``draw(qpos)`` → (height, width, 3) uint8 frame, ``qpos`` = free joint
    x y z, quaternion w x y z, then the 12 joints; ``close()`` frees the engine."""

    def draw(self, qpos: np.ndarray) -> np.ndarray: ...

    def close(self) -> None: ...


class PainterFactory(Protocol):
    """``factory(urdf, width, height)``: a :class:`Painter` of the robot in the URDF file ``urdf``."""

    def __call__(self, urdf: Path, width: int, height: int) -> Painter: ...


# ---------------------------------------------------------------------------------------------------------
# executor
# ---------------------------------------------------------------------------------------------------------


class Executor(Protocol):
    """Runs independent jobs: ``map(fn, items)`` calls ``fn(item)`` for every item (possibly in parallel, in other
    processes: ``fn`` and the items must be picklable) and returns the results in item order."""

    def map(self, fn: Callable[[T], R], items: Sequence[T]) -> list[R]: ...


class ExecutorFactory(Protocol):
    """``factory(workers)``: an :class:`Executor` using up to ``workers`` parallel workers (None = its default)."""

    def __call__(self, workers: int | None) -> Executor: ...


def _square(x: int) -> int:
    return x * x


def check_executor(factory: ExecutorFactory, workers: int = 2) -> None:
    """``map`` returns every result in item order (with a picklable module-level function)."""
    ex = factory(workers)
    assert hasattr(ex, "map"), "executor lacks map(fn, items)"
    assert list(ex.map(_square, [3, 1, 2])) == [9, 1, 4], "map must return fn(item) in item order"
    assert list(ex.map(_square, [])) == [], "map over no items must return []"
