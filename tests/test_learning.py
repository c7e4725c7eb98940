"""The learning diagnostics, checkpoint selection and PPO recipe pieces of the gait learner."""

from __future__ import annotations

import json

import pytest

from glamdring_core.evaluation.rollouts import VariantMetrics
from glamdring_core.training.checkpoints import SelectionScore, score_checkpoint
from glamdring_core.training.group_training import LR_BOUNDS, AdaptiveLR
from glamdring_core.training.log import TrainingLog, plot_training


def test_training_log_counts_falls_per_update_and_per_variant(tmp_path):
    log = TrainingLog(2, window=8)
    for i in range(6):
        log.add_episode(i % 2, fell=(i % 2 == 0), seconds=2.0 + i, velocity=0.1 * i, power=5.0)
    g = log.end_update(4096, 1.5)
    assert g["fall_fraction"] == pytest.approx(0.5) and g["episode_seconds"] == pytest.approx(4.5)
    assert log.per_variant[0]["fall_fraction"][-1] == 1.0 and log.per_variant[1]["fall_fraction"][-1] == 0.0
    assert log.rows["episodes"] == [6]
    log.end_update(8192, 3.0)  # no new episode: the rolling window still answers
    assert log.rows["fall_fraction"] == [0.5, 0.5] and log.rows["episodes"] == [6, 0]
    path = log.write(tmp_path)
    d = json.loads(path.read_text())
    assert d["fall_fraction"] == [0.5, 0.5] and d["final_fall_fraction"] == pytest.approx(0.5)
    back = TrainingLog.from_dict(d, 2, up_to_timesteps=4096)  # resume from the first update's checkpoint
    assert back.rows["timesteps"] == [4096] and back.per_variant[1]["velocity"] == d["per_variant"][1]["velocity"][:1]
    assert plot_training(tmp_path / "training.png", d).stat().st_size > 1000


def test_empty_log_reports_null_not_zero():
    log = TrainingLog(4)
    g = log.end_update(100, 0.1)
    assert g["fall_fraction"] is None and log.last_fraction_mean() is None


def _metrics(v: float, upright: bool, power: float = 20.0) -> VariantMetrics:
    pts = {j: [[2.0, 5.0]] for j in ("hip_roll", "hip_pitch", "knee")}
    return VariantMetrics(velocity=v, upright=upright, upright_fraction=1.0 if upright else 0.5,
                          first_fall_time=None if upright else 3.0, actuator_power=(power,) * 12,
                          max_actuator_power=power, total_power=12 * power, cot=12 * power / (20 * 9.81 * max(v, 1e-3)),
                          total_mass=20.0, operating_points=pts, cpg={}, phases=[0.0] * 4, seconds=10.0)


def test_checkpoint_score_puts_feasible_variants_first():
    from glamdring_core.actuators import load_catalog

    cat = load_catalog("default")
    fast_but_fallen = [_metrics(1.0, False)] * 4
    slow_upright = [_metrics(0.1, True)] * 4
    two_feasible = [_metrics(0.6, True), _metrics(0.5, True), _metrics(0.1, True), _metrics(1.0, False)]
    hot = [_metrics(0.6, True, power=150.0)] * 4  # over P_max = 100 W: upright but infeasible
    s = {name: score_checkpoint(m, 0.3, 2.0, 100.0, cat, 0.15, "speed")
         for name, m in [("fallen", fast_but_fallen), ("slow", slow_upright), ("two", two_feasible), ("hot", hot)]}
    assert s["two"].feasible == 2 and s["hot"].feasible == 0 and s["slow"].feasible == 0
    assert s["two"] > s["hot"] > s["slow"] > s["fallen"]  # hot beats slow on the velocity tie-break
    assert s["two"].objective == pytest.approx(0.55)  # speed: mean velocity of the feasible ones
    cot = score_checkpoint(two_feasible, 0.3, 2.0, 100.0, cat, 0.15, "cot")
    assert cot.objective < 0  # minimised objectives are negated so that larger is better
    assert SelectionScore(1, 0, 0.0) > SelectionScore(0, 4, 9.0)


