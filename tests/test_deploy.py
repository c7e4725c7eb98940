"""The bundle outside glamdring: robot.xml stands in plain MuJoCo from its keyframe, and the deployable controller
(no torch, no stable-baselines3) walks it at the velocity ``glamdring evaluate`` reports."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import attrs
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


def _evaluated(cli, bundle) -> dict:
    res = cli(["evaluate", str(bundle), "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.output)["metrics"]


def _assert_agree(rolled: dict, evaluated: dict) -> None:
    """What docs/deploy.md promises: same upright flag and first fall, velocity and CoT within 2 %."""
    assert rolled["upright"] == evaluated["upright"]
    assert rolled["first_fall_time"] == evaluated["first_fall_time"]
    for key in ("velocity", "cot", "cot_mechanical", "mechanical_power"):
        assert (rolled[key] is None) == (evaluated[key] is None), key
        if evaluated[key] is not None:
            assert abs(rolled[key] - evaluated[key]) <= 0.02 * abs(evaluated[key]) + 1e-6, (key, rolled, evaluated)


@pytest.mark.timeout(600, func_only=True)  # bounds the fresh process too (subprocess.run ends it when stopped)
def test_deploy_controller_without_torch_matches_glamdring_evaluate(feasible_bundle, cli):
    """The smoke preset's bundle (which fine-tunes from the shipped prior): ``rollout()`` with its defaults measures
    the bundle's own evaluation window (here 0.5 s settling + 2 s), as ``glamdring evaluate`` without --seconds."""
    result = json.loads((feasible_bundle / "result.json").read_text())
    assert result["init"]["mode"] == "prior" and result["spec"]["training"]["eval_seconds"] == 2.0
    evaluated = _evaluated(cli, feasible_bundle)
    code = (
        "import json, sys\n"
        "from glamdring_core.bundle.deploy import Controller\n"
        f"c = Controller.from_bundle({str(feasible_bundle)!r})\n"
        f"r = c.rollout({str(feasible_bundle / 'robot.xml')!r})\n"
        "assert 'torch' not in sys.modules and 'stable_baselines3' not in sys.modules, 'torch/SB3 imported'\n"
        "print(json.dumps(r))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    rolled = json.loads(out.stdout.strip().splitlines()[-1])
    assert rolled["seconds"] == 2.0
    _assert_agree(rolled, evaluated)


def test_rollout_matches_evaluate_on_the_quick_presets_window(feasible_bundle, cli, tmp_path):
    """A quick-preset-like bundle without an 8-minute quick run: the smoke bundle re-signed with the quick preset's
    evaluation window (1 s settling + 10 s; its action settings are the smoke preset's already)."""
    from glamdring_core.bundle.deploy import Controller
    from glamdring_core.spec.presets import PRESETS

    quick, smoke = PRESETS["quick"], PRESETS["smoke"]
    assert (quick.action_mode, quick.physics_dt, quick.control_dt) == (smoke.action_mode, smoke.physics_dt,
                                                                       smoke.control_dt)
    bundle = tmp_path / "quick_like"
    shutil.copytree(feasible_bundle, bundle)
    result = json.loads((bundle / "result.json").read_text())
    result["spec"]["training"].update(eval_seconds=quick.eval_seconds, settle_seconds=quick.settle_seconds)
    (bundle / "result.json").write_text(json.dumps(result, indent=2))
    res = cli(["manifest", str(bundle), "--update"])
    assert res.exit_code == 0, res.output
    evaluated = _evaluated(cli, bundle)
    ctrl = Controller.from_bundle(bundle)
    assert (ctrl.eval_seconds, ctrl.settle_seconds) == (quick.eval_seconds, quick.settle_seconds)
    rolled = ctrl.rollout(bundle / "robot.xml")
    assert rolled["seconds"] == quick.eval_seconds
    _assert_agree(rolled, evaluated)


def test_rollout_matches_evaluate_on_a_bundle_trained_from_scratch(cli, tmp_path):
    """The other initialisation: a smoke synthesis with ``[training] init = "scratch"`` (no prior)."""
    from glamdring_core.bundle.deploy import Controller
    from tests.helpers import PERMISSIVE

    spec = tmp_path / "scratch.toml"
    spec.write_text(PERMISSIVE.format(k=4, seed=1) + 'init = "scratch"\n')
    out = tmp_path / "run"
    res = cli(["run", str(spec), "--out", str(out), "--workers", "1", "--quiet"])
    assert res.exit_code == 0, res.output
    assert json.loads((out / "result.json").read_text())["init"]["mode"] == "scratch"
    _assert_agree(Controller.from_bundle(out).rollout(out / "robot.xml"), _evaluated(cli, out))


def test_the_env_and_the_deploy_controller_build_one_controller(feasible_bundle):
    """One controller setup (observation.make_controller) and one default family name for every entry point."""
    import inspect

    from glamdring_core.bundle.deploy import Controller
    from glamdring_core.bundle.load import bundle_controller, load_result
    from glamdring_core.env.observation import DEFAULT_CONTROLLER, EnvConfig
    from glamdring_core.gym_env import CPGQuadrupedEnv

    ctrl = Controller.from_bundle(feasible_bundle)
    env = CPGQuadrupedEnv.from_bundle(feasible_bundle)
    cpg = env._venv.cpg
    assert type(cpg) is type(ctrl.cpg) and ctrl.action_mode == json.loads(
        (feasible_bundle / "policy.json").read_text())["action_mode"]
    cpg.reset(None, None)
    ctrl.reset()
    assert np.array_equal(cpg.observation(), ctrl.cpg.observation())
    for key, value in cpg.params().items():
        assert np.array_equal(value, ctrl.cpg.params()[key]), key
    assert np.array_equal(env._venv.stance_q, ctrl.stance_q)
    defaults = {inspect.signature(Controller).parameters["controller"].default,
                inspect.signature(CPGQuadrupedEnv).parameters["controller"].default, EnvConfig().controller}
    assert defaults == {DEFAULT_CONTROLLER}
    result = load_result(feasible_bundle)
    assert bundle_controller(result, {}) == result.spec["controller"]["name"]
    bare = attrs.evolve(result, spec={k: v for k, v in result.spec.items() if k != "controller"})
    assert bundle_controller(bare, {"controller": "hopf"}) == "hopf"
    assert bundle_controller(bare, {}) == DEFAULT_CONTROLLER
    env.close()


def test_render_writes_a_playable_video_and_a_gif_without_a_display(feasible_bundle, cli, tmp_path):
    import imageio.v2 as imageio

    for name, engine in (("gait.mp4", "auto"), ("gait.gif", "pybullet")):
        out = tmp_path / name
        res = cli(["render", str(feasible_bundle), "--out", str(out), "--seconds", "5", "--backend", engine, "--json"])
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
