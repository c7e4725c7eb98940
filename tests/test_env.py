"""The batched CPG env and its single-robot gymnasium twin."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from glamdring_core.env.reward import Band, RewardConfig
from glamdring_core.env.vec_env import CPGVecEnv, EnvConfig
from glamdring_robot_quadruped.description import build_robot

BAND = Band(0.3, 2.0, 100.0)


@pytest.fixture(scope="module")
def robots():
    return [build_robot((0.2, 0.24)), build_robot((0.35, 0.33)), build_robot((0.5, 0.45))]


def test_observation_layout_matches_the_paper_list(robots):
    env = CPGVecEnv(robots, 6, BAND)
    obs = env.reset()
    # oscillator state 8 + cos/sin of 6 phases 12 + 8 other CPG params + q 12 + q̇ 12 + v 3 + ω 3 + gravity 3
    # + previous action 14 + link lengths 2
    assert obs.shape == (6, 8 + 12 + 8 + 12 + 12 + 3 + 3 + 3 + 14 + 2) and obs.dtype == np.float32
    assert env.action_space.shape == (14,)
    # round-robin: env i simulates variant i % 3; link-length features differ between variants
    assert list(env.variant_of_env) == [0, 1, 2, 0, 1, 2]
    np.testing.assert_array_equal(obs[0, -2:], obs[3, -2:])
    assert not np.allclose(obs[0, -2:], obs[1, -2:])
    # projected gravity slot reads upright at reset
    g = obs[:, 28 + 24 + 6: 28 + 24 + 9]
    np.testing.assert_allclose(g[:, 2], -1.0, atol=1e-6)
    env.close()


def test_zero_increment_cpg_keeps_every_body_up_and_stepping(robots):
    env = CPGVecEnv(robots, 3, BAND, env=EnvConfig(episode_seconds=20.0, init_joint_noise=0.0))
    env.reset()
    x0 = env.state.base_pos[:, 0].copy()
    for _ in range(400):
        env.step_async(np.zeros((3, 14)))
        _, _, dones, _ = env.step_wait()
        assert not dones.any()
    dx = env.state.base_pos[:, 0] - x0
    assert np.all(dx > 0.0)  # a forward stepping trot (0.05–0.1 m/s, docs/cpg.md)
    env.close()


def test_auto_reset_stores_terminal_observation(robots):
    env = CPGVecEnv(robots[:1], 2, BAND, env=EnvConfig(episode_seconds=0.05))
    env.reset()
    for _ in range(5):
        env.step_async(np.zeros((2, 14)))
        obs, rew, dones, infos = env.step_wait()
    assert dones.all()
    for info in infos:
        assert info["terminal_observation"].shape == obs.shape[1:]
        assert info["TimeLimit.truncated"] is True and info["episode"]["l"] == 5
    env.close()


def test_reward_terms_and_fall_penalty(robots):
    cfg = RewardConfig()
    env = CPGVecEnv(robots[:1], 1, BAND, reward=cfg)
    env.reset()
    env.step_async(np.zeros((1, 14)))
    _, rew, _, _ = env.step_wait()
    terms = env.last_terms
    assert {"reward_vel", "reward_power", "reward_effort", "reward_smooth", "reward_fall",
            "reward_velocity_violation", "reward_power_violation"} <= set(terms)
    assert rew[0] == pytest.approx(sum(float(v[0]) for v in terms.values()), rel=1e-5)
    from glamdring_core.env.reward import compute_reward

    kw = dict(v_forward=np.array([1.0]), v_forward_avg=np.array([1.0]), v_lateral=np.zeros(1), yaw_rate=np.zeros(1),
              projected_gravity=np.array([[0, 0, -1.0]]), power=np.zeros((1, 12)), power_avg=np.zeros((1, 12)),
              tau_rel=np.zeros((1, 12)), action=np.zeros((1, 14)), prev_action=np.zeros((1, 14)), lambda_v=1.0, lambda_p=1.0)
    up, _ = compute_reward(cfg, BAND, fallen=np.array([False]), **kw)
    down, _ = compute_reward(cfg, BAND, fallen=np.array([True]), **kw)
    assert up[0] == pytest.approx(1.0 + cfg.alive_bonus) and down[0] == pytest.approx(1.0 - cfg.fall_penalty)
    slow, t = compute_reward(cfg, BAND, fallen=np.array([False]), **{**kw, "v_forward_avg": np.array([0.1])})
    assert t["reward_velocity_violation"][0] == pytest.approx(-0.2)
    env.close()


def test_ramp_velocity_reward_keeps_paying_up_to_the_target():
    """Defect 4 of the learning issue: the old band reward was flat from 0.35 to 0.85 m/s, so a policy had no
    reason to walk faster than v_min. The ramp pays in proportion up to v_target = v_min + 0.6 m/s."""
    from glamdring_core.env.reward import compute_reward

    def r_vel(cfg, v):
        n = len(v)
        _, t = compute_reward(cfg, BAND, v_forward=np.asarray(v), v_forward_avg=np.asarray(v), v_lateral=np.zeros(n),
                              yaw_rate=np.zeros(n), projected_gravity=np.tile([0, 0, -1.0], (n, 1)),
                              power=np.zeros((n, 12)), power_avg=np.zeros((n, 12)), tau_rel=np.zeros((n, 12)),
                              action=np.zeros((n, 14)), prev_action=np.zeros((n, 14)), fallen=np.zeros(n, bool),
                              lambda_v=0.0, lambda_p=0.0)
        return t["reward_vel"]

    speeds = [0.0, 0.2, 0.35, 0.5, 0.7, 0.9, 1.2]
    ramp = r_vel(RewardConfig(), speeds)
    assert BAND.target_velocity(RewardConfig()) == pytest.approx(0.9)
    assert np.all(np.diff(ramp) >= 0) and ramp[0] == 0.0 and ramp[3] == pytest.approx(0.5 / 0.9)
    assert ramp[-2] == ramp[-1] == pytest.approx(1.0)
    assert r_vel(RewardConfig(), [3.0])[0] < 0.01  # far above the band: nothing
    band = r_vel(RewardConfig(velocity_reward="band"), speeds)
    assert band[2] == band[3] == band[4] == pytest.approx(1.0)  # the old mode: flat from 0.35 m/s


def test_gymnasium_env_passes_both_checkers():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("glamdring/CPGQuadruped-v0", l_upper=0.3, l_lower=0.28)
    check_env(env.unwrapped)
    sb3_check_env(env.unwrapped)
    obs, _ = env.reset(seed=3)
    obs2, r, term, trunc, info = env.step(env.action_space.sample())
    assert obs2.shape == obs.shape and isinstance(r, float) and "reward_vel" in info
    env.close()


def test_ppo_trains_through_reward_normalisation_and_leaves_no_temp_folders(robots, tmp_path, monkeypatch):
    import tempfile

    from stable_baselines3.common.vec_env import VecNormalize

    from glamdring_core.spec.presets import PRESETS
    from glamdring_core.training.callbacks import training_callbacks
    from glamdring_core.training.policy_files import _return_stats, restore_return_stats
    from glamdring_core.training.ppo import make_ppo, wrap_for_training

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where SB3 would put its /tmp/SB3-<date> folders
    cfg = PRESETS["smoke"]
    assert cfg.normalize_reward
    env = wrap_for_training(CPGVecEnv(robots[:2], 4, BAND), cfg)
    assert isinstance(env, VecNormalize) and not env.norm_obs and env.norm_reward
    from glamdring_core.training.group_training import GroupJob
    from glamdring_core.training.log import TrainingLog

    model = make_ppo(env, cfg, seed=0)
    job = GroupJob(0, tuple(robots[:2]), BAND, cfg, RewardConfig(), str(tmp_path / "g"), 0, progress=False)
    log = TrainingLog(2)
    model.learn(4 * cfg.n_steps, callback=training_callbacks(job, 4 * cfg.n_steps, log, None, False))
    assert len(log.rows["fall_fraction"]) == len(log.rows["timesteps"]) >= 1
    assert env.unwrapped.lambda_v > 0.0  # the constraint ramp reached the inner env through the wrapper
    stats = _return_stats(env)["return_rms"]
    assert stats["count"] > 1 and stats["var"] > 0
    fresh = wrap_for_training(CPGVecEnv(robots[:2], 4, BAND), cfg)
    restore_return_stats(fresh, {"return_rms": stats})
    assert fresh.ret_rms.count == stats["count"] and float(fresh.ret_rms.var) == stats["var"]
    assert not list(tmp_path.glob("SB3-*"))


@pytest.mark.timeout(300)  # bounds the fresh process too (subprocess.run ends it when the test is stopped)
def test_importing_glamdring_core_registers_the_gym_env_in_a_fresh_process():
    import subprocess
    import sys

    code = "import glamdring_core, gymnasium as g; e = g.make('glamdring/CPGQuadruped-v0'); print(e.reset(seed=0)[0].shape)"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0 and "(77,)" in res.stdout, res.stderr
