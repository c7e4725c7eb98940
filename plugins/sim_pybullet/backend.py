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

import ctypes
import math
import os
import sys
import tempfile
from collections.abc import Sequence

import attrs
import numpy as np


def _import_pybullet_quietly():
    """Import pybullet without its "pybullet build time" banner (C-level output on fds 1/2 would clutter the
    terminal and could corrupt ``--json`` output)."""

    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in saved:
            os.dup2(devnull, fd)
        import pybullet  # deferred: pybullet (this engine)

        ctypes.CDLL(None).fflush(None)  # the banner may sit in C stdio's buffer: flush it into /dev/null
    finally:
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)
    return pybullet


pb = _import_pybullet_quietly()

from glamdring_core.robot.description import RobotDescription  # noqa: E402
from glamdring_core.sim.backend import BatchBackend, SimConfig  # noqa: E402 (after the quiet pybullet import)
from glamdring_core.sim.terrain import X_RANGE, Y_HALF  # noqa: E402

#: Lateral spacing of the envs' spawn points (m). Robots never collide with each other (collision filters), so
#: this only keeps them visually apart and the broadphase sparse.
ENV_SPACING = 3.0
_GROUP_PLANE, _GROUP_ROBOT = 1, 2


def heightfield_args(terrain) -> dict:
    """``createCollisionShape(GEOM_HEIGHTFIELD, ...)`` arguments of a terrain: PyBullet's rows run along x."""
    h = terrain.heights()
    return {"meshScale": [terrain.resolution, terrain.resolution, 1.0], "heightfieldData": h.ravel().tolist(),
            "numHeightfieldRows": h.shape[1], "numHeightfieldColumns": h.shape[0]}


def heightfield_position(terrain, y: float) -> list[float]:
    """Base position of a terrain's heightfield body whose spawn line is at ``y``: PyBullet puts the shape's
    origin at the centre of its bounding box, height included."""
    h = terrain.heights()
    return [(X_RANGE[0] + X_RANGE[1]) / 2, y, (float(h.min()) + float(h.max())) / 2]


