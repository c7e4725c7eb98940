"""The callbacks of one group training, as SB3 ``BaseCallback`` classes, and the checkpoint :class:`Selector`.

* :class:`ConstraintRamp` ramps the velocity- and power-violation weights λ_v, λ_P linearly over training;
* :class:`Progress` keeps the training log, the TensorBoard scalars, the progress bar, the resume checkpoint after
  every PPO update and, every ``select_every`` updates, checkpoint selection;
* :class:`ExplorationAnneal` caps the policy's log std and fixes the schedules' horizon;
* :func:`training_callbacks` is the list :func:`glamdring_core.training.group_training.train_group` passes to ``learn``.

This module imports SB3 at import time; import it where training runs.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback

from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.base.progress import progress_bar
from glamdring_core.bundle.policy_meta import (
    BEST_META,
    BEST_WEIGHTS,
    CHECKPOINT_META,
    CHECKPOINT_WEIGHTS,
    POLICY_META,
    POLICY_WEIGHTS,
    read_policy_meta,
)
from glamdring_core.env.reward import RewardConfig
from glamdring_core.training.checkpoints import SelectionScore, score_checkpoint
from glamdring_core.training.group_job import GroupJob, evaluate_each, evaluate_job, policy_extra, variant_dir
from glamdring_core.training.policy_files import checkpoint_extra, save_policy
from glamdring_core.training.ppo import exploration_cap


class Selector:
    """Checkpoint selection of one group training (:mod:`glamdring_core.training.checkpoints`): evaluates, keeps the best of
    the group and, with ``job.variant_ids``, the best of each variant on its own."""

    def __init__(self, job: GroupJob, log) -> None:

        self.job = job
        self.log = log
        self.catalog = load_catalog(job.catalog)
        self.best = None
        if log.selected is not None:
            self.best = SelectionScore(*log.selected["score"])
        self.variant_best: dict[int, Any] = {}
        for vid in job.variant_ids:  # a resumed training continues from the bests it kept
            d = variant_dir(job.out_dir, vid)
            if (d / POLICY_WEIGHTS).exists() and (d / POLICY_META).exists():
                self.variant_best[vid] = SelectionScore(*read_policy_meta(d)["selection"]["score"])

    def _keep_variant_bests(self, model, update: int, metrics: list) -> None:

        job = self.job
        for vid, m in zip(job.variant_ids, metrics, strict=True):
            score = score_checkpoint([m], job.band.v_min, job.band.v_max, job.band.p_max, self.catalog, job.margin,
                                     job.objective, job.thermal)
            if vid in self.variant_best and not score > self.variant_best[vid]:
                continue
            self.variant_best[vid] = score
            entry = {"update": update, "timesteps": int(model.num_timesteps), "score": score.to_list(),
                     "velocity": m.velocity, "upright": m.upright}
            save_policy(model, variant_dir(job.out_dir, vid), extra={**policy_extra(job), "selection": entry})

    def evaluate(self, model, update: int) -> bool:
        """Evaluate ``model``'s current policy on every variant (each on its own with ``job.variant_ids``, so that a
        variant's best is scored exactly as it is judged later); keep it as ``best`` when it scores higher."""

        job = self.job
        metrics = evaluate_each(job, model.policy) if job.variant_ids else evaluate_job(job, model.policy)
        score = score_checkpoint(metrics, job.band.v_min, job.band.v_max, job.band.p_max, self.catalog, job.margin,
                                 job.objective, job.thermal)
        if job.variant_ids:
            self._keep_variant_bests(model, update, metrics)
        better = self.best is None or score > self.best
        entry = {"update": update, "timesteps": int(model.num_timesteps), "score": score.to_list(), "best": better,
                 "velocity": [m.velocity for m in metrics], "upright": [m.upright for m in metrics],
                 "max_actuator_power": [m.max_actuator_power for m in metrics]}
        self.log.selection.append(entry)
        if better:
            self.best = score
            self.log.selected = entry
            save_policy(model, Path(job.out_dir), BEST_WEIGHTS, BEST_META, extra={"selection": entry})
        return better


class ConstraintRamp(BaseCallback):
    """Sets λ_v(t), λ_P(t) on the env: a linear ramp from 0 to the final weights over ``ramp_fraction`` of ``total``
    env-steps."""

    def __init__(self, reward_cfg: RewardConfig, total: int, at_end: bool = False) -> None:
        super().__init__()
        self.reward_cfg, self.total, self.at_end = reward_cfg, total, at_end

    def _on_step(self) -> bool:
        reward_cfg = self.reward_cfg
        frac = 1.0 if self.at_end else min(1.0, self.model.num_timesteps / max(1.0, reward_cfg.ramp_fraction * self.total))
        env: Any = self.training_env.unwrapped
        env.lambda_v = frac * reward_cfg.lambda_v_final
        env.lambda_p = frac * reward_cfg.lambda_p_final
        return True


