"""PPO training of one group's morphology-conditioned CPG policy (Algorithm 1 lines 6–15), with SB3.

* :func:`train_group` trains (or resumes) one group in a run directory: TensorBoard logs, a progress bar with the
  live mean forward velocity, a checkpoint of the policy weights after every PPO update (``checkpoint.safetensors``
  + ``checkpoint.json``), and the final ``policy.safetensors`` + ``policy.json``.
* Weights are stored as safetensors with JSON metadata, never as pickles, so loading a checkpoint or a shared bundle
  cannot execute code (SB3's own ``.zip`` is also written for SB3 users but is never loaded by glamdring).
* :class:`ConstraintRamp` ramps the velocity- and power-violation weights λ_v, λ_P linearly over training.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import attrs
import numpy as np

from glamdring_core.errors import BundleError
from glamdring_core.presets import TrainingConfig
from glamdring_core.reward import Band, RewardConfig

if TYPE_CHECKING:
    from glamdring_core.env import EnvConfig

POLICY_WEIGHTS = "policy.safetensors"
POLICY_META = "policy.json"
CHECKPOINT_WEIGHTS = "checkpoint.safetensors"
CHECKPOINT_META = "checkpoint.json"
BEST_WEIGHTS = "best.safetensors"
BEST_META = "best.json"


def set_torch_threads(n: int) -> None:
    """Limit torch to ``n`` intra-op threads (1 per training worker measured fastest on 2 cores)."""
    import torch

    torch.set_num_threads(max(1, int(n)))
    os.environ.setdefault("OMP_NUM_THREADS", str(n))


LR_BOUNDS = (1e-5, 1e-2)
"""Range (Adam learning rate) of the adaptive KL schedule (rsl_rl's bounds)."""


class AdaptiveLR:
    """A mutable learning-rate "schedule" for SB3: the value is set after each update from the measured KL.

    rsl_rl's rule: ``lr /= 1.5`` when the update's mean approximate KL exceeds ``2 · desired_kl``, ``lr *= 1.5``
    when it is below ``desired_kl / 2``, clamped to :data:`LR_BOUNDS`.
    """

    def __init__(self, initial: float, desired_kl: float) -> None:
        self.value = float(initial)
        self.desired_kl = float(desired_kl)

    def __call__(self, _progress_remaining: float) -> float:
        return self.value

    def update(self, kl: float | None) -> None:
        if kl is None or not math.isfinite(kl):
            return
        if kl > 2.0 * self.desired_kl:
            self.value = max(LR_BOUNDS[0], self.value / 1.5)
        elif kl < 0.5 * self.desired_kl:
            self.value = min(LR_BOUNDS[1], self.value * 1.5)


class AnnealedLR:
    """SB3 learning-rate schedule: ``initial`` until ``anneal_after`` of training, then linear to
    ``initial · final_fraction`` at the end (``TrainingConfig.lr_final_fraction``)."""

    def __init__(self, initial: float, anneal_after: float, final_fraction: float) -> None:
        self.initial, self.anneal_after, self.final_fraction = initial, anneal_after, final_fraction

    @property
    def anneals(self) -> bool:
        return self.anneal_after < 1.0 and self.final_fraction != 1.0

    def __call__(self, progress_remaining: float) -> float:
        frac = anneal_fraction(self.anneal_after, 1.0 - progress_remaining) if self.anneals else None
        return self.initial if frac is None else self.initial * (1.0 + frac * (self.final_fraction - 1.0))


def _ppo_class():
    from stable_baselines3 import PPO

    class GlamdringPPO(PPO):
        """SB3 PPO whose learning rate may follow :class:`AdaptiveLR` (``TrainingConfig.desired_kl``)."""

        adaptive_lr: AdaptiveLR | None = None
        schedule_timesteps: int | None = None
        """Total env-steps the learning-rate (and clip-range) schedules run over. SB3 measures progress against
        the current ``learn`` call, so training in several calls (prior rounds, benchmark chunks) would restart
        the schedule each time, and with ``reset_num_timesteps=False`` anneal it almost from the start; set, the
        schedules read ``num_timesteps / schedule_timesteps`` whatever the calls (``training_callbacks`` sets it to
        the training's total). None: SB3's own progress."""
        lean_rollouts: bool = True
        """Collect with :func:`glamdring_core.ppo_loop.collect_rollouts` (SB3's numbers, less overhead) where it
        applies; False: SB3's own loop."""

        def collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps: int) -> bool:
            from glamdring_core import ppo_loop

            if self.lean_rollouts and ppo_loop.supported(self):
                return ppo_loop.collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps)
            return super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps)

        def _update_current_progress_remaining(self, num_timesteps: int, total_timesteps: int) -> None:
            super()._update_current_progress_remaining(num_timesteps, self.schedule_timesteps or total_timesteps)

        def train(self) -> None:
            super().train()
            if self.adaptive_lr is not None:
                self.adaptive_lr.update(self.logger.name_to_value.get("train/approx_kl"))

    return GlamdringPPO


