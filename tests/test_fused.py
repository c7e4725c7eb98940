"""The fused (JIT) step against the numpy reference path on the same seeds (issue 17's equivalence test).

The MuJoCo backend's fused route does the reference arithmetic in the same order, so its states are compared
bit for bit. The controller, reward and observation kernels repeat numpy's summation orders (pairwise row sums,
``einsum``'s four-term order); those orders are numpy's on this machine's SIMD level, so the env-level comparisons
allow 1e-9 (they are bit-identical on the development machine, docs/performance.md).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("numba")

from glamdring_controller_hopf.cpg import HopfCPG
from glamdring_core.env.reward import Band, RewardConfig
from glamdring_core.env.vec_env import CPGVecEnv, EnvConfig
from glamdring_core.sim.backend import SimConfig
from glamdring_robot_quadruped.description import build_robot, nominal_actuators
from glamdring_robot_quadruped.morphology import Body, Morphology, stance_pose
from glamdring_robot_quadruped.pd import tune_pd
from glamdring_sim_mujoco.backend import MujocoBackend

BAND = Band(0.3, 2.0, 100.0)
STATE_FIELDS = ("q", "qd", "tau", "power", "base_pos", "base_quat", "base_lin_vel", "base_ang_vel",
                "projected_gravity", "base_height", "foot_contact", "trunk_contact", "fallen", "invalid")


def _robot(lu: float, ll: float):
    morph = Morphology(lu, ll)
    acts = nominal_actuators()
    gains = tune_pd(morph, 0.0, Body(), {j: a.mass for j, a in acts.items()})
    return build_robot(morph, Body(), acts, 0.0, pd=gains, stance=tuple(stance_pose(morph)))


@pytest.fixture(scope="module")
def robots():
    return [_robot(0.3, 0.3), _robot(0.2, 0.25), _robot(0.45, 0.4)]


def test_backend_fused_route_is_bit_identical_to_loop(robots):
    """PD + envelope + mj_step + read-back: every state array equal bit for bit over 300 random-target steps,
    including a NaN target row (replaced by the stance) and resets of fallen envs."""
    pair = [MujocoBackend(robots * 2, SimConfig(), seed=3, route=r) for r in ("fused", "loop")]
    for b in pair:
        b.reset(noise=0.05, rng=np.random.default_rng(1))
    rng = np.random.default_rng(0)
    stance = pair[1].q_stance
    for t in range(300):
        qt = stance + rng.normal(0.0, 0.4, stance.shape)
        if t == 50:
            qt[2] = np.nan
        fused, loop = (b.step(qt) for b in pair)
        for name in STATE_FIELDS:
            assert np.array_equal(getattr(fused, name), getattr(loop, name)), (t, name)
        if loop.fallen.any():
            for b in pair:
                b.reset(mask=loop.fallen.copy(), noise=0.05, rng=np.random.default_rng(t))
    assert pair[0].invalid_count == pair[1].invalid_count >= 1


@pytest.mark.parametrize("mode", ["increment", "target"])
def test_controller_kernel_matches_numpy(mode):
    """Hopf CPG step and observation: the kernel equals the numpy path over 500 steps with resets."""
    n = 8
    stance = np.tile([0.0, 0.6, -1.2], (n, 1))
    low, high = np.tile([-0.5, -1.5, -2.6], (n, 1)), np.tile([0.5, 1.5, -0.3], (n, 1))
    fused, ref = (HopfCPG(n, stance, low, high, action_mode=mode) for _ in range(2))
    ref.fused = False
    assert fused.fused
    for c in (fused, ref):
        c.reset(rng=np.random.default_rng(5))
    rng = np.random.default_rng(1)
    for t in range(500):
        a = rng.normal(0.0, 0.8, (n, 14))
        np.testing.assert_allclose(fused.step(a), ref.step(a), rtol=0, atol=1e-9)
        np.testing.assert_allclose(fused.observation(), ref.observation(), rtol=0, atol=1e-6)
        np.testing.assert_allclose(fused.packed_params(), ref.packed_params(), rtol=0, atol=1e-9)
        if t % 100 == 99:
            mask = rng.random(n) < 0.5
            for c in (fused, ref):
                c.reset(mask, np.random.default_rng(t))
    with pytest.raises(ValueError, match="NaN"):
        fused.step(np.full((n, 14), np.nan))


@pytest.mark.parametrize(("mode", "velocity_reward"), [("target", "ramp"), ("increment", "band")])
def test_env_fused_matches_numpy(robots, mode, velocity_reward):
    """CPGVecEnv(fused=True) against CPGVecEnv(fused=False): observations, rewards, every reward term, dones and
    the episode infos over 400 steps of 1 s episodes (so resets, time-outs and falls all happen)."""
    reward = RewardConfig(velocity_reward=velocity_reward, w_increment=0.1)
    env_cfg = EnvConfig(episode_seconds=1.0, action_mode=mode)
    fused, ref = (CPGVecEnv(robots, 9, BAND, reward=reward, env=env_cfg, seed=4, fused=f) for f in (True, False))
    assert fused.fused and fused.sim.route == "fused" and fused.cpg.fused
    assert not ref.fused and ref.sim.route == "loop" and not ref.cpg.fused
    np.testing.assert_array_equal(fused.reset(), ref.reset())
    rng = np.random.default_rng(0)
    dones = 0
    for t in range(400):
        for e in (fused, ref):
            e.lambda_v = e.lambda_p = min(1.0, t / 200)
        a = rng.normal(0.0, 0.7, (9, 14)).astype(np.float32)
        (o1, r1, d1, i1), (o2, r2, d2, i2) = fused.step(a), ref.step(a)
        np.testing.assert_allclose(o1, o2, rtol=0, atol=1e-6)
        np.testing.assert_allclose(r1, r2, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(d1, d2)
        assert list(fused.last_terms) == list(ref.last_terms)
        for k in ref.last_terms:
            np.testing.assert_allclose(fused.last_terms[k], ref.last_terms[k], rtol=0, atol=1e-9, err_msg=k)
        for x, y in zip(i1, i2, strict=True):
            assert x.keys() == y.keys()
            if "episode" in x:
                assert x["episode"]["l"] == y["episode"]["l"] and x["episode_fell"] == y["episode_fell"]
                assert x["episode_velocity"] == pytest.approx(y["episode_velocity"], abs=1e-9)
        dones += int(d1.sum())
    assert dones >= 9 * 3


def test_fused_env_and_lean_rollouts_train_the_same_policy(robots):
    """Two PPO updates on the fused env with the lean rollout loop (glamdring_core.training.collect) and on the numpy env
    with SB3's own loop, from the same seed: the same rollout buffer and the same weights."""
    from glamdring_core.spec.presets import PRESETS
    from glamdring_core.training.group_training import make_ppo, wrap_for_training

    cfg = PRESETS["smoke"]
    runs = []
    for fast in (True, False):
        env = wrap_for_training(CPGVecEnv(robots[:2], 8, BAND, seed=2, fused=fast), cfg)
        model = make_ppo(env, cfg, seed=7)
        model.lean_rollouts = fast
        model.learn(2 * cfg.n_steps * 8)
        buf = model.rollout_buffer
        runs.append(({k: v.detach().clone() for k, v in model.policy.state_dict().items()},
                     {k: getattr(buf, k).copy() for k in ("observations", "actions", "rewards", "values", "log_probs",
                                                          "returns", "advantages", "episode_starts")}))
        env.close()
    (w_fast, b_fast), (w_ref, b_ref) = runs
    for k in b_ref:
        np.testing.assert_allclose(b_fast[k], b_ref[k], rtol=0, atol=1e-5, err_msg=k)
    for k in w_ref:
        np.testing.assert_allclose(w_fast[k].numpy(), w_ref[k].numpy(), rtol=0, atol=1e-6, err_msg=k)


