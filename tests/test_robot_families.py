"""Robot families through the command line: the bundled real-robot specs run, and a spec pointing at a file that is
not a quadruped is refused with the file and what is missing (exit 2, no traceback)."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pybullet_data
import pytest

from tests.helpers import drop_a1_leg, drop_a1_trunk, edited_a1, exit_matches_status

A1 = Path(pybullet_data.getDataPath()) / "a1" / "a1.urdf"
SPECS = Path(__file__).resolve().parents[1] / "specs"


def _spec(tmp_path: Path, robot: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text('[task]\nv_min = 0.3\nv_max = 2.0\np_max = 100.0\nobjective = "cot"\n[robot]\n' + robot
                 + '\n[training]\npreset = "smoke"\n')
    return p


@pytest.mark.parametrize("case, message", [
    ("three_legs", "a1_3legs.urdf: found 3 legs (FL, FR, RL), a quadruped needs 4"),
    ("no_trunk", "a1_notrunk.urdf: no trunk"),
    ("missing_links", "calf pattern '*_shin' matches 0 link(s)"),
    ("no_file", "no such file"),
    ("no_path", 'family "file" needs a robot file'),
])
def test_a_robot_file_that_is_not_a_quadruped_exits_2_naming_file_and_what_is_missing(cli, tmp_path, case, message):
    if case == "three_legs":
        robot = f'family = "file"\npath = "{edited_a1(tmp_path, "a1_3legs.urdf", drop_a1_leg).name}"'
    elif case == "no_trunk":
        robot = f'family = "file"\npath = "{edited_a1(tmp_path, "a1_notrunk.urdf", drop_a1_trunk).name}"'
    elif case == "missing_links":
        robot = 'family = "file"\npath = "pybullet_data:a1/a1.urdf"\ncalf = "*_shin"'
    elif case == "no_file":
        robot = 'family = "file"\npath = "robots/none.urdf"'
    else:
        robot = 'family = "file"'
    spec = _spec(tmp_path, robot)
    for args in (["validate", str(spec)], ["run", str(spec), "--out", str(tmp_path / "D"), "--quiet"]):
        res = cli(args)
        assert res.exit_code == 2, res.output
        assert message in res.output and "robot.path" in res.output and str(spec) in res.output
        assert "Traceback" not in res.output
    assert not (tmp_path / "D").exists()


def _stands(xml: str | Path) -> None:
    model = mujoco.MjModel.from_xml_path(str(xml)) if isinstance(xml, Path) else mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stance"))
    h0 = float(data.qpos[2])
    for _ in range(int(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert data.qpos[2] > 0.6 * h0 and _up(data.qpos[3:7])[2] > 0.9, "the robot did not stand from its keyframe"


def test_the_a1_spec_runs_and_its_robot_stands_in_plain_mujoco_and_evaluates_in_pybullet(cli, tmp_path):
    """``specs/a1.toml`` at the smoke budget: an honest verdict, every variant inside the A1's scaled box, each
    variant's robot (as the family builds it, with the position actuators of ``robot.xml``) standing from its
    ``stance`` keyframe in plain MuJoCo; a feasible bundle evaluates in PyBullet."""
    from glamdring_core.pipeline.context import Context
    from glamdring_core.spec.loader import load_spec
    from glamdring_robot_quadruped.description import nominal_actuators
    from glamdring_robot_quadruped.morphology import Morphology

    out = tmp_path / "A"
    res = cli(["run", str(SPECS / "a1.toml"), "--preset", "smoke", "--out", str(out), "--workers", "1", "--quiet"])
    result = exit_matches_status(res.exit_code, out)
    assert result["spec"]["robot"]["family"] == "file" and result["spec"]["robot"]["path"].endswith("a1.urdf")
    family = Context.create(load_spec(SPECS / "a1.toml"), tmp_path / "ctx").family
    acts = nominal_actuators("default")
    for v in result["variants"]:  # the box is 0.6-1.5 x the A1's 0.2 m links
        lu, ll = v["link_lengths"]["upper"], v["link_lengths"]["lower"]
        assert 0.12 - 1e-9 <= lu <= 0.30 + 1e-9 and 0.12 - 1e-9 <= ll <= 0.30 + 1e-9
        m = Morphology(lu, ll)
        pd = family.tune_pd(m, 0.0, None, {j: acts[j].mass for j in family.joint_types})
        _stands(family.build(m, None, acts, 0.0, pd, family.stance(m).as_tuple()).to_mjcf(standalone=True))
    if result["status"] == "feasible":
        assert set(result["design"]["actuators"]) == {"hip_roll", "hip_pitch", "knee"}
        _stands(out / "robot.xml")
        res = cli(["evaluate", str(out), "--backend", "pybullet", "--json"])
        assert res.exit_code in (0, 3), res.output
        assert "velocity" in json.loads(res.output)


def _up(quat) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(quat, dtype=float))
    return m.reshape(3, 3)[:, 2]


def test_the_mini_cheetah_spec_runs_at_the_smoke_budget(cli, tmp_path):
    out = tmp_path / "M"
    res = cli(["run", str(SPECS / "mini_cheetah.toml"), "--preset", "smoke", "--out", str(out), "--workers", "1",
               "--quiet"])
    result = exit_matches_status(res.exit_code, out)
    assert result["spec"]["robot"]["path"].endswith("mini_cheetah.urdf")