ADAM_KWARGS = {"eps": 1e-5, "foreach": True}
"""SB3's Adam settings for PPO (``eps`` 1e-5, what SB3 sets when no optimizer kwargs are given) with torch's
multi-tensor (``foreach``) update: bit-identical to the default per-tensor loop on CPU (measured) and ≈ 20 % cheaper
per minibatch. torch's ``fused`` Adam is 5× cheaper again but differs in the last bit, so it is not used."""


def make_ppo(env, cfg: TrainingConfig, seed: int, tensorboard_log: str | None = None):
    """An SB3 PPO over ``env`` configured from ``cfg``."""
    import torch

    # The update's Normal distributions need no argument checks (finite means by construction); skipping them
    # changes no number and saves their comparisons and reductions in every minibatch.
    torch.distributions.Distribution.set_default_validate_args(False)
    n_steps = cfg.n_steps
    adaptive = AdaptiveLR(cfg.learning_rate, cfg.desired_kl) if cfg.desired_kl else None
    schedule = AnnealedLR(cfg.learning_rate, cfg.anneal_after, cfg.lr_final_fraction)
    model = _ppo_class()(
        "MlpPolicy",
        env,
        n_steps=n_steps,
        batch_size=cfg.batch_size,
        n_epochs=cfg.n_epochs,
        learning_rate=adaptive if adaptive is not None else (schedule if schedule.anneals else cfg.learning_rate),
        gamma=cfg.gamma,
        gae_lambda=cfg.gae_lambda,
        clip_range=cfg.clip_range,
        ent_coef=cfg.ent_coef,
        max_grad_norm=cfg.max_grad_norm,
        policy_kwargs={"net_arch": dict(pi=list(cfg.net_arch), vf=list(cfg.net_arch)), "log_std_init": cfg.log_std_init,
                       "activation_fn": torch.nn.ELU, "optimizer_kwargs": ADAM_KWARGS},
        seed=seed,
        device="cpu",
        tensorboard_log=tensorboard_log,
        verbose=0,
    )
    model.adaptive_lr = adaptive
    if tensorboard_log is None:
        from stable_baselines3.common.logger import Logger

        # without a TensorBoard folder SB3 would create an empty /tmp/SB3-<date> folder per model
        model.set_logger(Logger(folder=None, output_formats=[]))
    return model


# ------------------------------------------------------------------------------------------------------------------
# safe (pickle-free) policy weights
# ------------------------------------------------------------------------------------------------------------------