def test_the_run_s_workers_cache_the_kernels_inside_the_run_directory(tmp_path, monkeypatch):
    """``numba_cache`` points ``NUMBA_CACHE_DIR`` into the run directory for the run's duration (the spawned
    workers read it when they import the kernels), restores what was there, and leaves it alone when off; a
    process started with it caches the kernels there."""
    import os
    import subprocess
    import sys

    from glamdring_core.pipeline.synthesis import NUMBA_CACHE, numba_cache

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    with numba_cache(tmp_path):
        assert os.environ["NUMBA_CACHE_DIR"] == str((tmp_path / NUMBA_CACHE).resolve())
        code = ("import numpy as np; from glamdring_core.env import fused_step as f; "
                "assert f.CACHE; print(f._max0(np.float64(-1.0)))")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=dict(os.environ),
                             timeout=120)
        assert out.returncode == 0, out.stderr
    assert "NUMBA_CACHE_DIR" not in os.environ
    assert any((tmp_path / NUMBA_CACHE).rglob("*.nbi")), "the worker cached its compiled kernel in the run directory"
    monkeypatch.setenv("NUMBA_CACHE_DIR", "/elsewhere")
    with numba_cache(tmp_path / "other", enabled=False):
        assert os.environ["NUMBA_CACHE_DIR"] == "/elsewhere"
    with numba_cache(tmp_path / "third"):
        pass
    assert os.environ["NUMBA_CACHE_DIR"] == "/elsewhere"
