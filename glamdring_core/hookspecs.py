"""Hook specifications: the contract between glamdring's core and its plugins.

Every concrete capability (simulator backends, controller families, morphology samplers, design objectives,
actuator catalogues, executors) is contributed by a plugin through one of these ``register(...)`` callback hooks.
Built-in plugins use the very same ``glamdring`` entry-point group as third-party packages.

A plugin module implements any subset of the hooks with :data:`hookimpl`::

    from glamdring_core.hookspecs import hookimpl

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

# ---------------------------------------------------------------------------------------------------------
# Physics and control
# ---------------------------------------------------------------------------------------------------------


@hookspec
def glamdring_register_simulators(register: Register) -> None:
    """Register simulator backends.

    :param register: call ``register(name, factory)`` once per backend. ``factory(robots, sim_config, seed)``
        takes a list of :class:`glamdring_core.robot_model.RobotDescription` (one per env, different link
        lengths allowed), a :class:`glamdring_core.backend.SimConfig` and an integer seed, and returns an object
        implementing :class:`glamdring_core.backend.Backend` (batched reset/step over numpy arrays).

    The return value of the hook is ignored; names must be unique across plugins.
    """


@hookspec
def glamdring_register_controllers(register: Register) -> None:
    """Register controller families.

    :param register: call ``register(name, factory)`` once per family. ``factory(n_envs, stance, joint_low,
        joint_high)`` (stance and limits as (n, 3) arrays [hip_roll, hip_pitch, knee] in rad) returns an object
        implementing :class:`glamdring_core.controller.Controller`: ``action_dim``, ``obs_dim``,
        ``reset(mask, rng)``, ``step(action) -> joint targets (n, 12)``, ``observation()`` of its own state and
        ``params()``.

    The return value of the hook is ignored; names must be unique across plugins.
    """


# ---------------------------------------------------------------------------------------------------------
# Design space and selection
# ---------------------------------------------------------------------------------------------------------


@hookspec
def glamdring_register_samplers(register: Register) -> None:
    """Register morphology samplers.

    :param register: call ``register(name, sampler)`` once per sampler. ``sampler(bounds, k, seed, rules)``
        takes :class:`glamdring_core.morphology.LinkBounds`, the number of variants ``k``, an integer seed and
        the geometric admissibility rules, and returns a list of ``k`` link-length pairs ``(l_upper, l_lower)`` in m.

    The return value of the hook is ignored; names must be unique across plugins.
    """


@hookspec
def glamdring_register_objectives(register: Register) -> None:
    """Register design objectives.

    :param register: call ``register(name, objective)`` once per objective. ``objective`` has a ``name``, a
        ``direction`` (``"max"`` or ``"min"``) and ``score(metrics) -> float | None`` computed from a variant's
        evaluation metrics (``None`` when the objective is undefined for that variant).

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

    :param register: call ``register(name, factory)`` once per executor. ``factory(workers)`` returns an object
        with ``map(fn, items, progress)`` that runs ``fn(item)`` for every item (possibly in parallel) and
        returns the results in order.

    The return value of the hook is ignored; names must be unique across plugins.
    """
