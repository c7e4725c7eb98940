"""The bundle outside glamdring: robot.xml stands in plain MuJoCo from its keyframe, and the deployable controller
(no torch, no stable-baselines3) walks it at the velocity ``glamdring evaluate`` reports."""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import numpy as np
import onnx


def test_robot_xml_stands_from_its_stance_keyframe_in_plain_mujoco(feasible_bundle):
    result = json.loads((feasible_bundle / "result.json").read_text())
    model = mujoco.MjModel.from_xml_path(str(feasible_bundle / "robot.xml"))
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stance")
    assert key >= 0
    mujoco.mj_resetDataKeyframe(model, data, key)
    ctrl = model.key_ctrl[key].copy()
    heights = []
    for _ in range(int(2.0 / model.opt.timestep)):
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data)
        heights.append(data.qpos[2])
    stance = result["design"]["stance"]
    assert abs(min(heights) - stance["height"]) <= 0.1 * stance["height"]
    assert abs(max(heights) - stance["height"]) <= 0.1 * stance["height"]
    assert np.all(model.actuator_forcelimited == 1) and np.all(model.actuator_forcerange[:, 1] > 0)
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "track") >= 0 and model.nlight >= 1


def test_urdf_carries_the_chosen_motors_limits(feasible_bundle):
    text = (feasible_bundle / "robot.urdf").read_text()
    assert text.count("effort=") == 12 and text.count("velocity=") == 12


def test_onnx_metadata_describes_the_observation(feasible_bundle):
    meta = {p.key: json.loads(p.value) for p in onnx.load(str(feasible_bundle / "policy.onnx")).metadata_props}
    layout = meta["glamdring_observation_layout"]
    policy = json.loads((feasible_bundle / "policy.json").read_text())
    assert layout[-1]["start"] + layout[-1]["size"] == policy["obs_dim"]
    assert meta["glamdring_action_bounds"] == [-1.0, 1.0] and meta["glamdring_action_mode"] == policy["action_mode"]


def test_deploy_controller_without_torch_matches_glamdring_evaluate(feasible_bundle, cli):
    res = cli(["evaluate", str(feasible_bundle), "--seconds", "4", "--json"])
    assert res.exit_code == 0, res.output
    evaluated = json.loads(res.output)["metrics"]
    code = (
        "import json, sys\n"
        "from glamdring_core.deploy import Controller\n"
        f"c = Controller.from_bundle({str(feasible_bundle)!r})\n"
        f"r = c.rollout({str(feasible_bundle / 'robot.xml')!r}, seconds=4.0)\n"
        "assert 'torch' not in sys.modules and 'stable_baselines3' not in sys.modules, 'torch/SB3 imported'\n"
        "print(json.dumps(r))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    rolled = json.loads(out.stdout.strip().splitlines()[-1])
    assert rolled["upright"] == evaluated["upright"]
    assert abs(rolled["velocity"] - evaluated["velocity"]) <= 0.02 * abs(evaluated["velocity"]) + 1e-6