class Progress(BaseCallback):
    """tqdm bar with the live velocity and fall fraction; per-update diagnostics (TensorBoard, training.json),
    checkpoints for resume and checkpoint selection."""

    def __init__(self, job: GroupJob, total: int, log, selector: Selector | None, progress: bool) -> None:
        super().__init__()
        self.job, self.total, self.log, self.selector, self.progress = job, total, log, selector, progress

    def _on_training_start(self) -> None:
        log, job = self.log, self.job
        self.bar = None
        self.started = time.time()
        self.wall0 = log.rows["wall_seconds"][-1] if log.rows["wall_seconds"] else 0.0
        if self.progress:

            self.bar = progress_bar(total=self.total, initial=self.model.num_timesteps, desc=f"group {job.group}", unit="step",
                            unit_scale=True, position=job.group, leave=True, dynamic_ncols=True)

    def _on_step(self) -> bool:
        env: Any = self.training_env.unwrapped
        dt = env.dt
        for info in self.locals.get("infos", []):
            if "episode_velocity" in info:
                self.log.add_episode(info.get("episode_variant", -1), info["episode_fell"],
                                     info["episode"]["l"] * dt, info["episode_velocity"], info.get("episode_power", 0.0))
        if self.bar is not None:
            self.bar.update(self.training_env.num_envs)
        return True

    def _on_rollout_end(self) -> None:
        log, job, selector, cfg, total = self.log, self.job, self.selector, self.job.cfg, self.total
        ckpt_dir = Path(job.out_dir)
        env: Any = self.training_env.unwrapped
        steps = int(self.model.num_timesteps)
        g = log.end_update(steps, self.wall0 + time.time() - self.started)
        self.logger.record("glamdring/velocity_ema", float(np.mean(env.v_avg)))
        for key, value in g.items():
            if value is not None:
                self.logger.record(f"glamdring/{key}", value)
        for v, pv in enumerate(log.per_variant):
            for key in ("fall_fraction", "velocity"):
                if pv[key][-1] is not None:
                    self.logger.record(f"variant{v}/{key}", pv[key][-1])
        for k, v in env.last_terms.items():
            self.logger.record(f"reward/{k}", float(np.mean(v)))
        adaptive_lr = getattr(self.model, "adaptive_lr", None)
        if adaptive_lr is not None:
            self.logger.record("train/adaptive_learning_rate", adaptive_lr.value)
        update = len(log.rows["timesteps"])
        if (selector is not None and cfg.select_every > 0 and steps >= cfg.select_after * total
                and update % cfg.select_every == 0):
            selector.evaluate(self.model, update)
        save_policy(self.model, ckpt_dir, CHECKPOINT_WEIGHTS, CHECKPOINT_META, extra=checkpoint_extra(self.model))
        log.write(ckpt_dir)
        if self.bar is not None:
            ff = "-" if g["fall_fraction"] is None else f"{g['fall_fraction']:.2f}"
            vel = "-" if g["velocity"] is None else f"{g['velocity']:.2f}"
            best = "" if selector is None or selector.best is None else f" best={selector.best.feasible}/{len(job.robots)}"
            self.bar.set_postfix_str(f"v={vel} m/s falls={ff}{best}")

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()


class ExplorationAnneal(BaseCallback):
    """Caps the policy's log std before each rollout (``cfg.anneal_after``/``cfg.log_std_final``) and runs the
    learning-rate annealing (``cfg.lr_final_fraction``) over the same ``total``, however many ``learn`` calls
    make it up (``GlamdringPPO.schedule_timesteps``)."""

    def __init__(self, cfg, total: int, at_end: bool = False) -> None:
        super().__init__()
        self.cfg, self.total, self.at_end = cfg, total, at_end

    def _on_training_start(self) -> None:
        model: Any = self.model
        model.schedule_timesteps = self.total

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        progress = 1.0 if self.at_end else self.model.num_timesteps / max(1.0, float(self.total))
        cap = exploration_cap(self.cfg, progress)
        log_std = getattr(self.model.policy, "log_std", None)
        if cap is not None and log_std is not None:

            with torch.no_grad():
                log_std.clamp_(max=cap)


def training_callbacks(job: GroupJob, total: int, log, selector: Selector | None, progress: bool,
                       at_end: bool = False) -> list[BaseCallback]:
    """The callbacks of one training of ``job`` over ``total`` env-steps, in the order SB3 calls them; ``at_end``:
    λ and the exploration cap held at their end-of-schedule values (a fine-tuning that continues a training)."""
    callbacks: list[BaseCallback] = [ConstraintRamp(job.reward, total, at_end),
                                     Progress(job, total, log, selector, progress)]
    if job.cfg.anneal_after < 1.0:
        callbacks.append(ExplorationAnneal(job.cfg, total, at_end))
    return callbacks
