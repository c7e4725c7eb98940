"""PPO training of one group's morphology-conditioned CPG policy (Algorithm 1 lines 6–15), with SB3.

:func:`train_group` trains (or resumes) one group in a run directory: TensorBoard logs, a progress bar with the live
mean forward velocity, a checkpoint of the policy weights after every PPO update (``checkpoint.safetensors`` +
``checkpoint.json``), and the final ``policy.safetensors`` + ``policy.json``. The parts live in

* :mod:`glamdring_core.training.group_job` — :class:`GroupJob`, the training env, the evaluation;
* :mod:`glamdring_core.training.ppo` — the PPO model, its learning-rate schedules and reward normalisation;
* :mod:`glamdring_core.training.callbacks` — the SB3 callbacks and checkpoint selection;
* :mod:`glamdring_core.training.policy_files` — pickle-free policy weights (safetensors + JSON).

The names most callers need are re-exported here.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from stable_baselines3.common.utils import set_random_seed

from glamdring_core.base.atomic_io import atomic_path, read_json
from glamdring_core.base.errors import BundleError
from glamdring_core.base.schemas import TRAINING_LOG as TRAINING_LOG_SCHEMA
from glamdring_core.bundle.policy_meta import (
    BEST_META,
    BEST_WEIGHTS,
    CHECKPOINT_META,
    CHECKPOINT_WEIGHTS,
    MAX_WEIGHTS_BYTES,
    POLICY_META,
    POLICY_WEIGHTS,
    read_policy_meta,
)
from glamdring_core.training.callbacks import Selector, training_callbacks
from glamdring_core.training.group_job import GroupJob, evaluate_job, make_env, policy_extra, variant_dir
from glamdring_core.training.log import TRAINING_LOG, TrainingLog, plot_training
from glamdring_core.training.policy_files import (
    build_policy,
    load_policy,
    load_state_dict,
    load_weights_into,
    restore_return_stats,
    save_policy,
    training_state,
    write_sb3_zip,
)
from glamdring_core.training.ppo import (
    LR_BOUNDS,
    AdaptiveLR,
    AnnealedLR,
    hold_schedules_at_end,
    make_ppo,
    set_torch_threads,
    wrap_for_training,
)

__all__ = [
    "BEST_META", "BEST_WEIGHTS", "CHECKPOINT_META", "CHECKPOINT_WEIGHTS", "LR_BOUNDS", "MAX_WEIGHTS_BYTES",
    "POLICY_META", "POLICY_WEIGHTS", "AdaptiveLR", "AnnealedLR", "GroupJob", "build_policy", "evaluate_job",
    "load_policy", "load_state_dict", "load_weights_into", "make_env", "make_ppo", "policy_extra", "read_policy_meta",
    "read_training_log", "restore_return_stats", "save_policy", "set_torch_threads", "train_group", "variant_dir",
    "hold_schedules_at_end", "training_state", "wrap_for_training", "write_sb3_zip",
]


def read_training_log(path: Path, n_variants: int, up_to_timesteps: int) -> Any:
    """A group's ``training.json`` restored for a resumed training (:class:`BundleError` when malformed)."""

    data = read_json(path, TRAINING_LOG_SCHEMA)
    try:
        return TrainingLog.from_dict(data, n_variants, up_to_timesteps)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise BundleError(f"{path}: malformed training log ({str(exc)[:120]}); delete the group to retrain") from None