def test_adaptive_learning_rate_follows_the_kl_target():
    lr = AdaptiveLR(1e-3, desired_kl=0.01)
    lr.update(0.05)
    assert lr(1.0) == pytest.approx(1e-3 / 1.5)
    lr.update(0.001)
    lr.update(0.001)
    assert lr.value == pytest.approx(1e-3 * 1.5)
    lr.update(0.01)  # inside [target/2, 2·target]: unchanged
    assert lr.value == pytest.approx(1e-3 * 1.5)
    lr.update(float("nan"))
    assert lr.value == pytest.approx(1e-3 * 1.5)
    for _ in range(100):
        lr.update(1.0)
    assert lr.value == LR_BOUNDS[0]


def test_annealed_schedule_spans_several_learn_calls():
    """The CPU presets anneal the learning rate over the last 40 % of training. Training in several ``learn`` calls
    (prior rounds, benchmark chunks) must follow that one schedule, not restart or end it per call."""
    import attrs

    from glamdring_core.env.reward import Band
    from glamdring_core.env.vec_env import CPGVecEnv
    from glamdring_core.spec.presets import PRESETS
    from glamdring_core.training.group_training import AnnealedLR, make_ppo
    from glamdring_robot_quadruped.description import build_robot

    cfg = attrs.evolve(PRESETS["smoke"], n_envs=4, n_steps=32, batch_size=64, total_timesteps=1280,
                       lr_final_fraction=0.1)
    schedule = AnnealedLR(cfg.learning_rate, cfg.anneal_after, cfg.lr_final_fraction)
    assert schedule.anneals and schedule(1.0) == cfg.learning_rate and schedule(0.0) == pytest.approx(3e-5)
    model = make_ppo(CPGVecEnv([build_robot((0.3, 0.3))], cfg.n_envs, Band(0.3, 2.0, 100.0)), cfg, seed=0)
    model.schedule_timesteps = cfg.total_timesteps
    per_update = cfg.n_envs * cfg.n_steps
    model.learn(2 * per_update)
    model.learn(per_update, reset_num_timesteps=False)  # 3 of 10 updates: before the annealing starts
    assert model.policy.optimizer.param_groups[0]["lr"] == pytest.approx(cfg.learning_rate)
    model.learn(5 * per_update, reset_num_timesteps=False)  # the 8th update ran at 80 % of training
    assert model.policy.optimizer.param_groups[0]["lr"] == pytest.approx(schedule(1.0 - 0.8))
    model.schedule_timesteps = None  # SB3's own progress counts this call's end as the end of training
    model.learn(per_update, reset_num_timesteps=False)
    assert model.policy.optimizer.param_groups[0]["lr"] == pytest.approx(schedule(0.0))  # not schedule(0.1)
    model.env.close()


def test_group_training_writes_diagnostics_and_selects_a_checkpoint(tmp_path):
    """A smoke-sized group training: training.json with one fall fraction per update, training.png, and the
    final policy is the best evaluated checkpoint."""
    import attrs

    from glamdring_core import api
    from glamdring_core.bundle.policy_meta import read_policy_meta
    from glamdring_core.pipeline import synthesis
    from glamdring_core.training.group_training import BEST_WEIGHTS, train_group

    spec = api.resolve_spec(synthesis.Path(__file__).resolve().parents[1] / "specs" / "default.toml", preset="smoke")
    ctx = synthesis.Context.create(spec, tmp_path)
    bounds = synthesis.stage_bounds(ctx)
    variants = synthesis.stage_variants(ctx, bounds)
    job = synthesis.group_job(ctx, 0, variants, bounds)
    job = attrs.evolve(job, cfg=attrs.evolve(job.cfg, total_timesteps=8 * 512, select_every=2, select_after=0.0))
    out = train_group(job)
    log = json.loads((out / "training.json").read_text())
    n_updates = len(log["timesteps"])
    assert n_updates == 8 and len(log["fall_fraction"]) == n_updates
    assert len(log["per_variant"]) == 4 and all(len(v["velocity"]) == n_updates for v in log["per_variant"])
    assert [s["update"] for s in log["selection"]] == [2, 4, 6, 8]
    assert log["selected"] in log["selection"] and (out / BEST_WEIGHTS).exists() and (out / "training.png").exists()
    meta = read_policy_meta(out)
    assert meta["selected"]["timesteps"] == log["selected"]["timesteps"]
    best = max(log["selection"], key=lambda s: SelectionScore(*s["score"]))
    assert SelectionScore(*log["selected"]["score"]) == SelectionScore(*best["score"])