def save_policy(model, directory: Path, weights: str = POLICY_WEIGHTS, meta_name: str = POLICY_META,
                extra: dict[str, Any] | None = None) -> None:
    """Write the policy's tensors as safetensors and its architecture as JSON (atomically)."""
    from safetensors.torch import save_file

    directory.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().contiguous() for k, v in model.policy.state_dict().items()}
    meta = {
        "obs_dim": int(model.observation_space.shape[0]),
        "action_dim": int(model.action_space.shape[0]),
        "net_arch": list(model.policy.net_arch["pi"]) if isinstance(model.policy.net_arch, dict) else list(model.policy.net_arch),
        "activation": "elu",
        "log_std_init": float(model.policy.log_std_init) if hasattr(model.policy, "log_std_init") else -1.0,
        "num_timesteps": int(model.num_timesteps),
        **(extra or {}),
    }
    from glamdring_core.rundir import atomic_path, write_json

    with atomic_path(directory / weights) as tmp_w:
        save_file(state, str(tmp_w))
    write_json(directory / meta_name, meta)


def read_policy_meta(directory: Path, meta_name: str = POLICY_META) -> dict[str, Any]:
    """Read policy metadata JSON, shape- and size-checked (:func:`glamdring_core.schemas.policy_meta_schema`) before
    any network is built; :class:`BundleError` naming the file when missing, corrupt or out of range."""
    from glamdring_core.rundir import read_json
    from glamdring_core.schemas import policy_meta_schema

    path = directory / meta_name
    if not path.exists() and not path.is_symlink():
        raise BundleError(f"{path}: missing policy metadata")
    return read_json(path, policy_meta_schema())


#: Largest policy weights file read (bytes): the largest allowed MLP (4 × 1024, actor and critic) is ≈ 70 MB.
MAX_WEIGHTS_BYTES = 256 * 1024 * 1024


def load_state_dict(path: Path) -> dict:
    """Load tensors from a safetensors file without unpickling; anything else is refused with a clear message."""
    import stat

    from safetensors import SafetensorError
    from safetensors.torch import load_file

    if path.is_symlink():
        raise BundleError(f"{path}: is a symbolic link; glamdring never reads through links (remove it)")
    if not path.exists():
        raise BundleError(f"{path}: missing policy weights")
    st = path.stat()
    if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_WEIGHTS_BYTES:
        raise BundleError(f"{path}: not a regular safetensors file of at most {MAX_WEIGHTS_BYTES} bytes")
    with open(path, "rb") as fh:
        head = fh.read(2)
    if head[:1] == b"\x80" or head == b"PK":
        raise BundleError(f"{path}: refusing to load a pickle/zip file as policy weights (only safetensors is accepted)")
    try:
        state = load_file(str(path))
    except (SafetensorError, OSError, ValueError, RuntimeError) as exc:
        raise BundleError(f"{path}: corrupt policy weights ({str(exc)[:160]})") from None
    import torch

    for name, tensor in state.items():
        if tensor.is_floating_point() and not bool(torch.isfinite(tensor).all()):
            raise BundleError(f"{path}: tensor {name[:80]!r} holds NaN or infinite weights")
    return state


def load_weights_into(policy: Any, path: Path) -> None:
    """Load the safetensors weights at ``path`` into ``policy`` (:class:`BundleError` when they do not fit it)."""
    state = load_state_dict(path)
    try:
        policy.load_state_dict(state)
    except (RuntimeError, KeyError) as exc:
        raise BundleError(f"{path}: weights do not match the policy's architecture ({str(exc)[:160]})") from None


def build_policy(meta: dict[str, Any]):
    """An SB3 ``ActorCriticPolicy`` with the architecture of ``meta`` (no weights loaded)."""
    import torch
    from gymnasium import spaces
    from stable_baselines3.common.policies import ActorCriticPolicy

    obs_space = spaces.Box(-np.inf, np.inf, (meta["obs_dim"],), np.float32)
    act_space = spaces.Box(-1.0, 1.0, (meta["action_dim"],), np.float32)
    arch = list(meta["net_arch"])
    return ActorCriticPolicy(obs_space, act_space, lambda _: 0.0, net_arch=dict(pi=arch, vf=arch),
                             activation_fn=torch.nn.ELU, log_std_init=meta.get("log_std_init", -1.0))