def train_group(job: GroupJob, warm_start: Path | None = None, timesteps: int | None = None) -> Path:
    """Train (or resume) one group's policy; returns the directory holding ``policy.safetensors``.

    Writes ``training.json`` (per-update diagnostics, :mod:`glamdring_core.training.log`) and ``training.png``.
    With checkpoint selection on (``cfg.select_every > 0``) the final policy is the best evaluated checkpoint
    (the last policy competes too); otherwise the last policy.

    :param warm_start: a directory with ``policy.safetensors`` to start from (Refine's warm start). With
        ``cfg.refine_schedule = "continue"`` the fine-tuning keeps the state that policy's training ended in: λ at
        their final value, the learning rate and exploration cap at the end of their annealing, the return
        statistics of its training (:func:`~glamdring_core.training.policy_files.training_state`).
    :param timesteps: override of ``job.cfg.total_timesteps``.
    """


    out = Path(job.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if (out / POLICY_WEIGHTS).exists() and (out / POLICY_META).exists():
        return out
    set_torch_threads(job.cfg.torch_threads)
    set_random_seed(job.seed)
    total = int(timesteps or job.cfg.total_timesteps)
    env = wrap_for_training(make_env(job), job.cfg)
    model = make_ppo(env, job.cfg, job.seed, tensorboard_log=str(out / "tb"))
    start_from = None
    if warm_start is not None:
        start_from = (warm_start, POLICY_WEIGHTS, POLICY_META)
    elif job.resume_checkpoint and (out / CHECKPOINT_WEIGHTS).exists():
        start_from = (out, CHECKPOINT_WEIGHTS, CHECKPOINT_META)
    elif job.init_dir is not None:
        start_from = (Path(job.init_dir), POLICY_WEIGHTS, POLICY_META)
    resumed = start_from is not None and start_from[0] == out
    continuing = warm_start is not None and not resumed and job.cfg.refine_schedule == "continue"
    log = TrainingLog(len(job.robots))
    if start_from is not None:
        d, w, m = start_from
        meta = read_policy_meta(d, m)
        load_weights_into(model.policy, d / w)
        if resumed:
            model.num_timesteps = int(meta.get("num_timesteps", 0))
            restore_return_stats(env, meta)
            if model.adaptive_lr is not None and "learning_rate" in meta:
                model.adaptive_lr.value = float(meta["learning_rate"])
            if (out / TRAINING_LOG).exists():
                log = read_training_log(out / TRAINING_LOG, len(job.robots), model.num_timesteps)
        elif continuing:
            assert warm_start is not None
            state = training_state(warm_start)
            restore_return_stats(env, state)
            if model.adaptive_lr is not None and "learning_rate" in state:
                model.adaptive_lr.value = float(state["learning_rate"])
    if continuing:
        hold_schedules_at_end(model, job.cfg)
    if not resumed:
        for stale in (BEST_WEIGHTS, BEST_META):  # a restarted training must not inherit an old best
            (out / stale).unlink(missing_ok=True)
        for vid in job.variant_ids:
            for stale in (POLICY_WEIGHTS, POLICY_META):
                (variant_dir(out, vid) / stale).unlink(missing_ok=True)
    selector = Selector(job, log) if job.cfg.select_every > 0 else None
    started = time.time()
    remaining = total - (model.num_timesteps if resumed else 0)
    if remaining > 0:
        model.learn(total_timesteps=remaining, callback=training_callbacks(job, total, log, selector, job.progress, at_end=continuing),
                    reset_num_timesteps=not resumed, tb_log_name="ppo")
    wall = time.time() - started
    if selector is not None:
        if not log.selection or log.selection[-1]["timesteps"] != model.num_timesteps:
            selector.evaluate(model, len(log.rows["timesteps"]))  # the last policy competes too
        if not log.selection[-1]["best"] and (out / BEST_WEIGHTS).exists():
            load_weights_into(model.policy, out / BEST_WEIGHTS)
    log.write(out)
    plot_training(out / "training.png", log.to_dict(), title=f"group {job.group}")

    with atomic_path(out / "policy.zip") as tmp:  # SB3 format for SB3 users; glamdring itself never loads it
        model.save(str(tmp))
    save_policy(model, out, extra={"wall_seconds": wall, "total_timesteps": total, "selected": log.selected,
                                   **policy_extra(job)})
    env.close()
    return out