def test_a_continued_fine_tuning_runs_at_the_end_of_the_schedules():
    """``refine_schedule = "continue"``: the learning rate stays where its annealing ended (a tenth of it on the
    CPU presets) instead of starting again at the full rate."""
    import attrs

    from glamdring_core.env.reward import Band
    from glamdring_core.env.vec_env import CPGVecEnv
    from glamdring_core.spec.presets import PRESETS
    from glamdring_core.training.group_training import hold_schedules_at_end, make_ppo
    from glamdring_robot_quadruped.description import build_robot

    cfg = attrs.evolve(PRESETS["smoke"], n_envs=4, n_steps=32, batch_size=64, lr_final_fraction=0.1)
    model = make_ppo(CPGVecEnv([build_robot((0.3, 0.3))], cfg.n_envs, Band(0.3, 2.0, 100.0)), cfg, seed=0)
    hold_schedules_at_end(model, cfg)
    model.learn(cfg.n_envs * cfg.n_steps)  # the first update of the fine-tuning: SB3 would use the full rate
    assert model.policy.optimizer.param_groups[0]["lr"] == pytest.approx(0.1 * cfg.learning_rate)
    model.env.close()


@pytest.mark.parametrize("schedule", ["continue", "restart"])
def test_a_warm_started_fine_tuning_keeps_or_resets_the_return_statistics(tmp_path, schedule):
    """Refine's warm start with ``"continue"`` carries the group's return statistics (their count goes on from the
    group's); with ``"restart"`` they start from nothing, as in a fresh training."""
    import attrs

    from glamdring_core import api
    from glamdring_core.bundle.policy_meta import read_policy_meta
    from glamdring_core.pipeline import synthesis
    from glamdring_core.training.group_training import CHECKPOINT_META, train_group

    spec = api.resolve_spec(synthesis.Path(__file__).resolve().parents[1] / "specs" / "default.toml", preset="smoke")
    ctx = synthesis.Context.create(spec, tmp_path / "run")
    bounds = synthesis.stage_bounds(ctx)
    job = synthesis.group_job(ctx, 0, synthesis.stage_variants(ctx, bounds), bounds)
    job = attrs.evolve(job, cfg=attrs.evolve(job.cfg, total_timesteps=2 * 512, select_every=0))
    group = train_group(job)
    group_count = read_policy_meta(group, CHECKPOINT_META)["return_rms"]["count"]
    fine = attrs.evolve(job, out_dir=str(tmp_path / "fine"), cfg=attrs.evolve(job.cfg, refine_schedule=schedule))
    count = read_policy_meta(train_group(fine, warm_start=group, timesteps=512), CHECKPOINT_META)["return_rms"]["count"]
    if schedule == "continue":
        assert count == pytest.approx(group_count + 512, abs=1.0)
    else:
        assert count == pytest.approx(512, abs=1.0)


def test_reported_phase_offsets_are_circular_means():
    """A phase offset that hovers around ±π (−2.95 and +3.1 rad, alternating) is reported near π, not near 0 as an
    arithmetic mean would; the Hopf controller declares its ``phi`` angular."""
    import numpy as np

    from glamdring_controller_hopf.cpg import HopfCPG
    from glamdring_core.env.controller import ANGULAR_PARAMS
    from glamdring_core.evaluation.rollouts import time_mean

    samples = np.array([-2.95, 3.1] * 50)
    assert abs(float(time_mean(samples))) < 0.1
    circ = float(time_mean(samples, angular=True))
    assert abs(abs(circ) - np.pi) < 0.15
    assert float(time_mean(np.array([0.2, 0.4]), angular=True)) == pytest.approx(0.3, abs=1e-9)
    assert "phi" in getattr(HopfCPG, ANGULAR_PARAMS)
