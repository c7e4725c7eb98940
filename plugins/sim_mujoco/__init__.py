"""glamdring plugin ``sim_mujoco``: the MuJoCo batched backend (registered as simulator ``"mujoco"``).

Each env has its own ``MjModel`` (shared between envs with the same :class:`RobotDescription` object) compiled from
the robot description's ``to_mjcf``, and the PD law + envelope clipping run in numpy over all envs at every
physics substep (see :class:`glamdring_core.sim.backend.BatchBackend`). Two stepping routes:

* ``"rollout"``: one ``mujoco.rollout`` call per substep steps the whole batch from a batched state array
  (``nstep=1``); the state and sensor outputs are batched arrays, so reading q/q̇/contacts needs no per-env Python.
* ``"loop"`` (default): one ``MjData`` per env and a Python ``mj_step`` loop, reading ``qpos``/``qvel`` views env by env.

``docs/performance.md`` records the measured speeds of both routes and why ``loop`` is the default (equal at 32–64 envs, faster below).
"""

from __future__ import annotations

from glamdring_core.extend.hookspecs import hookimpl
from glamdring_sim_mujoco.backend import make_backend as _make


def make_backend(robots, sim_config=None, seed: int = 0):
    """Simulator factory registered as ``"mujoco"``: ``factory(robots, sim_config, seed)``.

    The engine is imported here, not at plugin load, so listing plugins or validating a spec stays fast.
    """

    return _make(robots, sim_config, seed)


@hookimpl
def glamdring_register_simulators(register) -> None:
    """Register the ``mujoco`` backend."""
    register("mujoco", make_backend)
