"""glamdring plugin ``sim_pybullet``: the PyBullet batched backend (registered as simulator ``"pybullet"``).

One DIRECT-mode client per batch; every env's robot is loaded from the robot description's ``to_urdf`` (with
``URDF_USE_INERTIA_FROM_FILE``, so the masses and inertias are exactly the description's) into the same world,
spaced :data:`ENV_SPACING` apart along y on one shared ground plane. Collision filter groups let every robot touch
only the plane (never another robot), so envs are independent. The default velocity motors are disabled
(``VELOCITY_CONTROL`` with zero force) and the PD law of :class:`glamdring_core.sim.backend.BatchBackend` is applied with
``TORQUE_CONTROL`` at every physics substep; one ``stepSimulation`` advances the whole batch. Every difference to
the MuJoCo backend is listed in ``docs/simulators.md``.
"""

from __future__ import annotations

from glamdring_core.extend.hookspecs import hookimpl


def make_backend(robots, sim_config=None, seed: int = 0):
    """Simulator factory registered as ``"pybullet"``: ``factory(robots, sim_config, seed)``.

    The engine is imported here, not at plugin load, so listing plugins or validating a spec stays fast.
    """
    from glamdring_sim_pybullet.backend import make_backend as _make  # deferred: pybullet (this engine)

    return _make(robots, sim_config, seed)


def make_painter(urdf, width: int, height: int):
    """Painter factory registered as ``"pybullet"``: ``factory(urdf, width, height)`` (the engine is imported on use)."""
    from glamdring_sim_pybullet.painter import PyBulletPainter  # deferred: pybullet (this engine)

    return PyBulletPainter(urdf, width, height)


@hookimpl
def glamdring_register_simulators(register) -> None:
    """Register the ``pybullet`` backend."""
    register("pybullet", make_backend)


@hookimpl
def glamdring_register_painters(register) -> None:
    """Register the ``pybullet`` software painter (:mod:`glamdring_sim_pybullet.painter`)."""
    register("pybullet", make_painter)