class PybulletBackend(BatchBackend):
    """PyBullet implementation of :class:`glamdring_core.sim.backend.Backend` (one DIRECT client per batch)."""

    def __init__(self, robots: Sequence[RobotDescription], sim_config: SimConfig | None = None, seed: int = 0) -> None:
        super().__init__(robots, sim_config, seed)
        cfg = self.sim_config
        self.cid = pb.connect(pb.DIRECT)
        c = self.cid
        pb.setGravity(0.0, 0.0, -cfg.gravity, physicsClientId=c)
        pb.setPhysicsEngineParameter(fixedTimeStep=cfg.physics_dt, numSubSteps=0, physicsClientId=c)
        shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self.plane = pb.createMultiBody(0.0, shape, physicsClientId=c)
        pb.changeDynamics(self.plane, -1, lateralFriction=cfg.friction, restitution=0.0, rollingFriction=0.0,
                          spinningFriction=0.0, physicsClientId=c)
        pb.setCollisionFilterGroupMask(self.plane, -1, _GROUP_PLANE, _GROUP_ROBOT, physicsClientId=c)
        terrain = cfg.terrain if cfg.terrain is not None and not cfg.terrain.is_flat else None
        spacing = ENV_SPACING if terrain is None else 2 * Y_HALF + 1.0  # one terrain copy per env, side by side
        self.grounds = [self.plane] + self._add_terrain(terrain, spacing)
        self._tmp = tempfile.TemporaryDirectory(prefix="glamdring_urdf_")
        paths: dict[int, str] = {}
        self.bodies: list[int] = []
        self.origins = np.zeros((self.n_envs, 3))
        for i, r in enumerate(self.robots):
            if id(r) not in paths:
                path = os.path.join(self._tmp.name, f"robot_{len(paths)}.urdf")
                with open(path, "w") as fh:
                    fh.write(r.to_urdf())
                paths[id(r)] = path
            self.origins[i, 1] = spacing * i
            b = pb.loadURDF(paths[id(r)], basePosition=(0.0, self.origins[i, 1], r.standing_height),
                            flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
            self.bodies.append(b)
        names = self.robots[0].joint_names()
        info = [pb.getJointInfo(self.bodies[0], j, physicsClientId=c) for j in range(pb.getNumJoints(self.bodies[0], physicsClientId=c))]
        by_name = {inf[1].decode(): inf[0] for inf in info}
        link_by_name = {inf[12].decode(): inf[0] for inf in info}
        self.joints = [by_name[n] for n in names]
        self.feet_links = [link_by_name[f"{leg}_shank"] for leg in self.layout.legs]
        foot_of_link = {lk: k for k, lk in enumerate(self.feet_links)}
        self._foot_of_link = foot_of_link
        self._env_of_body = {b: i for i, b in enumerate(self.bodies)}
        zeros = [0.0] * len(self.joints)
        for b in self.bodies:
            for link in [-1] + list(range(pb.getNumJoints(b, physicsClientId=c))):
                pb.setCollisionFilterGroupMask(b, link, _GROUP_ROBOT, _GROUP_PLANE, physicsClientId=c)
                pb.changeDynamics(b, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                                  lateralFriction=cfg.friction, restitution=0.0, rollingFriction=0.0,
                                  spinningFriction=0.0, physicsClientId=c)
            pb.setJointMotorControlArray(b, self.joints, pb.VELOCITY_CONTROL, forces=zeros, physicsClientId=c)
        self._nan_env = np.zeros(self.n_envs, dtype=bool)
        self.reset()

    def _add_terrain(self, terrain, spacing: float) -> list[int]:
        """One heightfield body of ``terrain`` under each env's spawn line (none on flat ground), with the plane
        lowered beneath; returns their body ids."""
        if terrain is None:
            return []
        c, cfg = self.cid, self.sim_config
        pb.resetBasePositionAndOrientation(self.plane, [0.0, 0.0, terrain.plane_height], [0, 0, 0, 1],
                                           physicsClientId=c)
        shape = pb.createCollisionShape(pb.GEOM_HEIGHTFIELD, physicsClientId=c, **heightfield_args(terrain))
        bodies = []
        for i in range(self.n_envs):
            b = pb.createMultiBody(0.0, shape, basePosition=heightfield_position(terrain, spacing * i),
                                   physicsClientId=c)
            pb.changeDynamics(b, -1, lateralFriction=cfg.friction, restitution=0.0, rollingFriction=0.0,
                              spinningFriction=0.0, physicsClientId=c)
            pb.setCollisionFilterGroupMask(b, -1, _GROUP_PLANE, _GROUP_ROBOT, physicsClientId=c)
            bodies.append(b)
        return bodies

    # ----- engine hooks -----
    def _engine_joint_state(self, q: np.ndarray, qd: np.ndarray) -> None:
        c, js = self.cid, self.joints
        for i, b in enumerate(self.bodies):
            states = pb.getJointStates(b, js, physicsClientId=c)
            for j, s in enumerate(states):
                q[i, j] = s[0]
                qd[i, j] = s[1]
        if self._nan_env.any():
            qd[self._nan_env] = np.nan

    def _engine_step(self, tau: np.ndarray) -> None:
        c, js = self.cid, self.joints
        for i, b in enumerate(self.bodies):
            pb.setJointMotorControlArray(b, js, pb.TORQUE_CONTROL, forces=tau[i].tolist(), physicsClientId=c)
        pb.stepSimulation(physicsClientId=c)

    def _engine_base_state(self, pos, quat, lin_w, ang_w) -> None:
        c = self.cid
        for i, b in enumerate(self.bodies):
            p, o = pb.getBasePositionAndOrientation(b, physicsClientId=c)
            v, w = pb.getBaseVelocity(b, physicsClientId=c)
            pos[i] = p
            quat[i] = (o[3], o[0], o[1], o[2])
            lin_w[i] = v
            ang_w[i] = w
        pos -= self.origins

    def _engine_contacts(self, foot: np.ndarray, trunk: np.ndarray) -> None:
        foot[:] = False
        trunk[:] = False
        env_of, foot_of = self._env_of_body, self._foot_of_link
        for ground in self.grounds:
            for cp in pb.getContactPoints(bodyA=ground, physicsClientId=self.cid):
                i = env_of.get(cp[2])
                if i is None or cp[9] <= 0.0:
                    continue
                link = cp[4]
                if link == -1:
                    trunk[i] = True
                elif link in foot_of:
                    foot[i, foot_of[link]] = True

    def _engine_reset(self, idx, q, qd, pos, quat, lin_w, ang_w) -> None:
        c, js = self.cid, self.joints
        for k, i in enumerate(idx):
            b = self.bodies[i]
            p = pos[k] + self.origins[i]
            pb.resetBasePositionAndOrientation(b, p.tolist(), [quat[k, 1], quat[k, 2], quat[k, 3], quat[k, 0]],
                                               physicsClientId=c)
            pb.resetBaseVelocity(b, lin_w[k].tolist(), ang_w[k].tolist(), physicsClientId=c)
            pb.resetJointStatesMultiDof(b, js, targetValues=[[x] for x in q[k]], targetVelocities=[[x] for x in qd[k]],
                                        physicsClientId=c)
        self._nan_env[idx] = False

    def inject_nan(self, env: int) -> None:
        """Test hook: make env ``env`` read NaN joint velocities until it is reset (PyBullet state cannot hold NaN
        without poisoning the shared solver, so the corruption is applied at the readout)."""
        self._nan_env[env] = True

    def close(self) -> None:
        if self.cid is not None and pb.isConnected(self.cid):
            pb.disconnect(self.cid)
        self.cid = None
        self._tmp.cleanup()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass


#: Largest physics step (s) used in PyBullet. Bullet has no joint armature (MuJoCo gets the reflected rotor
#: inertia, ``robot_model.JOINT_ARMATURE``), and without it the explicit 5 ms PD step is unstable on short, light
#: shanks, while at 2.5 ms short legs walk as in MuJoCo (docs/simulators.md). A coarser requested step is halved
#: until it fits.
PYBULLET_MAX_DT = 0.0025


def make_backend(robots: Sequence[RobotDescription], sim_config: SimConfig | None = None, seed: int = 0) -> PybulletBackend:
    """Simulator factory registered as ``"pybullet"``: ``factory(robots, sim_config, seed)``.

    The control period is kept; the physics step is divided by the smallest integer that brings it to
    :data:`PYBULLET_MAX_DT` or below (the PD law then runs at that rate, see ``docs/simulators.md``).
    """


    cfg = sim_config or SimConfig()
    split = max(1, math.ceil(cfg.physics_dt / PYBULLET_MAX_DT - 1e-9))
    if split > 1:
        cfg = attrs.evolve(cfg, physics_dt=cfg.physics_dt / split)
    return PybulletBackend(robots, cfg, seed)
