"""Shared measurements of the benchmark suite (``run.py``, ``bench_training.py``).

Every throughput goes through :func:`rate` (one timing helper); every function returns plain numbers so the
scripts can print them as a table or as JSON. Work units: a *control step* is one env step (10 ms), a *physics
step* is one engine step (5 ms), so physics = control × substeps.
"""

from __future__ import annotations

import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from glamdring_core.env.reward import Band
from glamdring_core.sim.backend import SimConfig

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SPEC = ROOT / "specs" / "default.toml"
DEFAULT_LINKS = (0.3, 0.3)
"""The default robot of the suite (m): the gym env's default body, in the middle of the default link box."""
BAND = Band(0.3, 2.0, 100.0)
"""The default spec's band (m/s) and per-actuator power budget (W)."""
WALK_SPEED = 0.3
"""Time-to-walk threshold (m/s): the default spec's v_min (issue 9)."""
QUALITY_SPEED = 0.5
"""Time-to-quality threshold (m/s): the learning issue's bar."""
QUALITY_VARIANTS = 3
"""Time-to-quality: how many of group 0's four variants must be upright at ≥ :data:`QUALITY_SPEED`."""


def rate(work: float, fn: Callable[[], Any]) -> float:
    """``work / seconds`` of one call of ``fn`` (the only timing helper of the suite)."""
    t = time.perf_counter()
    fn()
    return work / (time.perf_counter() - t)


def default_robot(links: tuple[float, float] = DEFAULT_LINKS):
    """The robot of ``CPGQuadrupedEnv(l_upper, l_lower)``: nominal actuators, tuned PD, analytic stance."""
    from glamdring_robot_quadruped.description import build_robot, nominal_actuators
    from glamdring_robot_quadruped.morphology import Body, Morphology, stance_pose
    from glamdring_robot_quadruped.pd import tune_pd

    morph = Morphology(*links)
    acts = nominal_actuators()
    gains = tune_pd(morph, 0.0, Body(), {j: a.mass for j, a in acts.items()})
    return build_robot(morph, Body(), acts, 0.0, pd=gains, stance=tuple(stance_pose(morph)))


def _repeat(step: Callable[[], Any], n: int) -> Callable[[], None]:
    """A closure calling ``step`` ``n`` times."""

    def run() -> None:
        for _ in range(n):
            step()

    return run


def raw_physics(robot, steps: int, cfg: SimConfig = SimConfig()) -> dict[str, float]:
    """Physics steps/s of one robot in a bare engine loop (no PD, no readouts), per engine: ``mj_step`` on one
    ``MjData``; ``stepSimulation`` of a one-robot PyBullet world."""
    from glamdring_sim_pybullet.backend import PybulletBackend, pb  # pb imported without its stdout banner

    out = {"mujoco": raw_mujoco(robot, steps, cfg)}
    b = PybulletBackend([robot], cfg)
    out["pybullet"] = rate(steps, _repeat(lambda: pb.stepSimulation(physicsClientId=b.cid), steps))
    b.close()
    return out


def drive(env, steps: int, seed: int = 0) -> Callable[[], None]:
    """A closure stepping ``env`` ``steps`` times with uniform random actions in [−1, 1] (auto-resets included)."""
    actions = iter(np.random.default_rng(seed).uniform(-1, 1, (steps, env.num_envs, env.action_space.shape[0])))
    return _repeat(lambda: env.step(next(actions)), steps)


def env_collection(robot, n_envs: int, steps: int, cfg: SimConfig = SimConfig()) -> dict[str, float]:
    """Control and physics steps/s (summed over envs) of a :class:`CPGVecEnv` of ``n_envs`` under random actions."""
    from glamdring_core.env.vec_env import CPGVecEnv

    env = CPGVecEnv([robot], n_envs, BAND, sim=cfg)
    env.reset()
    drive(env, 5)()  # warm-up: first-step allocations
    control = rate(n_envs * steps, drive(env, steps))
    env.close()
    return {"control": control, "physics": control * cfg.substeps}


def raw_mujoco(robot, steps: int, cfg: SimConfig = SimConfig()) -> float:
    """Physics steps/s of the bare ``mj_step`` loop on one ``MjData`` (row 1's MuJoCo number alone)."""
    import mujoco

    from glamdring_sim_mujoco.backend import compile_model

    m = compile_model(robot, cfg)
    d = mujoco.MjData(m)
    return rate(steps, _repeat(lambda: mujoco.mj_step(m, d), steps))


