"""The controller-family contract: what a controller plugin must provide to the environment and the trainer.

A controller family (registered with ``glamdring_register_controllers``) turns a policy's bounded action into
joint-position targets for a batch of ``n`` robots. It keeps its own internal state (for a CPG: the oscillator
states and the current, learned parameters) and exposes that state as an observation for the policy.

Joint targets are in rad, shape ``(n, n_joints)``, leg-major in the order of the robot's
:class:`~glamdring_core.base.layout.JointLayout`; for the paper's box quadruped
``[FL_hr, FL_hp, FL_k, FR_hr, FR_hp, FR_k, RL_hr, RL_hp, RL_k, RR_hr, RR_hp, RR_k]``.

The built-in family is the paper's Hopf CPG (``"hopf"``, package ``glamdring_controller_hopf``, see
``docs/cpg.md``). :func:`check_controller` is the contract check that every registered family must pass.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Controller(Protocol):
    """A batched controller family (one instance drives ``n_envs`` robots).

    :ivar n_envs: number of robots driven by this instance.
    :ivar dt: control period in s (one :meth:`step` advances the controller's internal state by ``dt``).
    :ivar action_dim: length of one env's action vector.
    :ivar action_low: lower bound of each action entry, shape ``(action_dim,)``.
    :ivar action_high: upper bound of each action entry, shape ``(action_dim,)``.
    :ivar obs_dim: length of one env's :meth:`observation` vector.
    """

    n_envs: int
    dt: float
    action_dim: int
    action_low: np.ndarray
    action_high: np.ndarray
    obs_dim: int

    def reset(self, mask: np.ndarray | None = None, rng: np.random.Generator | None = None) -> None:
        """Return the envs selected by ``mask`` (bool, shape ``(n_envs,)``; ``None`` = all) to their initial
        parameters and state. ``rng`` (if given) draws the small random perturbation of the initial state;
        without it the reset is deterministic."""
        ...

    def step(self, action: np.ndarray) -> np.ndarray:
        """Apply one action per env (shape ``(n_envs, action_dim)``, entries within the action bounds; values
        outside are clipped), advance the internal state by ``dt`` and return the joint targets (rad),
        shape ``(n_envs, n_joints)`` in joint-layout order (quadruped: FL, FR, RL, RR × [hr, hp, k])."""
        ...

    def observation(self) -> np.ndarray:
        """The controller's own state as the policy sees it: float32, shape ``(n_envs, obs_dim)``."""
        ...

    def params(self) -> dict[str, np.ndarray]:
        """The current parameter arrays (copies), each with leading dimension ``n_envs``. Evaluation reports
        their time average as the design's controller parameters (``result.json["design"]["cpg"]``)."""
        ...

    def leg_phases(self) -> np.ndarray:
        """Each leg's position in its cycle (rad), shape ``(n_envs, n_legs)`` in leg order (FL, FR, RL, RR): evaluation's
        time-averaged phase differences classify the gait (:mod:`glamdring_core.env.gaits`)."""
        ...


#: Optional controller capability (not part of :class:`Controller`): ``set_initial_gait(stroke, heights, omega)``
#: with the foot stroke in m, each env's stance height (n,) in m and an initial frequency in rad/s (or None); the env
#: calls it once after construction so every body starts with the same foot excursion (``EnvConfig.init_stroke``).
INITIAL_GAIT_HOOK = "set_initial_gait"

#: Optional controller attribute (not part of :class:`Controller`): the names of the :meth:`Controller.params` entries
#: that are angles wrapping at ±π (rad), e.g. the Hopf family's phase offsets ``phi``. Evaluation reports their
#: circular time mean (the angle of the mean unit vector), since the arithmetic mean of +3 and −3 rad is 0, not π.
ANGULAR_PARAMS = "angular_params"


@runtime_checkable
class ReferencePath(Protocol):
    """Optional capability of a controller or a simulator backend that has a JIT-compiled fast path next to its numpy
    reference path (both compute the same numbers): :meth:`use_reference_path` switches to the reference path. The
    env calls it on its controller and its backend when built with ``fused=False``, so one switch selects the
    reference numerics everywhere (``tests/test_fused.py`` compares the two)."""

    def use_reference_path(self) -> None:
        """From now on, step (and observe) through the numpy reference path."""
        ...


@runtime_checkable
class OpenLoopTrace(Protocol):
    """Optional capability of a controller *factory* (what ``glamdring_register_controllers`` registers): its
    oscillators alone at fixed parameters and a canonical gait, for ``glamdring cpg trace``."""

    def default_stance(self, l_upper: float, l_lower: float) -> np.ndarray:
        """The stance offsets (rad) of a leg with these link lengths (m), one per joint type in leg order."""
        ...

    def open_loop_targets(self, seconds: float, omega: float, mu: float, gait: str, *, stance: np.ndarray,
                          rng: np.random.Generator | None) -> Any:
        """The trace of ``seconds`` s at frequency ``omega`` (rad/s), squared amplitude ``mu`` and ``gait``: an
        object with ``t``, ``dt``, the oscillator states and the joint targets (the Hopf family's ``CPGTrace``)."""
        ...


