"""Hook specifications: the contract between glamdring's core and its plugins.

Every concrete capability (simulator backends, controller families, painters, robot families, morphology samplers,
design objectives, actuator catalogues, executors) is contributed by a plugin through one of these ``register(...)`` callback hooks.
Built-in plugins use the very same ``glamdring`` entry-point group as third-party packages.

A plugin module implements any subset of the hooks with :data:`hookimpl`::

    from glamdring_core.extend.hookspecs import hookimpl

    @hookimpl
    def glamdring_register_catalogs(register):
        register("acme", files(__package__) / "acme.toml")
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pluggy

PROJECT = "glamdring"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)

Register = Callable[[str, Any], None]
"""``register(name, obj)``: the callback every hook receives; ``obj`` must satisfy its kind's protocol in
:mod:`glamdring_core.extend.contracts` (checked over every registered plugin by ``tests/test_contracts.py``)."""

# ---------------------------------------------------------------------------------------------------------
# Physics and control
# ---------------------------------------------------------------------------------------------------------


@hookspec
def glamdring_register_simulators(register: Register) -> None:
    """Register simulator backends.

    :param register: call ``register(name, factory)`` once per backend (:class:`glamdring_core.extend.contracts.
        SimulatorFactory`). ``factory(robots, sim_config, seed)``
        takes a list of :class:`glamdring_core.robot.description.RobotDescription` (one per env, different link
        lengths allowed), a :class:`glamdring_core.sim.backend.SimConfig` and an integer seed, and returns an object
        implementing :class:`glamdring_core.sim.backend.Backend` (batched reset/step over numpy arrays).

    The return value of the hook is ignored; names must be unique across plugins.
    """


@hookspec
def glamdring_register_controllers(register: Register) -> None:
    """Register controller families.

    :param register: call ``register(name, factory)`` once per family (:class:`glamdring_core.extend.contracts.
        ControllerFactory`). ``factory(n_envs, stance, joint_low, joint_high, **options)`` (stance and limits as
        (n, joints per leg) arrays, one column per joint type in the layout's leg order, in rad; ``options`` may
        carry ``action_mode``) returns an object implementing :class:`glamdring_core.env.controller.Controller`:
        ``n_envs``, ``dt``, ``action_dim``, ``action_low``/``action_high``, ``obs_dim``, ``reset(mask, rng)``,
        ``step(action) -> joint targets (n, 12)``, ``observation()`` of its own state, ``params()`` and
        ``leg_phases() -> (n, 4)`` rad; optionally ``set_initial_gait(stroke, heights, omega)``.

    The return value of the hook is ignored; names must be unique across plugins.
    """


@hookspec
def glamdring_register_painters(register: Register) -> None:
    """Register software painters (``glamdring render`` without a headless OpenGL, ``rgb_array`` rendering).

    :param register: call ``register(name, factory)`` once per painter (:class:`glamdring_core.extend.contracts.
        PainterFactory`). ``factory(urdf, width, height)`` loads the robot of a URDF file and returns an object with
        ``draw(qpos) -> (height, width, 3) uint8`` (``qpos``: free joint x y z, quaternion w x y z, then the 12
        joints) and ``close()``.

    The return value of the hook is ignored; names must be unique across plugins.
    """


# ---------------------------------------------------------------------------------------------------------
# Design space and selection
# ---------------------------------------------------------------------------------------------------------


@hookspec
def glamdring_register_robots(register: Register) -> None:
    """Register robot families.

    :param register: call ``register(name, family)`` once per family (:class:`glamdring_core.robot.family.
        RobotFamily`): its design variables and their admissible box, admissibility, stance pose, PD tuning and the
        robot description one design builds (what every simulator backend takes). A spec picks one with
        ``[robot] family``; the built-in ``quadruped`` is the paper's box-trunk quadruped.

    The return value of the hook is ignored; names must be unique across plugins.
    """


@hookspec
def glamdring_register_samplers(register: Register) -> None:
    """Register morphology samplers.

    :param register: call ``register(name, sampler)`` once per sampler (:class:`glamdring_core.extend.contracts.Sampler`).
        ``sampler(bounds, k, seed, rules)``
        takes :class:`glamdring_core.robot.design.LinkBounds`, the number of variants ``k``, an integer seed and
        the geometric admissibility rules, and returns a list of ``k`` link-length pairs ``(l_upper, l_lower)`` in m.

    The return value of the hook is ignored; names must be unique across plugins.
    """


@hookspec
def glamdring_register_objectives(register: Register) -> None:
    """Register design objectives.

    :param register: call ``register(name, objective)`` once per objective (:class:`glamdring_core.extend.contracts.
        Objective`). ``objective`` has a ``name``, a ``direction`` (``"max"`` or ``"min"``) and
        ``score(metrics) -> float | None`` over :class:`glamdring_core.extend.contracts.ObjectiveMetrics` (``None`` when
        the objective is undefined for that variant). The core ranks (:func:`glamdring_core.judge.ranking.rank`).

    The return value of the hook is ignored; names must be unique across plugins.
    """


@hookspec
def glamdring_register_catalogs(register: Register) -> None:
    """Register actuator catalogues.

    :param register: call ``register(name, source)`` once per catalogue. ``source`` is a path (or an
        ``importlib.resources`` traversable) to a catalogue TOML file, or a ready
        :class:`glamdring_core.actuators.Catalog`.

    The return value of the hook is ignored; names must be unique across plugins.
    """


# ---------------------------------------------------------------------------------------------------------
# Execution
# ---------------------------------------------------------------------------------------------------------


@hookspec
def glamdring_register_executors(register: Register) -> None:
    """Register executors that run independent group trainings.

    :param register: call ``register(name, factory)`` once per executor (:class:`glamdring_core.extend.contracts.
        ExecutorFactory`). ``factory(workers)`` returns an object with ``map(fn, items)`` that runs ``fn(item)``
        for every item (possibly in parallel, in other processes: ``fn`` and items are picklable) and returns the
        results in item order.

    The return value of the hook is ignored; names must be unique across plugins.
    """
