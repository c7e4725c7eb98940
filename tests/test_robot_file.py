"""The file-based quadruped's model builder (glamdring_robot_file) on the robot files that ship with pybullet."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pybullet as pb
import pybullet_data
import pytest

from glamdring_robot_file import ImportedQuadruped, Inertial, RobotFileError, scale_link_inertial
from glamdring_robot_quadruped.constants import DEFAULT_JOINT_LIMITS, JOINT_TYPES, LEGS
from glamdring_robot_quadruped.description import rod_inertia
from tests.helpers import drop_a1_leg, drop_a1_trunk, edited_a1

DATA = Path(pybullet_data.getDataPath())
A1 = DATA / "a1" / "a1.urdf"
MINI = DATA / "mini_cheetah" / "mini_cheetah.urdf"


def file_mass(path: Path) -> float:
    """Sum of every <mass value> in a URDF, read independently of the module (kg)."""
    return sum(float(m.get("value")) for m in ET.parse(path).getroot().iter("mass"))


@pytest.fixture(scope="module")
def a1() -> ImportedQuadruped:
    return ImportedQuadruped.load(A1)


@pytest.fixture(scope="module")
def mini() -> ImportedQuadruped:
    return ImportedQuadruped.load(MINI)


# ------------------------------------------------------------------------------------------------ reading


def test_a1_legs_links_lengths_masses(a1):
    assert [leg.name for leg in a1.legs] == list(LEGS)
    assert a1.trunk_link == "trunk"
    for leg in a1.legs:
        n = leg.name
        assert (leg.hip_link, leg.thigh_link, leg.calf_link, leg.foot_link) == (f"{n}_hip", f"{n}_upper", f"{n}_lower",
                                                                               f"{n}_toe")
        assert [j.file_name for j in leg.joints] == [f"{n}_hip_joint", f"{n}_upper_joint", f"{n}_lower_joint"]
        assert [j.joint_type for j in leg.joints] == list(JOINT_TYPES)
        assert [j.sign for j in leg.joints] == [1, 1, 1]
        hip = leg.joints[0].anchor
        assert (hip[0] > 0) == (n[0] == "F") and (hip[1] > 0) == (n[1] == "L")
        assert leg.thigh_length == pytest.approx(0.2, abs=1e-12)
        assert leg.calf_length == pytest.approx(0.2, abs=1e-12)
        assert leg.foot_radius == pytest.approx(0.02)
        # the file's limits, in the file's (= glamdring's, sign +1) convention
        assert leg.joints[2].limits == pytest.approx((-2.69653369433, -0.916297857297))
        assert all(j.limits_from_file for j in leg.joints)
        # hip 0.696 + shoulder 0.001 + thigh 1.013 + calf 0.166 + toe 0.06
        assert leg.mass == pytest.approx(1.936, abs=1e-9)
        assert leg.foot_inertial is not None and leg.foot_inertial.mass == pytest.approx(0.06)
    assert a1.trunk.mass == pytest.approx(4.713 + 0.001)  # trunk + the imu link fixed to it
    assert a1.total_mass == pytest.approx(file_mass(A1)) and a1.total_mass == pytest.approx(12.458, abs=1e-9)
    assert a1.notes == ()


def test_mini_cheetah_legs_signs_and_lengths(mini):
    hips = {leg.name: leg.hip_link for leg in mini.legs}
    assert hips == {"FL": "abduct_fl", "FR": "abduct_fr", "RL": "abduct_hl", "RR": "abduct_hr"}
    for leg in mini.legs:
        suffix = leg.hip_link.split("_")[1]
        assert (leg.thigh_link, leg.calf_link, leg.foot_link) == (f"thigh_{suffix}", f"shank_{suffix}", f"toe_{suffix}")
        # the file's hip-pitch and knee axes are -y: flipped to +y, sign -1
        assert [j.sign for j in leg.joints] == [1, -1, -1]
        assert np.allclose([j.axis for j in leg.joints], [[1, 0, 0], [0, 1, 0], [0, 1, 0]])
        assert leg.thigh_length == pytest.approx(0.209) and leg.calf_length == pytest.approx(0.18)
        assert leg.foot_radius == pytest.approx(0.015)
        # continuous joints: glamdring's default limits, marked as such
        assert [j.limits for j in leg.joints] == [DEFAULT_JOINT_LIMITS[jt] for jt in JOINT_TYPES]
        assert not any(j.limits_from_file for j in leg.joints)
    assert mini.trunk.mass == pytest.approx(3.3)
    assert mini.total_mass == pytest.approx(file_mass(MINI)) and mini.total_mass == pytest.approx(8.852)
    assert mini.scaled(0.3, 0.3).joint_signs().tolist() == [1, -1, -1] * 4


@pytest.mark.parametrize("rel,thigh,calf", [("aliengo/aliengo.urdf", 0.25, 0.25),
                                            ("laikago/laikago_toes_zup.urdf", None, None)])
def test_other_pybullet_quadrupeds(rel, thigh, calf):
    robot = ImportedQuadruped.load(DATA / rel)
    assert [leg.name for leg in robot.legs] == list(LEGS)
    assert robot.total_mass == pytest.approx(file_mass(DATA / rel))
    for leg in robot.legs:
        assert 0.15 < leg.thigh_length < 0.35 and 0.15 < leg.calf_length < 0.35
        if thigh is not None:
            assert leg.thigh_length == pytest.approx(thigh) and leg.calf_length == pytest.approx(calf)
    model = mujoco.MjModel.from_xml_string(robot.to_mjcf(standalone=True))
    assert _stand_mujoco(model) > 0.6


def test_explicit_names_patterns_and_joint_types(a1):
    by_names = ImportedQuadruped.load(A1, thigh=["RR_upper", "FL_upper", "FR_upper", "RL_upper"], calf="*_LOWER",
                                      joint_types={"hip_roll": "*_hip_joint", "hip_pitch": "*_upper_joint",
                                                   "knee": "*_lower_joint"})
    assert [leg.thigh_link for leg in by_names.legs] == [f"{n}_upper" for n in LEGS]
    assert by_names.total_mass == pytest.approx(a1.total_mass)


def test_default_stance_stands_feet_under_hips(a1):
    q = a1.default_stance()
    lim = a1.limits_array()
    assert np.all(q >= lim[:, 0]) and np.all(q <= lim[:, 1])
    feet = a1.foot_positions(q)
    hp = np.array([leg.joints[1].anchor for leg in a1.legs])
    assert np.allclose(feet[:, 0], hp[:, 0], atol=1e-9)  # straight under the hip-pitch joint
    assert np.allclose(hp[:, 2] - feet[:, 2], 0.75 * 0.4)
    assert a1.standing_height() == pytest.approx(0.3 + 0.02)


# ------------------------------------------------------------------------------------------------ scaling


def test_scaling_rule_on_a_rod():
    """A uniform rod along -z from the origin, stretched by 1.5: exactly the rod of 1.5 × the length and mass."""
    m, lgt, r = 0.8, 0.2, 0.02
    rod = Inertial(m, np.array([0.0, 0.0, -lgt / 2]), np.diag(rod_inertia(m, lgt, r)))
    out = scale_link_inertial(rod, np.zeros(3), np.array([0.0, 0.0, -1.0]), 1.5)
    assert out.mass == pytest.approx(1.5 * m)
    assert out.com == pytest.approx([0.0, 0.0, -0.15])
    assert np.allclose(out.inertia, np.diag(rod_inertia(1.5 * m, 1.5 * lgt, r)), rtol=1e-12, atol=1e-15)


def test_scaled_lengths_masses_and_unchanged_trunk(a1):
    s = a1.scaled(0.25, 0.3)
    for old, new in zip(a1.legs, s.legs, strict=True):
        assert new.thigh_length == pytest.approx(0.25) and new.calf_length == pytest.approx(0.3)
        assert new.thigh.mass == pytest.approx(old.thigh.mass * 0.25 / 0.2)
        assert new.calf.mass == pytest.approx(old.calf.mass * 0.3 / 0.2)
        assert new.foot_inertial.mass == pytest.approx(old.foot_inertial.mass)  # the toe is not scaled
        assert new.hip.mass == old.hip.mass and np.array_equal(new.joints[1].anchor, old.joints[1].anchor)
        # the thigh's COM moved along its axis (-z) in proportion, transverse offsets kept
        assert new.thigh.com == pytest.approx(old.thigh.com * np.array([1.0, 1.0, 1.25])
                                              + old.joints[1].anchor * np.array([0, 0, -0.25]))
        assert [g.kind for g in new.thigh_geoms + new.calf_geoms] == ["capsule", "capsule"]
        assert new.foot_radius == old.foot_radius
    assert s.trunk is a1.trunk
    dm = 4 * (1.013 * 0.25 + 0.166 * 0.5)
    assert s.total_mass == pytest.approx(a1.total_mass + dm)
    assert s.scale == pytest.approx((1.25, 1.5))
    # the written model has the scaled numbers
    model = mujoco.MjModel.from_xml_string(s.to_mjcf())
    assert model.body_subtreemass[model.body("trunk").id] == pytest.approx(s.total_mass)
    knee = model.body("FL_shank").pos
    assert np.linalg.norm(knee) == pytest.approx(0.25)
    assert np.linalg.norm(model.geom("FL_foot").pos) == pytest.approx(0.3)


# ------------------------------------------------------------------------------------------------ writers


def _stand_mujoco(model: mujoco.MjModel, seconds: float = 2.0) -> float:
    """Height ratio after ``seconds`` from the stance keyframe under the position actuators; asserts upright."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stance").id)
    z0 = float(data.qpos[2])
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    w, x, y, _z = data.qpos[3:7]
    up = 1.0 - 2.0 * (x * x + y * y)  # world z component of the trunk's z axis
    assert up > math.cos(math.radians(20)), f"tilted: {up}"
    return float(data.qpos[2]) / z0