def load_policy(directory: Path, weights: str = POLICY_WEIGHTS, meta_name: str = POLICY_META):
    """Rebuild a policy from safetensors + JSON in ``directory`` (never unpickles)."""
    meta = read_policy_meta(directory, meta_name)
    policy = build_policy(meta)
    load_weights_into(policy, directory / weights)
    policy.set_training_mode(False)
    return policy, meta


# ------------------------------------------------------------------------------------------------------------------
# callbacks
# ------------------------------------------------------------------------------------------------------------------


def _return_stats(env) -> dict[str, Any]:
    """The running return statistics of a reward-normalising ``VecNormalize`` (for an exact checkpoint resume)."""
    rms = getattr(env, "ret_rms", None)
    if rms is None:
        return {}
    return {"return_rms": {"mean": float(np.asarray(rms.mean)), "var": float(np.asarray(rms.var)), "count": float(rms.count)}}


def restore_return_stats(env, meta: dict[str, Any]) -> None:
    """Put a checkpoint's return statistics back into a reward-normalising ``VecNormalize``."""
    rms, saved = getattr(env, "ret_rms", None), meta.get("return_rms")
    if rms is not None and saved:
        rms.mean, rms.var, rms.count = np.float64(saved["mean"]), np.float64(saved["var"]), float(saved["count"])


def _checkpoint_extra(model) -> dict[str, Any]:
    """What a checkpoint needs besides the weights for an exact resume: return statistics, adaptive rate."""
    extra = _return_stats(model.get_env())
    if getattr(model, "adaptive_lr", None) is not None:
        extra["learning_rate"] = model.adaptive_lr.value
    return extra


def variant_dir(out_dir: str | Path, variant: int) -> Path:
    """Where a group training keeps variant ``variant``'s own best checkpoint (``GroupJob.variant_ids``)."""
    return Path(out_dir) / f"variant_{variant:02d}"


def policy_extra(job: GroupJob) -> dict[str, Any]:
    """The metadata a deployable policy of ``job`` carries besides its architecture."""
    return {"group": job.group, "action_mode": job.cfg.action_mode, "controller": job.env.controller,
            "init": job.init_dir,
            "observation_bounds": None if job.bounds is None else [list(b) for b in job.bounds]}


class Selector:
    """Checkpoint selection of one group training (:mod:`glamdring_core.selection`): evaluates, keeps the best of
    the group and, with ``job.variant_ids``, the best of each variant on its own."""

    def __init__(self, job: GroupJob, log) -> None:
        from glamdring_core.catalog_files import load_catalog
        from glamdring_core.selection import SelectionScore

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
        from glamdring_core.selection import score_checkpoint

        job = self.job
        for vid, m in zip(job.variant_ids, metrics, strict=True):
            score = score_checkpoint([m], job.band.v_min, job.band.v_max, job.band.p_max, self.catalog, job.margin,
                                     job.objective)
            if vid in self.variant_best and not score > self.variant_best[vid]:
                continue
            self.variant_best[vid] = score
            entry = {"update": update, "timesteps": int(model.num_timesteps), "score": score.to_list(),
                     "velocity": m.velocity, "upright": m.upright}
            save_policy(model, variant_dir(job.out_dir, vid), extra={**policy_extra(job), "selection": entry})

    def evaluate(self, model, update: int) -> bool:
        """Evaluate ``model``'s current policy on every variant; keep it as ``best`` when it scores higher."""
        from glamdring_core.selection import score_checkpoint

        job = self.job
        metrics = evaluate_job(job, model.policy)
        score = score_checkpoint(metrics, job.band.v_min, job.band.v_max, job.band.p_max, self.catalog, job.margin,
                                 job.objective)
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


