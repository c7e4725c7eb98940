"""Randomised evaluation (:mod:`glamdring_core.verify.robustness`): pushes in both engines, the per-episode draws and the
``glamdring evaluate --randomize`` report."""

from __future__ import annotations

import json

import numpy as np
import pytest

from glamdring_core.extend import registry as plugins
from glamdring_core.sim.backend import SimConfig
from glamdring_robot_quadruped.description import build_robot


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
def test_a_push_changes_the_trunk_speed_by_its_delta_v_and_nothing_else(engine):
    robot = build_robot((0.3, 0.3))
    sim = plugins.registry("simulator").get(engine)([robot, robot], SimConfig(), 0)
    try:
        st = sim.reset()
        stance = np.tile(robot.q_stance(), (2, 1))
        for _ in range(50):
            st = sim.step(stance)
        q_before = st.q.copy()
        sim.push(np.array([True, False]), np.array([[0.5, 0.0, 0.0], [0.5, 0.0, 0.0]]))
        st = sim.step(stance)
        world_vx = st.base_lin_vel[:, 0]  # the trunk stands level: body x ≈ world x
        assert world_vx[0] == pytest.approx(0.5, abs=0.12)
        assert abs(world_vx[1]) < 0.05
        assert np.allclose(st.q, q_before, atol=0.05)  # the joints are not reset by the push
    finally:
        sim.close()


def test_an_episode_robot_carries_its_draws():
    from glamdring_core.verify.robustness import episode_robot

    robot = build_robot((0.3, 0.3), payload_mass=2.0)
    draw = {"trunk_mass_scale": 1.1, "payload_scale": 0.9, "motor_strength": 0.9, "pd_gain_scale": 1.05}
    r = episode_robot(robot, draw)
    assert r.body_mass == pytest.approx(1.1 * robot.body_mass) and r.payload_mass == pytest.approx(1.8)
    for j, a in robot.actuators.items():
        assert r.actuators[j].peak_torque == pytest.approx(0.9 * a.peak_torque)
        assert r.actuators[j].max_torque(0.0) == pytest.approx(0.9 * a.max_torque(0.0), rel=1e-6)
        assert r.kp[j] == pytest.approx(1.05 * robot.kp[j]) and r.kd[j] == pytest.approx(1.05 * robot.kd[j])


def test_evaluate_randomize_reports_the_success_rate_its_spread_and_the_ranges(cli, feasible_bundle):
    res = cli(["evaluate", str(feasible_bundle), "--randomize", "--episodes", "4", "--json"])
    assert res.exit_code == 0, res.output
    rob = json.loads(res.output)
    for key in ("success_rate", "velocity_p10", "velocity_median", "power_p90", "cot_median", "falls", "ranges"):
        assert key in rob
    assert rob["episodes"] == 4 and len(rob["runs"]) == 4
    assert rob["success_rate"] == pytest.approx(np.mean([r["success"] for r in rob["runs"]]))
    assert rob["velocity_p10"] <= rob["velocity_median"]
    assert {"friction", "trunk_mass_scale", "motor_strength", "pd_gain_scale", "latency_steps", "obs_noise",
            "push_speed"} <= set(rob["ranges"])
    lo, hi = rob["ranges"]["friction"]
    assert all(lo <= r["friction"] <= hi for r in rob["runs"])
    again = json.loads(cli(["evaluate", str(feasible_bundle), "--randomize", "--episodes", "4", "--json"]).output)
    assert again["runs"] == rob["runs"]  # the same seed draws the same episodes


def test_randomize_refuses_a_payload_or_window_of_its_own(cli, feasible_bundle):
    res = cli(["evaluate", str(feasible_bundle), "--randomize", "--payload", "3"])
    assert res.exit_code == 2 and "--payload" in res.output and "--randomize" in res.output


def test_a_randomised_training_env_pushes_delays_and_reweights_each_episode():
    from glamdring_core.env.observation import EnvConfig
    from glamdring_core.env.reward import Band
    from glamdring_core.env.vec_env import CPGVecEnv
    from glamdring_core.verify.robustness import RandomizationRanges

    robot = build_robot((0.3, 0.3))
    ranges = RandomizationRanges(push_interval=(0.2, 0.3))
    env = CPGVecEnv([robot], 4, Band(0.3, 2.0, 100.0), env=EnvConfig(randomization=ranges), seed=3)
    nominal = CPGVecEnv([robot], 4, Band(0.3, 2.0, 100.0), seed=3)
    try:
        obs, obs0 = env.reset(), nominal.reset()
        gain = env.sim.kp / nominal.sim.kp
        assert np.all((gain >= 0.9 - 1e-9) & (gain <= 1.1 + 1e-9)) and np.ptp(gain[:, 0]) > 0  # one factor per env
        assert np.allclose(gain, gain[:, :1])
        assert not np.allclose(obs, obs0)  # sensor noise on what the policy sees
        zero = np.zeros((4, env.action_dim))
        for _ in range(160):  # 1 s settling, then a push every 0.2–0.3 s
            env.step_async(zero)
            env.step_wait()
        assert env.disturbance.pushes.min() >= 1
        lat = env.disturbance.latency
        assert set(np.unique(lat)) <= {0, 1}
    finally:
        env.close()
        nominal.close()


def test_training_randomisation_is_a_training_switch_off_by_default(tmp_path):
    from glamdring_core.spec.loader import load_spec
    from glamdring_core.training.group_job import make_env

    for flag, expect in (("", None), ("randomize = true\n", "ranges")):
        p = tmp_path / f"s{len(flag)}.toml"
        p.write_text('[task]\nv_min = 0.3\n[training]\npreset = "smoke"\n' + flag)
        spec = load_spec(p)
        assert spec.training_config.randomize is (expect is not None)
    assert make_env  # the training env builder reads the switch (tests/test_learning.py trains through it)


def test_robust_feasibility_accepts_only_a_design_that_meets_the_spec_in_enough_randomised_episodes(cli, tmp_path):
    from tests.helpers import PERMISSIVE

    spec = tmp_path / "robust.toml"
    spec.write_text(PERMISSIVE.format(k=4, seed=0).replace('objective = "speed"', 'objective = "speed"\nrobustness = 1.0'))
    out = tmp_path / "run"
    res = cli(["run", str(spec), "--out", str(out), "--workers", "1", "--quiet"])
    assert res.exit_code in (0, 1), res.output
    result = json.loads((out / "result.json").read_text())
    gate = result["robustness_gate"]
    assert gate["required"] == 1.0 and gate["episodes"] == 4 and gate["checked"]
    for c in gate["checked"]:
        assert c["passed"] == (c["success_rate"] >= 1.0)
    if result["status"] == "feasible":
        assert result["robustness"]["success_rate"] >= 1.0
        assert gate["checked"][-1]["passed"] and gate["checked"][-1]["variant"] == result["design"]["variant"]
    else:
        assert not any(c["passed"] for c in gate["checked"])
        assert any("randomised episodes" in r and "task.robustness" in r for r in result["reasons"])
    assert "robust feasibility" in (out / "report.md").read_text()


def test_the_bundle_shows_its_randomised_episodes(feasible_bundle):
    result = json.loads((feasible_bundle / "result.json").read_text())
    assert result["robustness"]["episodes"] == len(result["robustness"]["runs"]) > 0
    assert (feasible_bundle / "robustness.png").stat().st_size > 10_000
    assert "robustness.png" in (feasible_bundle / "report.md").read_text()
    assert "randomised episodes" in (feasible_bundle / "report.html").read_text()