@pytest.mark.parametrize("which", ["a1", "mini"])
@pytest.mark.parametrize("lengths", [None, (0.25, 0.3), (0.16, 0.14)])
def test_mjcf_loads_and_stands(which, lengths, request):
    robot = request.getfixturevalue(which)
    robot = robot if lengths is None else robot.scaled(*lengths)
    xml = robot.to_mjcf(standalone=True)
    assert "mesh" not in xml and "file=" not in xml  # nothing to resolve: loads from any directory
    model = mujoco.MjModel.from_xml_string(xml)
    names = [model.joint(i).name for i in range(1, model.njnt)]
    assert names == robot.joint_names() == [f"{leg}_{jt}" for leg in LEGS for jt in JOINT_TYPES]
    assert [model.actuator(i).name for i in range(model.nu)] == names
    assert all(model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_AFFINE for i in range(model.nu))  # position
    assert model.body_subtreemass[model.body("trunk").id] == pytest.approx(robot.total_mass)
    for leg in LEGS:
        assert model.geom(f"{leg}_foot").type == mujoco.mjtGeom.mjGEOM_SPHERE
        assert model.site(f"{leg}_foot_touch").bodyid == model.body(f"{leg}_shank").id
    assert model.geom("floor").type == mujoco.mjtGeom.mjGEOM_PLANE
    key = model.key("stance")
    assert key.qpos[2] == pytest.approx(robot.standing_height())
    assert key.qpos[7:] == pytest.approx(robot.default_stance())
    # at the keyframe the lowest foot sphere touches the floor
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, key.id)
    mujoco.mj_kinematics(model, data)
    feet_z = [data.geom(f"{leg}_foot").xpos[2] for leg in LEGS]
    assert min(feet_z) == pytest.approx(robot.foot_radius, abs=1e-9)
    assert _stand_mujoco(model) > 0.6


