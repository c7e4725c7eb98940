"""The bundle outside glamdring: robot.xml stands in plain MuJoCo from its keyframe, and the deployable controller
(no torch, no stable-baselines3) walks it at the velocity ``glamdring evaluate`` reports."""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import numpy as np
import onnx
import pytest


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


@pytest.mark.timeout(600, func_only=True)  # bounds the fresh process too (subprocess.run ends it when stopped)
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
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    rolled = json.loads(out.stdout.strip().splitlines()[-1])
    assert rolled["upright"] == evaluated["upright"]
    assert abs(rolled["velocity"] - evaluated["velocity"]) <= 0.02 * abs(evaluated["velocity"]) + 1e-6


def test_render_writes_a_playable_video_and_a_gif_without_a_display(feasible_bundle, cli, tmp_path):
    import imageio.v2 as imageio

    for name, engine in (("gait.mp4", "auto"), ("gait.gif", "pybullet")):
        out = tmp_path / name
        res = cli(["render", str(feasible_bundle), "--out", str(out), "--seconds", "5", "--engine", engine, "--json"])
        assert res.exit_code == 0, res.output
        info = json.loads(res.output)
        assert out.stat().st_size > 10_000 and info["seconds"] >= 5.0
        reader = imageio.get_reader(out)
        frame = reader.get_data(10)
        assert frame.shape[0] > 100 and frame.std() > 5  # a picture, not a blank frame
        reader.close()


def test_render_rejects_an_unknown_video_format(feasible_bundle, cli, tmp_path):
    res = cli(["render", str(feasible_bundle), "--out", str(tmp_path / "x.avi")])
    assert res.exit_code == 2 and ".mp4 or .gif" in res.output


def test_gym_env_from_bundle_renders_and_walks_under_the_bundle_policy(feasible_bundle):
    import onnxruntime as ort

    from glamdring_core.gym_env import CPGQuadrupedEnv

    env = CPGQuadrupedEnv.from_bundle(feasible_bundle, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    sess = ort.InferenceSession(str(feasible_bundle / "policy.onnx"))
    x0 = env._venv.state.base_pos[0, 0]
    for _ in range(200):
        obs, _, terminated, _, _ = env.step(sess.run(["action"], {"obs": obs[None]})[0][0])
        assert not terminated
    assert env._venv.state.base_pos[0, 0] - x0 > 0.1
    frame = env.render()
    assert frame.shape == (360, 640, 3) and frame.dtype == np.uint8
    env.close()
