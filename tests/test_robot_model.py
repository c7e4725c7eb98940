"""Robot description → MJCF and URDF: both load in their engine and agree on every number."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pybullet as pb
import pytest

from glamdring_core.base.errors import FieldError
from glamdring_core.robot.description import RobotDescription
from glamdring_robot_quadruped.constants import LEGS
from glamdring_robot_quadruped.description import build_robot

# 8 LHS-like link pairs in 𝓛 = [0.118, 0.54]² with aspect ≤ 1.27 (the 32-variant sampler version comes later).
VARIANTS = [(0.118, 0.13), (0.2, 0.18), (0.25, 0.3), (0.3, 0.3), (0.35, 0.42), (0.45, 0.4), (0.52, 0.5), (0.54, 0.46)]


@pytest.fixture(scope="module")
def pb_client():
    cid = pb.connect(pb.DIRECT)
    yield cid
    pb.disconnect(cid)


def _mj(desc: RobotDescription) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(desc.to_mjcf())


def _pb_load(desc: RobotDescription, cid: int, tmp_path) -> tuple[int, dict[str, int]]:
    path = tmp_path / "r.urdf"
    path.write_text(desc.to_urdf())
    b = pb.loadURDF(str(path), basePosition=(0, 0, desc.standing_height), flags=pb.URDF_USE_INERTIA_FROM_FILE,
                    physicsClientId=cid)
    links = {pb.getJointInfo(b, j, physicsClientId=cid)[12].decode(): j for j in range(pb.getNumJoints(b, physicsClientId=cid))}
    return b, links


def test_defaults_are_the_papers_robot():
    d = build_robot((0.3, 0.3))
    assert (d.body_length, d.body_width, d.body_height, d.body_mass) == (0.72, 0.18, 0.22, 7.0)
    assert d.standing_height == pytest.approx(d.stance_height + d.foot_radius)
    assert d.total_mass == pytest.approx(sum(d.body_masses().values()))
    # nominal actuator = the catalogue's strongest unit on every joint
    assert len({id(a) for a in d.actuators.values()}) == 1


def test_payload_and_link_mass_scaling():
    a, b = build_robot((0.2, 0.2)), build_robot((0.4, 0.4))
    assert b.body_masses()["FL_thigh"] == pytest.approx(2 * a.body_masses()["FL_thigh"])
    assert b.body_inertias()["FL_thigh"][1][0] > 7 * a.body_inertias()["FL_thigh"][1][0]  # ~ l³
    p = build_robot((0.3, 0.3), payload_mass=3.5)
    assert p.total_mass == pytest.approx(build_robot((0.3, 0.3)).total_mass + 3.5)


def test_bad_input_is_a_field_error():
    with pytest.raises(FieldError):
        build_robot((0.3, -0.1))
    with pytest.raises(FieldError):
        build_robot((0.3, 0.3), payload_mass=float("nan"))


def test_mjcf_angles_are_radians():
    d = build_robot((0.3, 0.3))
    assert 'angle="radian"' in d.to_mjcf()
    m = _mj(d)
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "FL_knee")
    assert tuple(m.jnt_range[j]) == pytest.approx(d.joint_limits["knee"])


@pytest.mark.parametrize("lu,ll", VARIANTS)
def test_mjcf_and_urdf_agree(lu, ll, pb_client, tmp_path):
    d = build_robot((lu, ll))
    m = _mj(d)
    b, links = _pb_load(d, pb_client, tmp_path)
    masses, inertias = d.body_masses(), d.body_inertias()
    # total mass
    assert m.body_mass.sum() == pytest.approx(d.total_mass, rel=1e-12)
    pb_total = sum(pb.getDynamicsInfo(b, k, physicsClientId=pb_client)[0] for k in [-1, *links.values()])
    assert pb_total == pytest.approx(d.total_mass, rel=1e-9)
    # per body mass, COM and inertia
    for name, mass in masses.items():
        i_mj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        com, diag = inertias[name]
        assert m.body_mass[i_mj] == pytest.approx(mass)
        np.testing.assert_allclose(m.body_ipos[i_mj], com, atol=1e-12)
        np.testing.assert_allclose(m.body_inertia[i_mj], diag, rtol=1e-9)
        info = pb.getDynamicsInfo(b, -1 if name == "trunk" else links[name], physicsClientId=pb_client)
        assert info[0] == pytest.approx(mass)
        np.testing.assert_allclose(info[2], diag, rtol=1e-6)
        if name != "trunk":
            np.testing.assert_allclose(info[3], com, atol=1e-9)
    # joint axes and limits, in joint order
    for jname in d.joint_names():
        jt = jname.split("_", 1)[1]
        j_mj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, jname)
        j_pb = [k for k in range(pb.getNumJoints(b, physicsClientId=pb_client))
                if pb.getJointInfo(b, k, physicsClientId=pb_client)[1].decode() == jname][0]
        info = pb.getJointInfo(b, j_pb, physicsClientId=pb_client)
        np.testing.assert_allclose(m.jnt_axis[j_mj], info[13], atol=1e-12)
        assert tuple(m.jnt_range[j_mj]) == pytest.approx(d.joint_limits[jt])
        assert (info[8], info[9]) == pytest.approx(d.joint_limits[jt])
    # standing height: in the stance pose with the trunk at standing_height, each foot sphere touches z = 0
    data = mujoco.MjData(m)
    data.qpos[2] = d.standing_height
    data.qpos[7:] = d.q_stance()
    mujoco.mj_kinematics(m, data)
    for k, jname in enumerate(d.joint_names()):
        pb.resetJointState(b, [j for j in range(pb.getNumJoints(b, physicsClientId=pb_client))
                               if pb.getJointInfo(b, j, physicsClientId=pb_client)[1].decode() == jname][0],
                           d.q_stance()[k], physicsClientId=pb_client)
    for leg in LEGS:
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot")
        assert data.geom_xpos[g][2] - d.foot_radius == pytest.approx(0.0, abs=1e-9)
        ls = pb.getLinkState(b, links[f"{leg}_shank"], computeForwardKinematics=True, physicsClientId=pb_client)
        rot = np.array(pb.getMatrixFromQuaternion(ls[5])).reshape(3, 3)
        foot = np.asarray(ls[4]) + rot @ np.array([0.0, 0.0, -d.l_lower])
        np.testing.assert_allclose(foot, data.geom_xpos[g], atol=1e-6)  # Bullet stores float32-ish link frames
        # foot straight under the hip-pitch axis
        hp = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{leg}_thigh")
        assert data.geom_xpos[g][0] == pytest.approx(data.xpos[hp][0], abs=1e-9)
    pb.removeBody(b, physicsClientId=pb_client)


def test_hip_placement():
    d = build_robot((0.3, 0.3))
    mounts = d.hip_mounts()
    np.testing.assert_allclose(mounts[0], [d.body_length / 2 - d.hip_inset, d.body_width / 2, 0.0])
    np.testing.assert_allclose(mounts[3], [-(d.body_length / 2 - d.hip_inset), -d.body_width / 2, 0.0])
    assert math.isclose(abs(d.hip_pitch_offsets()[1][1]), d.hip_lateral_offset)
