"""The PyBullet software painter (registered as painter ``"pybullet"``): the robot of a URDF drawn in given poses by
PyBullet's built-in ``ER_TINY_RENDERER``, which needs no OpenGL, for ``glamdring render`` and ``rgb_array``
rendering."""

from __future__ import annotations

from pathlib import Path

import numpy as np


class PyBulletPainter:
    """Draws the robot of a URDF in given poses with PyBullet's software renderer (no OpenGL needed), from a camera
    following the trunk, over a checker floor."""

    def __init__(self, urdf: Path, width: int = 640, height: int = 360) -> None:
        from glamdring_sim_pybullet.backend import pb  # deferred: pybullet (this engine)

        self.pb, self.width, self.height = pb, width, height
        self.client = pb.connect(pb.DIRECT)
        c = self.client
        self.robot = pb.loadURDF(str(urdf), flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        joints = {pb.getJointInfo(self.robot, j, physicsClientId=c)[1].decode(): j
                  for j in range(pb.getNumJoints(self.robot, physicsClientId=c))}
        self.joint_ids = sorted(j for name, j in joints.items() if not name.startswith("root"))
        tile = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[0.25, 0.25, 0.001], rgbaColor=[0.62, 0.65, 0.68, 1],
                                    physicsClientId=c)
        for i in range(-4, 40):
            for k in range(-6, 7):
                if (i + k) % 2:
                    pb.createMultiBody(0, baseVisualShapeIndex=tile, basePosition=[0.5 * i, 0.5 * k, -0.001],
                                       physicsClientId=c)

    def draw(self, qpos: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 frame of the robot in pose ``qpos`` (free joint x y z, w x y z, then the 12 joints)."""
        pb, c = self.pb, self.client
        w, x, y, z = qpos[3:7]
        pb.resetBasePositionAndOrientation(self.robot, list(map(float, qpos[0:3])), [x, y, z, w], physicsClientId=c)
        for j, q in zip(self.joint_ids, qpos[7:], strict=False):
            pb.resetJointState(self.robot, j, float(q), physicsClientId=c)
        target = [float(qpos[0]), float(qpos[1]), 0.25]
        view = pb.computeViewMatrixFromYawPitchRoll(target, 1.6, 30.0, -18.0, 0.0, 2, physicsClientId=c)
        proj = pb.computeProjectionMatrixFOV(45.0, self.width / self.height, 0.05, 30.0, physicsClientId=c)
        _, _, rgba, _, _ = pb.getCameraImage(self.width, self.height, view, proj, renderer=pb.ER_TINY_RENDERER,
                                             lightDirection=[0.4, -0.6, 1.0], physicsClientId=c)
        return np.reshape(np.asarray(rgba, dtype=np.uint8), (self.height, self.width, 4))[:, :, :3].copy()

    def close(self) -> None:
        self.pb.disconnect(self.client)
