"""Typed contracts of every plugin kind: what the core calls of a registered plugin.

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

The checks a registered plugin must pass are in :mod:`glamdring_core.verify.plugin_contracts`;
``tests/test_contracts.py`` runs the check of each kind over every registered plugin of that kind, so a new plugin
gets the whole suite for free.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, TypedDict, TypeVar, runtime_checkable

import numpy as np

if TYPE_CHECKING:  # the contracts name the layers' own types; the layers import this one
    from glamdring_core.env.controller import Controller
    from glamdring_core.sim.backend import Backend, SimConfig

T = TypeVar("T")
R = TypeVar("R")


# ---------------------------------------------------------------------------------------------------------
# simulator
# ---------------------------------------------------------------------------------------------------------


class SimulatorFactory(Protocol):
    """``factory(robots, sim_config, seed)``: one env per :class:`~glamdring_core.robot.description.RobotDescription`
    (different link lengths allowed), returning a :class:`~glamdring_core.sim.backend.Backend` (batched
    ``reset``/``step``/``set_gains``/``close`` over numpy arrays, ``state`` a ``BatchState``)."""

    def __call__(self, robots: Sequence[Any], sim_config: SimConfig, seed: int) -> Backend: ...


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


# ---------------------------------------------------------------------------------------------------------
# sampler
# ---------------------------------------------------------------------------------------------------------


class Sampler(Protocol):
    """``sampler(bounds, k, seed, rules)``: ``k`` admissible link-length pairs ``(l_upper, l_lower)`` in m inside
    ``bounds`` (a :class:`~glamdring_core.robot.design.LinkBounds`), deterministic for a seed. Items are
    :class:`~glamdring_core.robot.design.Morphology` or plain pairs. ``rules`` is the robot family's
    (``family.rules``): ``rules.mask(l_upper, l_lower)`` is the elementwise admissibility of link lengths."""

    def __call__(self, bounds: Any, k: int, seed: int, rules: Any) -> Sequence[Any]: ...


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


# ---------------------------------------------------------------------------------------------------------
# catalogue
# ---------------------------------------------------------------------------------------------------------

#: A catalogue plugin registers a TOML file (path or ``importlib.resources`` traversable) or a ready ``Catalog``.
CatalogSource = Path | Traversable | Any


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