def training_callbacks(job: GroupJob, total: int, log, selector: Selector | None, progress: bool):
    from stable_baselines3.common.callbacks import BaseCallback

    reward_cfg, ckpt_dir, cfg = job.reward, Path(job.out_dir), job.cfg

    class ConstraintRamp(BaseCallback):
        """Sets λ_v(t), λ_P(t) on the env: a linear ramp from 0 to the final weights over ``ramp_fraction``."""

        def _on_step(self) -> bool:
            frac = min(1.0, self.model.num_timesteps / max(1.0, reward_cfg.ramp_fraction * total))
            env: Any = self.training_env.unwrapped
            env.lambda_v = frac * reward_cfg.lambda_v_final
            env.lambda_p = frac * reward_cfg.lambda_p_final
            return True

    class Progress(BaseCallback):
        """tqdm bar with the live velocity and fall fraction; per-update diagnostics (TensorBoard, training.json),
        checkpoints for resume and checkpoint selection."""

        def _on_training_start(self) -> None:
            self.bar = None
            self.started = time.time()
            self.wall0 = log.rows["wall_seconds"][-1] if log.rows["wall_seconds"] else 0.0
            if progress:
                from tqdm.auto import tqdm

                self.bar = tqdm(total=total, initial=self.model.num_timesteps, desc=f"group {job.group}", unit="step",
                                unit_scale=True, position=job.group, leave=True, dynamic_ncols=True)

        def _on_step(self) -> bool:
            env: Any = self.training_env.unwrapped
            dt = env.dt
            for info in self.locals.get("infos", []):
                if "episode_velocity" in info:
                    log.add_episode(info.get("episode_variant", -1), info["episode_fell"],
                                    info["episode"]["l"] * dt, info["episode_velocity"], info.get("episode_power", 0.0))
            if self.bar is not None:
                self.bar.update(self.training_env.num_envs)
            return True

        def _on_rollout_end(self) -> None:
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
            save_policy(self.model, ckpt_dir, CHECKPOINT_WEIGHTS, CHECKPOINT_META, extra=_checkpoint_extra(self.model))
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

        def _on_training_start(self) -> None:
            model: Any = self.model
            model.schedule_timesteps = total

        def _on_step(self) -> bool:
            return True

        def _on_rollout_start(self) -> None:
            cap = exploration_cap(cfg, self.model.num_timesteps / max(1.0, float(total)))
            log_std = getattr(self.model.policy, "log_std", None)
            if cap is not None and log_std is not None:
                import torch

                with torch.no_grad():
                    log_std.clamp_(max=cap)

    callbacks = [ConstraintRamp(), Progress()]
    if cfg.anneal_after < 1.0:
        callbacks.append(ExplorationAnneal())
    return callbacks


def exploration_cap(cfg: TrainingConfig, progress: float) -> float | None:
    """The log-std cap at ``progress`` ∈ [0, 1] of training, or None before ``cfg.anneal_after`` (no cap)."""
    frac = anneal_fraction(cfg.anneal_after, progress)
    return None if frac is None else cfg.log_std_init + frac * (cfg.log_std_final - cfg.log_std_init)


def anneal_fraction(anneal_after: float, progress: float) -> float | None:
    """How far (0 → 1) the annealing has run at ``progress`` ∈ [0, 1] of training; None before ``anneal_after``
    or when annealing is off (``anneal_after`` ≥ 1)."""
    if anneal_after >= 1.0 or progress < anneal_after:
        return None
    return min(1.0, (progress - anneal_after) / (1.0 - anneal_after))


# ------------------------------------------------------------------------------------------------------------------
# group training
# ------------------------------------------------------------------------------------------------------------------