def env_over_raw(robot, n_envs: int, steps: int, raw_steps: int, repeats: int,
                 cfg: SimConfig = SimConfig()) -> dict[str, Any]:
    """``repeats`` interleaved pairs (bare ``mj_step`` loop, then :func:`env_collection`): the median of the
    per-pair ratios env physics/raw physics, so a burst of load on a shared machine moves one pair, not the row."""
    pairs = []
    for _ in range(repeats):
        raw = raw_mujoco(robot, raw_steps, cfg)
        env = env_collection(robot, n_envs, steps, cfg)
        pairs.append({"raw": raw, **env, "over_raw": env["physics"] / raw})
    mid = sorted(pairs, key=lambda p: p["over_raw"])[len(pairs) // 2]
    return {**mid, "pairs": [round(p["over_raw"], 3) for p in pairs]}


def naive_env(n_envs: int, fused: bool = False):
    """The naive baseline: SB3 ``DummyVecEnv`` over ``n_envs`` single-robot ``CPGQuadrupedEnv`` gym envs, each on
    the numpy reference path (``fused=False``: the per-robot code a user writes without glamdring's batching) or on
    the fused path (``fused=True``, reported alongside)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from glamdring_core.gym_env import CPGQuadrupedEnv

    return DummyVecEnv([lambda: CPGQuadrupedEnv(*DEFAULT_LINKS, fused=fused) for _ in range(n_envs)])


def ppo_rate(env, cfg, updates: int, seed: int = 0) -> float:
    """End-to-end env-steps/s of SB3 PPO (``make_ppo`` over ``env`` wrapped as training wraps it, e.g. reward
    normalisation) over ``updates`` updates after one warm-up update."""
    from glamdring_core.training.ppo import make_ppo, set_torch_threads, wrap_for_training

    set_torch_threads(cfg.torch_threads)
    env = wrap_for_training(env, cfg)
    model = make_ppo(env, cfg, seed)
    per_update = cfg.n_steps * env.num_envs
    model.learn(per_update)
    r = rate(updates * per_update, lambda: model.learn(updates * per_update, reset_num_timesteps=False))
    env.close()
    return r


def ppo_split(cfg, updates: int, raw_steps: int = 100_000) -> dict[str, float]:
    """Where PPO's time goes per env-step (µs): the env's ``step_wait``, the update (``train``) and the rest of the
    collection (policy forward, tensors, buffer, reward normalisation), over ``updates`` updates after a warm-up one;
    with the end-to-end rate and its ratio to the raw control-step rate measured just before."""
    from glamdring_core.env.vec_env import CPGVecEnv
    from glamdring_core.training.ppo import make_ppo, set_torch_threads, wrap_for_training

    robot = default_robot()
    raw_control = raw_mujoco(robot, raw_steps) / SimConfig().substeps
    set_torch_threads(cfg.torch_threads)
    env = CPGVecEnv([robot], cfg.n_envs, BAND)
    model = make_ppo(wrap_for_training(env, cfg), cfg, 0)
    spent = {"env": 0.0, "update": 0.0}

    def timed(key: str, fn: Callable[[], Any]) -> Callable[[], Any]:
        def run() -> Any:
            t = time.perf_counter()
            out = fn()
            spent[key] += time.perf_counter() - t
            return out
        return run

    env.step_wait = timed("env", env.step_wait)  # type: ignore[method-assign]
    model.train = timed("update", model.train)  # type: ignore[method-assign]
    per_update = cfg.n_steps * cfg.n_envs
    model.learn(per_update)
    spent.update(env=0.0, update=0.0)
    n = updates * per_update
    t = time.perf_counter()
    model.learn(n, reset_num_timesteps=False)
    total = time.perf_counter() - t
    env.close()
    us = 1e6 / n
    return {"env_us": spent["env"] * us, "update_us": spent["update"] * us,
            "other_us": (total - spent["env"] - spent["update"]) * us, "total_us": total * us, "rate": n / total,
            "over_raw_control": n / total / raw_control}


def ppo_pair(cfg, updates: int, raw_steps: int = 100_000) -> dict[str, float]:
    """PPO env-steps/s over the batched :class:`CPGVecEnv` and over the naive ``DummyVecEnv`` (same config, n_envs),
    and the raw control-step rate (bare ``mj_step`` loop / substeps, the mean of one measurement just before and one
    just after the batched run) with ``over_raw_control`` = batched / raw control rate."""
    from glamdring_core.env.vec_env import CPGVecEnv

    robot = default_robot()
    raw_before = raw_mujoco(robot, raw_steps)
    batched = ppo_rate(CPGVecEnv([robot], cfg.n_envs, BAND), cfg, updates)
    raw_control = (raw_before + raw_mujoco(robot, raw_steps)) / 2 / SimConfig().substeps
    naive = ppo_rate(naive_env(cfg.n_envs), cfg, updates)
    naive_fused = ppo_rate(naive_env(cfg.n_envs, fused=True), cfg, updates)
    return {"batched": batched, "naive": naive, "ratio": batched / naive, "naive_fused": naive_fused,
            "ratio_fused": batched / naive_fused, "raw_control": raw_control, "over_raw_control": batched / raw_control}


def spec_group(spec, group: int, out: Path):
    """``(ctx, variants, job)`` of group ``group`` of a resolved ``spec``, as synthesis builds them (bounds and
    variants written under ``out``)."""
    from glamdring_core.pipeline.context import Context
    from glamdring_core.pipeline.synthesis import group_job, stage_bounds, stage_variants

    ctx = Context.create(spec, out)
    bounds = stage_bounds(ctx)
    variants = stage_variants(ctx, bounds)
    return ctx, variants, group_job(ctx, group, variants, bounds)


def default_group_job(preset: str, out: Path):
    """Group 0 of the default spec at ``preset`` (K = the preset's K, groups of 4), as synthesis builds it."""
    from glamdring_core import api

    return spec_group(api.resolve_spec(DEFAULT_SPEC, preset=preset), 0, out)[2]


def time_to(budget_s: float, criterion: Callable[[list], bool], chunk_updates: int = 5, preset: str = "quick",
            rollouts: list | None = None) -> dict[str, Any]:
    """Train group 0 of the default spec in chunks of PPO updates; after each chunk run the deterministic evaluation
    (``evaluate_variants``) and stop once ``criterion(metrics)`` holds, or at ``budget_s``.

    ``seconds`` counts PPO training wall time only (evaluations excluded); ``None`` if not reached.
    """
    from glamdring_core.evaluation.rollouts import evaluate_variants
    from glamdring_core.training.callbacks import training_callbacks
    from glamdring_core.training.group_job import make_env
    from glamdring_core.training.log import TrainingLog
    from glamdring_core.training.ppo import make_ppo, set_torch_threads, wrap_for_training

    with tempfile.TemporaryDirectory() as tmp:
        job = default_group_job(preset, Path(tmp))
        cfg = job.cfg
        set_torch_threads(cfg.torch_threads)
        env = wrap_for_training(make_env(job), cfg)
        model = make_ppo(env, cfg, job.seed)
        chunk = chunk_updates * cfg.n_steps * cfg.n_envs
        log = TrainingLog(len(job.robots))
        train_s, curve, reached, started = 0.0, [], None, time.perf_counter()
        while reached is None and time.perf_counter() - started < budget_s:
            callbacks = training_callbacks(job, cfg.total_timesteps, log, None, False)
            train_s += chunk / rate(chunk, lambda cbs=callbacks: model.learn(chunk, callback=cbs, reset_num_timesteps=False))
            metrics = evaluate_variants(list(job.robots), model, job.band, eval_seconds=cfg.eval_seconds,
                                        settle_seconds=cfg.settle_seconds, bounds=job.bounds, seed=job.seed,
                                        physics_dt=cfg.physics_dt, control_dt=cfg.control_dt,
                                        action_mode=cfg.action_mode)
            curve.append({"train_s": round(train_s, 1), "timesteps": int(model.num_timesteps),
                          "velocities": [round(m.velocity, 3) for m in metrics], "upright": [m.upright for m in metrics],
                          "fall_fraction": log.rows["fall_fraction"][-1]})
            if criterion(metrics):
                reached = train_s
        env.close()
    return {"seconds": reached, "wall_s": time.perf_counter() - started, "timesteps": int(model.num_timesteps),
            "curve": curve}


def time_to_walk(budget_s: float, chunk_updates: int = 5, preset: str = "quick") -> dict[str, Any]:
    """Training seconds until one variant of group 0 is upright for the evaluation at v̄ ≥ :data:`WALK_SPEED`."""
    return time_to(budget_s, lambda ms: any(m.upright and m.velocity >= WALK_SPEED for m in ms), chunk_updates, preset)


def time_to_quality(budget_s: float, chunk_updates: int = 10, preset: str = "quick") -> dict[str, Any]:
    """Training seconds until :data:`QUALITY_VARIANTS` of group 0's four variants are upright for the 10 s
    evaluation at v̄ ≥ :data:`QUALITY_SPEED` (the learning issue's bar)."""
    return time_to(budget_s, lambda ms: sum(m.upright and m.velocity >= QUALITY_SPEED for m in ms) >= QUALITY_VARIANTS,
                   chunk_updates, preset)


RSS_WRAPPER = ("import resource, subprocess, sys; rc = subprocess.call(sys.argv[1:], stdout=subprocess.DEVNULL); "
               "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(rc)")
"""Runs a command and prints its peak RSS (KiB). A lean wrapper because a child's ``ru_maxrss`` starts at the
high-water mark of the process that forked it (Linux carries it across exec): measured directly from this
benchmark process (~500 MB with torch loaded) every run would read ≥ 500 MB."""


def _measured(cmd: list[str]) -> tuple[float, float, int, str]:
    """Run ``cmd`` under :data:`RSS_WRAPPER`: (wall s, peak RSS MB, exit code, stderr tail)."""
    with tempfile.TemporaryFile() as err:
        t = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", RSS_WRAPPER, *cmd], stdout=subprocess.PIPE, stderr=err)
        wall = time.perf_counter() - t
        err.seek(0)
        message = err.read().decode(errors="replace")[-2000:]
    return wall, int(proc.stdout.split()[-1]) / 1024, proc.returncode, message


def _spec_with_overrides(directory: str, overrides: dict[str, Any] | None) -> str:
    """The default spec, or a copy of it in ``directory`` with ``[training.overrides]`` appended."""
    if not overrides:
        return str(DEFAULT_SPEC)
    path = Path(directory) / "default.toml"
    lines = [f"{k} = {v}" for k, v in overrides.items()]
    path.write_text(DEFAULT_SPEC.read_text() + "\n[training.overrides]\n" + "\n".join(lines) + "\n")
    return str(path)


def synthesis_run(preset: str, k: int | None = None, workers: int = 1,
                  overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Wall time (s) and peak RSS (MB: the largest single process, the CLI or one of its workers, whose reading
    includes the CLI's RSS when it spawned them) of one ``glamdring run specs/default.toml`` in a subprocess.

    :param overrides: ``[training.overrides]`` for the run (e.g. a per-group step budget for the K-scaling rows).
    """
    with tempfile.TemporaryDirectory() as tmp:
        spec = _spec_with_overrides(tmp, overrides)
        cmd = [sys.executable, "-c", "from glamdring_core.cli import main; main()", "run", spec,
               "--preset", preset, "--workers", str(workers), "--out", str(Path(tmp) / "run"), "--quiet"]
        if k is not None:
            cmd += ["--k", str(k)]
        wall, rss, rc, message = _measured(cmd)
    if rc not in (0, 3):  # 0 feasible, 3 infeasible: both are a finished synthesis
        raise RuntimeError(f"{' '.join(cmd)} exited {rc}:\n{message}")
    return {"preset": preset, "k": k, "workers": workers, "wall_s": wall, "peak_rss_mb": rss, "feasible": rc == 0,
            "overrides": overrides or {}}


def group_run(preset: str) -> dict[str, Any]:
    """Wall time (s) and peak RSS (MB) of ``glamdring train specs/default.toml --group 0 --preset PRESET`` (one
    group trained alone in one process, then its evaluation)."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-c", "from glamdring_core.cli import main; main()", "train", str(DEFAULT_SPEC),
               "--group", "0", "--preset", preset, "--out", tmp, "--json"]
        wall, rss, rc, message = _measured(cmd)
    if rc != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {rc}:\n{message}")
    return {"preset": preset, "wall_s": wall, "peak_rss_mb": rss}


def linear_fit(xs: list[float], ys: list[float]) -> dict[str, float]:
    """Least-squares line y = intercept + slope·x and its R² (the K-scaling check: wall time linear in K)."""
    slope, intercept = np.polyfit(np.asarray(xs, float), np.asarray(ys, float), 1)
    pred = intercept + slope * np.asarray(xs, float)
    ss_res = float(((np.asarray(ys) - pred) ** 2).sum())
    ss_tot = float(((np.asarray(ys) - np.mean(ys)) ** 2).sum())
    return {"slope": float(slope), "intercept": float(intercept), "r2": 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0}


def self_peak_rss_mb() -> float:
    """Peak RSS (MB) of this benchmark process so far (Linux reports ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