def test_motor_mjcf_and_actuator_limits(a1):
    class Motor:
        peak_torque = 33.5
        stall_torque = 33.5
        no_load_speed = 21.0

    acts = {jt: Motor() for jt in JOINT_TYPES}
    model = mujoco.MjModel.from_xml_string(a1.to_mjcf(actuators=acts, standalone=True, kp={jt: 50.0 for jt in JOINT_TYPES},
                                                      kd={jt: 1.0 for jt in JOINT_TYPES}, stance=(0.0, 0.8, -1.6)))
    assert np.allclose(model.actuator_forcerange, [[-33.5, 33.5]] * 12)
    assert np.allclose(model.actuator_gainprm[:, 0], 50.0)
    assert model.key("stance").qpos[7:10] == pytest.approx([0.0, 0.8, -1.6])
    motor = mujoco.MjModel.from_xml_string(a1.to_mjcf(friction=0.8, timestep=0.002))
    assert motor.nu == 12 and all(motor.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_NONE for i in range(12))
    assert motor.opt.timestep == 0.002 and motor.geom("floor").friction[0] == pytest.approx(0.8)
    # the file's effort limits (A1: 20 N·m hip, 55 N·m thigh/knee) without a catalogue actuator
    own = mujoco.MjModel.from_xml_string(a1.to_mjcf(standalone=True))
    assert own.actuator_forcerange[:3, 1] == pytest.approx([20.0, 55.0, 55.0])