@attrs.frozen
class GroupJob:
    """Everything one group training needs (picklable, so executors can ship it to a worker process)."""

    group: int
    robots: tuple
    band: Band
    cfg: TrainingConfig
    reward: RewardConfig
    out_dir: str
    seed: int
    backend: str = "mujoco"
    bounds: tuple | None = None
    env: EnvConfig = attrs.field(factory=lambda: _env_config())
    progress: bool = True
    catalog: str = "default"
    """Actuator catalogue (registered name or TOML path) that checkpoint selection checks motor coverage against."""
    margin: float = 0.15
    """Torque–speed envelope margin of the coverage check."""
    objective: str = "speed"
    """Design objective that breaks ties in checkpoint selection (:mod:`glamdring_core.selection`)."""
    init_dir: str | None = None
    """A directory with ``policy.safetensors``/``policy.json`` to start from (a prior, :mod:`glamdring_core.prior`);
    None: random initialisation (the paper's from-scratch training)."""
    resume_checkpoint: bool = False
    """Continue from ``checkpoint.safetensors`` when present (``glamdring train``); otherwise an unfinished group
    restarts from scratch so a resumed synthesis reproduces an uninterrupted one exactly."""
    variant_ids: tuple[int, ...] = ()
    """Global variant index of each robot. Non-empty: checkpoint selection also keeps each robot's own best checkpoint
    in :func:`variant_dir` (the design search's ``[search] checkpoint = "variant"``); empty: the group's only."""


def evaluate_job(job: GroupJob, policy) -> list:
    """The deterministic evaluation (``settle_seconds`` + ``eval_seconds``) of every robot of ``job`` under
    ``policy``, with the job's backend, seed, time steps and action mode: what synthesis, checkpoint selection and
    ``glamdring train`` all report, so they agree exactly."""
    from glamdring_core.evaluation import evaluate_variants

    cfg = job.cfg
    return evaluate_variants(list(job.robots), policy, job.band, eval_seconds=cfg.eval_seconds,
                             settle_seconds=cfg.settle_seconds, backend=job.backend, bounds=job.bounds, seed=job.seed,
                             physics_dt=cfg.physics_dt, control_dt=cfg.control_dt, action_mode=cfg.action_mode,
                             controller=job.env.controller)


def read_training_log(path: Path, n_variants: int, up_to_timesteps: int) -> Any:
    """A group's ``training.json`` restored for a resumed training (:class:`BundleError` when malformed)."""
    from glamdring_core.rundir import read_json
    from glamdring_core.schemas import TRAINING_LOG
    from glamdring_core.training_log import TrainingLog

    data = read_json(path, TRAINING_LOG)
    try:
        return TrainingLog.from_dict(data, n_variants, up_to_timesteps)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise BundleError(f"{path}: malformed training log ({str(exc)[:120]}); delete the group to retrain") from None


def _env_config():
    from glamdring_core.env import EnvConfig

    return EnvConfig()


def make_env(job: GroupJob, n_envs: int | None = None, seed_offset: int = 0):
    """The training VecEnv of a job."""
    from glamdring_core.backend import SimConfig
    from glamdring_core.env import CPGVecEnv

    sim = SimConfig(physics_dt=job.cfg.physics_dt, control_dt=job.cfg.control_dt)
    return CPGVecEnv(list(job.robots), n_envs or job.cfg.n_envs, job.band, job.reward,
                     attrs.evolve(job.env, episode_seconds=job.cfg.episode_seconds, backend=job.backend,
                                  action_mode=job.cfg.action_mode), sim,
                     bounds=job.bounds, seed=job.seed + seed_offset)


def wrap_for_training(env, cfg: TrainingConfig):
    """``env`` as PPO sees it: wrapped in a rewards-only ``VecNormalize`` when ``cfg.normalize_reward``."""
    if not cfg.normalize_reward:
        return env
    from stable_baselines3.common.vec_env import VecNormalize

    class RewardNormalize(VecNormalize):
        """SB3's ``VecNormalize(norm_obs=False, norm_reward=True)`` without the per-step work that changes nothing
        when observations are not normalised (a deep copy of every observation, a Python loop over the envs
        copying terminal observations): the same rewards, statistics and observations."""

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            self.old_obs = obs
            self.old_reward = rewards
            if self.training:
                self._update_reward(rewards)
            rewards = self.normalize_reward(rewards)
            self.returns[dones] = 0
            return obs, rewards, dones, infos

    return RewardNormalize(env, norm_obs=False, norm_reward=True, gamma=cfg.gamma)


