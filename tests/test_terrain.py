"""Terrain (:mod:`glamdring_core.sim.terrain`): one surface, the same height in both engines, in the bundle's robot.xml."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from glamdring_core.sim.backend import SimConfig
from glamdring_core.sim.terrain import BLEND, FLAT_UNTIL, Terrain, mjcf_with_terrain
from glamdring_robot_quadruped.description import build_robot


def _grid_points(t: Terrain, n: int = 40) -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(0)
    h = t.heights()
    pts = []
    for _ in range(n):
        i, j = int(rng.integers(0, h.shape[0])), int(rng.integers(0, h.shape[1]))
        pts.append((float(t.x[j]), float(t.y[i]), float(h[i, j])))
    return pts


def test_rough_ground_has_its_rms_height_and_a_flat_start():
    t = Terrain("rough", rms=0.03, wavelength=0.4)
    h = t.heights()
    rough = h[:, t.x > FLAT_UNTIL + BLEND]
    assert rough.std() == pytest.approx(0.03, rel=0.1) and abs(rough.mean()) < 0.01
    assert np.all(h[:, t.x <= FLAT_UNTIL] == 0.0)
    assert t.plane_height < h.min()
    assert Terrain("rough").heights() is Terrain("rough").heights()  # computed once per terrain
    slope = Terrain("slope", slope=5.0)
    assert slope.height_at(20.0, 0.0) - slope.height_at(10.0, 0.0) == pytest.approx(10 * np.tan(np.radians(5.0)))


@pytest.mark.parametrize("kind", ["rough", "slope"])
def test_mujoco_puts_the_ground_where_the_terrain_says(kind):
    t = Terrain(kind)
    from glamdring_sim_mujoco.backend import compile_model

    m = compile_model(build_robot((0.3, 0.3)), SimConfig(terrain=t))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    geomid = np.zeros(1, np.int32)
    for x, y, _z in _grid_points(t):
        x = x + 2.0 if x < 1.0 else x  # clear of the robot standing at the origin
        top = 10.0 + t.height_at(x, y)
        dist = mujoco.mj_ray(m, d, np.array([x, y, top]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
        assert top - dist == pytest.approx(t.height_at(x, y), abs=2e-3)


@pytest.mark.parametrize("kind", ["rough", "slope"])
def test_pybullet_puts_the_ground_where_the_terrain_says(kind):
    from glamdring_sim_pybullet.backend import heightfield_args, heightfield_position, pb

    t = Terrain(kind)
    c = pb.connect(pb.DIRECT)
    try:
        shape = pb.createCollisionShape(pb.GEOM_HEIGHTFIELD, physicsClientId=c, **heightfield_args(t))
        body = pb.createMultiBody(0.0, shape, basePosition=heightfield_position(t, 7.0), physicsClientId=c)
        for x, y, z in _grid_points(t):
            hit = pb.rayTest([x, y + 7.0, z + 5.0], [x, y + 7.0, z - 5.0], physicsClientId=c)[0]
            assert hit[0] == body and hit[3][2] == pytest.approx(z, abs=2e-3)
    finally:
        pb.disconnect(c)


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
def test_a_robot_stands_on_rough_ground_in_both_engines(engine):
    from glamdring_core.extend import registry as plugins

    robot = build_robot((0.3, 0.3))
    flat = plugins.registry("simulator").get(engine)([robot], SimConfig(), 0)
    rough = plugins.registry("simulator").get(engine)([robot], SimConfig(terrain=Terrain("rough")), 0)
    try:
        for sim in (flat, rough):
            sim.reset()
            for _ in range(100):
                sim.step(robot.q_stance()[None, :])
        assert not rough.state.fallen[0] and rough.state.foot_contact.all()
        assert rough.state.base_pos[0, 2] == pytest.approx(flat.state.base_pos[0, 2], abs=5e-3)  # flat start
    finally:
        flat.close()
        rough.close()


def test_robot_xml_carries_the_heightfield():
    t = Terrain("rough")
    xml = mjcf_with_terrain(build_robot((0.3, 0.3)).to_mjcf(standalone=True), t)
    m = mujoco.MjModel.from_xml_string(xml)
    assert m.nhfield == 1 and m.hfield_nrow[0] * m.hfield_ncol[0] == t.heights().size
    assert m.nkey == 1 and mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "track") >= 0
    assert mjcf_with_terrain("<mujoco/>", Terrain("flat")) == "<mujoco/>"


def test_the_terrain_leaves_the_robot_as_it_was():
    robot = build_robot((0.3, 0.3))
    flat = mujoco.MjModel.from_xml_string(robot.to_mjcf(standalone=True))
    rough = mujoco.MjModel.from_xml_string(mjcf_with_terrain(robot.to_mjcf(standalone=True), Terrain("rough")))
    assert np.allclose(flat.body_mass, rough.body_mass) and np.allclose(flat.jnt_range, rough.jnt_range)
    robot_geoms = [g for g in range(flat.ngeom) if flat.geom_bodyid[g] > 0]
    for g in robot_geoms:
        name = mujoco.mj_id2name(flat, mujoco.mjtObj.mjOBJ_GEOM, g)
        h = mujoco.mj_name2id(rough, mujoco.mjtObj.mjOBJ_GEOM, name) if name else g + 1
        assert np.allclose(flat.geom_friction[g], rough.geom_friction[h])
        assert np.allclose(flat.geom_solref[g], rough.geom_solref[h])
    assert np.allclose(flat.actuator_gainprm, rough.actuator_gainprm)
    floor = mujoco.mj_name2id(flat, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    terrain = mujoco.mj_name2id(rough, mujoco.mjtObj.mjOBJ_GEOM, "terrain")
    assert np.allclose(flat.geom_friction[floor], rough.geom_friction[terrain])


def test_training_episodes_spawn_on_other_strips_of_uneven_ground():
    from glamdring_sim_mujoco.backend import MujocoBackend

    robot = build_robot((0.3, 0.3))
    sim = MujocoBackend([robot] * 4, SimConfig(terrain=Terrain("rough")))
    st = sim.reset(noise=0.05, rng=np.random.default_rng(0))
    assert np.ptp(st.base_pos[:, 1]) > 0.1
    assert np.allclose(sim.reset().base_pos[:, 1], 0.0)  # evaluations start on the spawn line


def test_a_synthesis_on_rough_ground_trains_judges_and_ships_on_it(cli, tmp_path):
    import json

    from tests.helpers import PERMISSIVE

    spec = tmp_path / "rough.toml"
    spec.write_text(PERMISSIVE.format(k=4, seed=0).replace('objective = "speed"',
                                                           'objective = "speed"\nterrain = "rough"\nterrain_rms = 0.03'))
    out = tmp_path / "run"
    res = cli(["run", str(spec), "--out", str(out), "--workers", "1", "--quiet"])
    assert res.exit_code == 0, res.output
    result = json.loads((out / "result.json").read_text())
    assert result["spec"]["task"]["terrain"] == "rough" and result["spec"]["task"]["terrain_rms"] == 0.03
    m = mujoco.MjModel.from_xml_string((out / "robot.xml").read_text())
    assert m.nhfield == 1
    assert m.hfield_size[0][2] == pytest.approx(np.ptp(Terrain("rough", rms=0.03).heights()), rel=1e-4)
    again = json.loads(cli(["evaluate", str(out), "--json"]).output)
    assert again["metrics"]["velocity"] == pytest.approx(result["metrics"]["velocity"], rel=1e-3)  # judged on the same ground