def _pybullet_stand(robot: ImportedQuadruped, urdf: Path, seconds: float = 2.0) -> tuple[list[str], float, float, float]:
    """Load in PyBullet, hold the stance with a PD torque law; (joint names, mass, height ratio, trunk z·z)."""
    cid = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -9.81, physicsClientId=cid)
        pb.loadURDF(str(DATA / "plane.urdf"), physicsClientId=cid)
        z0 = robot.standing_height()
        body = pb.loadURDF(str(urdf), [0, 0, z0], flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        n = pb.getNumJoints(body, physicsClientId=cid)
        names = [pb.getJointInfo(body, i, physicsClientId=cid)[1].decode() for i in range(n)]
        mass = sum(pb.getDynamicsInfo(body, i, physicsClientId=cid)[0] for i in range(-1, n))
        q = robot.default_stance()
        kp, kd = robot.default_gains()
        kpv = np.tile([kp[jt] for jt in JOINT_TYPES], 4)
        kdv = np.tile([kd[jt] for jt in JOINT_TYPES], 4)
        for i in range(n):
            pb.resetJointState(body, i, q[i], physicsClientId=cid)
            pb.setJointMotorControl2(body, i, pb.VELOCITY_CONTROL, force=0, physicsClientId=cid)
        pb.setTimeStep(0.005, physicsClientId=cid)
        for _ in range(round(seconds / 0.005)):
            js = pb.getJointStates(body, range(n), physicsClientId=cid)
            tau = kpv * (q - np.array([j[0] for j in js])) - kdv * np.array([j[1] for j in js])
            pb.setJointMotorControlArray(body, range(n), pb.TORQUE_CONTROL, forces=tau, physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
        return names, mass, pos[2] / z0, pb.getMatrixFromQuaternion(orn)[8]
    finally:
        pb.disconnect(cid)


@pytest.mark.parametrize("which", ["a1", "mini"])
def test_urdf_loads_in_pybullet_from_another_directory(which, request, tmp_path, monkeypatch):
    robot = request.getfixturevalue(which).scaled(0.22, 0.24)
    text = robot.to_urdf()
    assert "mesh" not in text
    urdf = tmp_path / "elsewhere" / "robot.urdf"
    urdf.parent.mkdir()
    urdf.write_text(text)
    monkeypatch.chdir(tmp_path)
    names, mass, ratio, up = _pybullet_stand(robot, urdf)
    assert names == robot.joint_names()
    assert mass == pytest.approx(robot.total_mass, rel=1e-6)
    assert ratio > 0.6 and up > math.cos(math.radians(20))


def test_mjcf_round_trip(a1, tmp_path):
    s = a1.scaled(0.25, 0.3)
    f = tmp_path / "a1_scaled.xml"
    f.write_text(s.to_mjcf())
    back = ImportedQuadruped.load(f)
    assert [leg.name for leg in back.legs] == list(LEGS)
    assert back.trunk_link == "trunk" and back.notes == ()
    for leg in back.legs:
        assert (leg.thigh_link, leg.calf_link, leg.foot_link) == (f"{leg.name}_thigh", f"{leg.name}_shank", None)
        assert leg.thigh_length == pytest.approx(0.25) and leg.calf_length == pytest.approx(0.3)
        assert leg.foot_radius == pytest.approx(0.02)  # the foot sphere geom on the calf
        assert [j.file_name for j in leg.joints] == [f"{leg.name}_{jt}" for jt in JOINT_TYPES]
    assert back.total_mass == pytest.approx(s.total_mass)
    assert back.standing_height() == pytest.approx(s.standing_height())


# ------------------------------------------------------------------------------------------------ bad input


def test_three_legs(tmp_path):
    f = edited_a1(tmp_path, "a1_3legs.urdf", drop_a1_leg)
    with pytest.raises(RobotFileError, match=re.escape("a1_3legs.urdf: found 3 legs (FL, FR, RL), a quadruped needs 4")):
        ImportedQuadruped.load(f)


def test_no_trunk(tmp_path):
    f = edited_a1(tmp_path, "a1_notrunk.urdf", drop_a1_trunk)
    with pytest.raises(RobotFileError, match=r"a1_notrunk\.urdf: no trunk: link 'trunk' \(the parent of joints"):
        ImportedQuadruped.load(f)

    def fix_to_world(root):
        ET.SubElement(root, "link", name="world")
        j = ET.SubElement(root, "joint", name="anchor", type="fixed")
        ET.SubElement(j, "parent", link="world")
        ET.SubElement(j, "child", link="trunk")

    f = edited_a1(tmp_path, "a1_fixed.urdf", fix_to_world)
    with pytest.raises(RobotFileError, match=r"a1_fixed\.urdf: no floating base: the root link 'world' holds 'anchor'"):
        ImportedQuadruped.load(f)


def test_no_floating_base_mjcf(a1, tmp_path):
    f = tmp_path / "a1_nofree.xml"
    f.write_text(a1.to_mjcf().replace('<freejoint name="root"/>', "").replace("<keyframe>", "<!--").replace(
        "</keyframe>", "-->"))
    with pytest.raises(RobotFileError, match=r"a1_nofree\.xml: no floating base \(no body has a free joint\)"):
        ImportedQuadruped.load(f)


def test_wrong_link_names():
    with pytest.raises(RobotFileError, match=r"a1\.urdf: thigh link\(s\) 'FL_thigh', 'FR_thigh'.* do not exist"):
        ImportedQuadruped.load(A1, thigh=[f"{n}_thigh" for n in LEGS])
    with pytest.raises(RobotFileError, match=r"a1\.urdf: calf pattern '\*_shin' matches 0 link\(s\) of leg FL"):
        ImportedQuadruped.load(A1, calf="*_shin")
    with pytest.raises(RobotFileError, match=r"a1\.urdf: link 'FL_lower' given as a thigh is not between"):
        ImportedQuadruped.load(A1, thigh=["FL_lower", "FR_upper", "RL_upper", "RR_upper"])
    with pytest.raises(RobotFileError, match=r"a1\.urdf: leg FL: joint 'FL_upper_joint' is the hip_roll"):
        ImportedQuadruped.load(A1, joint_types={"hip_roll": "*_upper_joint"})


def test_not_a_leg_of_three(tmp_path):
    def fuse_knee(root):
        for j in root.findall("joint"):
            if j.get("name") == "FL_lower_joint":
                j.set("type", "fixed")

    f = edited_a1(tmp_path, "a1_2joints.urdf", fuse_knee)
    with pytest.raises(RobotFileError, match=r"a1_2joints\.urdf: the chain from the trunk at joint 'FL_hip_joint' has 2"):
        ImportedQuadruped.load(f)


def test_gains_only_for_position_actuators(a1):
    with pytest.raises(ValueError, match="standalone=True"):
        a1.to_mjcf(kp={jt: 1.0 for jt in JOINT_TYPES})


@pytest.mark.parametrize("which", ["a1", "mini"])
def test_urdf_and_mjcf_are_the_same_bodies(which, request):
    """MuJoCo reads the written URDF too: same bodies, masses, principal inertias, joint frames and axes as the MJCF."""
    robot = request.getfixturevalue(which).scaled(0.23, 0.27)
    mj = mujoco.MjModel.from_xml_string(robot.to_mjcf())
    ur = mujoco.MjModel.from_xml_string(robot.to_urdf())
    for leg in LEGS:
        for part in ("hip", "thigh", "shank"):
            a, b = mj.body(f"{leg}_{part}"), ur.body(f"{leg}_{part}")
            assert b.mass[0] == pytest.approx(a.mass[0])
            assert np.sort(b.inertia) == pytest.approx(np.sort(a.inertia), rel=1e-6, abs=1e-12)
            assert b.pos == pytest.approx(a.pos) and b.ipos == pytest.approx(a.ipos, abs=1e-9)
        for jt in JOINT_TYPES:
            assert ur.joint(f"{leg}_{jt}").axis == pytest.approx(mj.joint(f"{leg}_{jt}").axis)
            assert ur.joint(f"{leg}_{jt}").range == pytest.approx(mj.joint(f"{leg}_{jt}").range)
    # (MuJoCo fuses a URDF's root link into the world; the trunk's mass is checked in PyBullet above)


def test_massless_leg_link(tmp_path):
    def strip(root):
        link = next(el for el in root.findall("link") if el.get("name") == "RL_upper")
        link.remove(link.find("inertial"))

    f = edited_a1(tmp_path, "a1_massless.urdf", strip)
    with pytest.raises(RobotFileError, match=r"a1_massless\.urdf: leg RL: the thigh 'RL_upper' has no mass"):
        ImportedQuadruped.load(f)


def test_mujoco_ant_is_not_a_glamdring_quadruped(tmp_path):
    """pybullet_data's MJCF ant: its free joint is commented out (no floating base); with it, legs of 2 joints."""
    ant = DATA / "mjcf" / "ant.xml"
    with pytest.raises(RobotFileError, match=r"ant\.xml: no floating base \(no body has a free joint\), so no trunk"):
        ImportedQuadruped.load(ant)
    text = ant.read_text()
    free = re.sub(r"<!--(joint[^>]*type=\"free\"/)-->", r"<\1>", text)
    assert free != text
    f = tmp_path / "ant_free.xml"
    f.write_text(free)
    with pytest.raises(RobotFileError, match=r"ant_free\.xml: the chain from the trunk at joint 'hip_\d' has 2 revolute "
                                             r"joint\(s\) \('hip_\d', 'ankle_\d'\); a leg needs 3"):
        ImportedQuadruped.load(f)


def test_missing_collision_mesh_is_dropped_and_noted(mini, tmp_path):
    """The Mini Cheetah's collision meshes become bounding boxes; copied without its meshes/ they are dropped, noted."""
    assert [g.kind for g in mini.trunk_geoms] == ["box"]
    half = np.array(mini.trunk_geoms[0].size)
    assert np.all(half > 0.04) and np.all(half < 0.2)  # a box around mini_body.obj, not a placeholder
    f = tmp_path / "mini_cheetah.urdf"
    f.write_text(MINI.read_text())
    bare = ImportedQuadruped.load(f)
    assert bare.trunk_geoms == ()
    assert any("'meshes/mini_body.obj' not found, dropped" in n for n in bare.notes)
    assert bare.total_mass == pytest.approx(mini.total_mass)
    assert _stand_mujoco(mujoco.MjModel.from_xml_string(bare.to_mjcf(standalone=True))) > 0.6


# ----------------------------------------------------------------------------------------------------------------
# a chosen motor replaces the file's own, mass for mass ([robot] own_motor_mass)
# ----------------------------------------------------------------------------------------------------------------

OWN = {"hip_roll": 0.6, "hip_pitch": 0.6, "knee": 0.6}


def _file_family(own):
    from glamdring_core.robot.family import family_for
    from glamdring_core.spec.loader import spec_from_dict

    robot = {"family": "file", "path": str(A1), "thigh": "*_upper", "calf": "*_lower"}
    if own is not None:
        robot["own_motor_mass"] = own
    spec = spec_from_dict({"robot": robot}, "s.toml")
    return family_for(spec.robot, spec.source)


def test_the_own_motors_put_back_give_the_file_s_robot():
    from glamdring_core.robot.design import Morphology

    fam = _file_family(OWN)
    assert fam.bare.total_mass == pytest.approx(fam.robot.total_mass - 12 * 0.6)
    morph = Morphology(0.24, 0.18)
    same, file = fam._built(morph, OWN), fam._scaled(morph)
    # the thigh's own knee motor is not stretched with the link: only the bare link scales with its length
    assert same.total_mass == pytest.approx(file.total_mass - 0.6 * 4 * (0.24 / 0.2 - 1), abs=1e-9)
    at_file_length = fam._built(Morphology(0.2, 0.2), OWN)
    for a, b in zip(at_file_length.legs, fam.robot.legs, strict=True):
        for part in ("hip", "thigh", "calf"):
            x, y = getattr(a, part), getattr(b, part)
            assert x.mass == pytest.approx(y.mass) and np.allclose(x.com, y.com, atol=1e-9)
            assert np.allclose(x.inertia, y.inertia, atol=1e-9)
    assert np.allclose(at_file_length.trunk.inertia, fam.robot.trunk.inertia, atol=1e-9)


def test_a_heavier_motor_weighs_where_it_sits():
    from glamdring_core.robot.design import Morphology

    fam = _file_family(OWN)
    morph = Morphology(0.2, 0.2)
    light, heavy = fam._built(morph, OWN), fam._built(morph, {"hip_roll": 0.6, "hip_pitch": 0.6, "knee": 1.6})
    assert heavy.total_mass == pytest.approx(light.total_mass + 4.0)
    for a, b in zip(light.legs, heavy.legs, strict=True):
        assert b.hip.mass == pytest.approx(a.hip.mass) and b.thigh.mass == pytest.approx(a.thigh.mass + 1.0)
        assert np.allclose(b.thigh.com, a.thigh.com) and np.allclose(b.thigh.inertia, a.thigh.inertia)
    assert heavy.trunk.mass == pytest.approx(light.trunk.mass)
    # on a longer thigh the motor stays near the hip where the file has it, and the link's COM moves down
    long_light = fam._built(Morphology(0.3, 0.2), OWN)
    long_heavy = fam._built(Morphology(0.3, 0.2), {"hip_roll": 0.6, "hip_pitch": 0.6, "knee": 1.6})
    for a, b in zip(long_light.legs, long_heavy.legs, strict=True):
        hp = a.joints[1].anchor
        assert np.linalg.norm(b.thigh.com - hp) < np.linalg.norm(a.thigh.com - hp)
    # the family builds with the chosen motors' masses, and without own_motor_mass it keeps the file's
    from types import SimpleNamespace

    acts = {j: SimpleNamespace(mass=1.42) for j in JOINT_TYPES}
    pd = SimpleNamespace(kp={j: 1.0 for j in JOINT_TYPES}, kd={j: 0.1 for j in JOINT_TYPES})
    built = fam.build(morph, None, acts, 0.0, pd, (0.0, 0.8, -1.5, 0.3))
    assert built.robot_mass == pytest.approx(fam.robot.total_mass + 12 * (1.42 - 0.6))
    kept = _file_family(None).build(morph, None, acts, 0.0, pd, (0.0, 0.8, -1.5, 0.3))
    assert kept.robot_mass == pytest.approx(fam.robot.total_mass)


@pytest.mark.parametrize(("own", "field", "problem"), [
    ({"hip_roll": 0.6, "hip_pitch": 0.6}, "robot.own_motor_mass", "exactly the keys"),
    ({"hip_roll": 0.6, "hip_pitch": 0.6, "knee": 0.0}, "robot.own_motor_mass.knee", "out of range"),
    ({"hip_roll": 0.6, "hip_pitch": 0.6, "knee": 1.0}, "robot.own_motor_mass", "thigh link"),
])
def test_bad_own_motor_masses_are_refused(own, field, problem):
    from glamdring_core.base.errors import SpecError

    with pytest.raises(SpecError) as info:
        _file_family(own)
    assert info.value.field == field and problem in str(info.value)


def test_own_motor_mass_survives_the_resolved_spec_and_the_log_says_what_is_modelled():
    from glamdring_core.spec.loader import spec_from_dict
    from glamdring_core.spec.resolved import dump_toml, spec_to_toml_dict

    robot = {"family": "file", "path": str(A1), "thigh": "*_upper", "calf": "*_lower", "own_motor_mass": OWN}
    spec = spec_from_dict({"robot": robot}, "s.toml")
    assert spec.to_dict()["robot"]["own_motor_mass"] == OWN
    assert "[robot.own_motor_mass]" in dump_toml(spec_to_toml_dict(spec))
    assert spec_from_dict(spec_to_toml_dict(spec), "s.toml") == spec
    assert "mass for mass" in _file_family(OWN).motor_note
    assert "do not change the robot" in _file_family(None).motor_note