def train_group(job: GroupJob, warm_start: Path | None = None, timesteps: int | None = None) -> Path:
    """Train (or resume) one group's policy; returns the directory holding ``policy.safetensors``.

    Writes ``training.json`` (per-update diagnostics, :mod:`glamdring_core.training_log`) and ``training.png``.
    With checkpoint selection on (``cfg.select_every > 0``) the final policy is the best evaluated checkpoint
    (the last policy competes too); otherwise the last policy.

    :param warm_start: a directory with ``policy.safetensors`` to start from (Refine's warm start).
    :param timesteps: override of ``job.cfg.total_timesteps``.
    """
    from stable_baselines3.common.utils import set_random_seed

    from glamdring_core.training_log import TRAINING_LOG, TrainingLog, plot_training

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
        model.learn(total_timesteps=remaining, callback=training_callbacks(job, total, log, selector, job.progress),
                    reset_num_timesteps=not resumed, tb_log_name="ppo")
    wall = time.time() - started
    if selector is not None:
        if not log.selection or log.selection[-1]["timesteps"] != model.num_timesteps:
            selector.evaluate(model, len(log.rows["timesteps"]))  # the last policy competes too
        if not log.selection[-1]["best"] and (out / BEST_WEIGHTS).exists():
            load_weights_into(model.policy, out / BEST_WEIGHTS)
    log.write(out)
    plot_training(out / "training.png", log.to_dict(), title=f"group {job.group}")
    from glamdring_core.rundir import atomic_path

    with atomic_path(out / "policy.zip") as tmp:  # SB3 format for SB3 users; glamdring itself never loads it
        model.save(str(tmp))
    save_policy(model, out, extra={"wall_seconds": wall, "total_timesteps": total, "selected": log.selected,
                                   **policy_extra(job)})
    env.close()
    return out


def write_sb3_zip(policy: Any, cfg: TrainingConfig, path: Path) -> Path:
    """Write ``policy`` (weights already verified, e.g. from :func:`load_policy`) as SB3's ``policy.zip`` at ``path``
    (atomically, never through a link): a plain ``stable_baselines3.PPO`` with the run's PPO settings as constants,
    so SB3 users can ``PPO.load`` it without glamdring installed. The bundle's zip is always rebuilt this way from
    the safetensors weights, never copied from a cache, so what SB3 users load is exactly what glamdring verified."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    from glamdring_core.rundir import atomic_path

    class _Spaces(gym.Env):
        observation_space = policy.observation_space
        action_space = policy.action_space

        def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
            return self.observation_space.sample() * 0, {}

        def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
            return self.observation_space.sample() * 0, 0.0, True, False, {}

    arch = list(policy.net_arch["pi"]) if isinstance(policy.net_arch, dict) else list(policy.net_arch)
    model = PPO("MlpPolicy", DummyVecEnv([_Spaces]), n_steps=max(2, cfg.n_steps), batch_size=max(2, min(cfg.batch_size, cfg.n_steps)),
                n_epochs=cfg.n_epochs, learning_rate=cfg.learning_rate, gamma=cfg.gamma, gae_lambda=cfg.gae_lambda,
                clip_range=cfg.clip_range, ent_coef=cfg.ent_coef, max_grad_norm=cfg.max_grad_norm, device="cpu",
                policy_kwargs={"net_arch": dict(pi=arch, vf=arch), "log_std_init": cfg.log_std_init,
                               "activation_fn": torch.nn.ELU}, verbose=0)
    model.policy.load_state_dict(policy.state_dict())
    with atomic_path(path) as tmp:
        model.save(str(tmp))
    return path
