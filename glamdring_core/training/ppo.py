"""PPO for glamdring: SB3's PPO with glamdring's learning-rate schedules, rollout loop and reward normalisation.

* :func:`make_ppo` builds the model from a :class:`~glamdring_core.spec.presets.TrainingConfig`;
* :class:`AdaptiveLR` (rsl_rl's KL rule) and :class:`AnnealedLR` are the learning-rate schedules,
  :func:`exploration_cap` the log-std cap of the exploration annealing;
* :func:`wrap_for_training` adds the rewards-only normalisation.
"""

from __future__ import annotations

import math
import os

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.vec_env import VecNormalize

from glamdring_core.spec.presets import TrainingConfig
from glamdring_core.training import collect as ppo_loop


def set_torch_threads(n: int) -> None:
    """Limit torch to ``n`` intra-op threads (training workers already run in parallel, so 1 each is the default)."""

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


def hold_schedules_at_end(model, cfg: TrainingConfig) -> None:
    """Fix ``model``'s learning rate at the value its annealing ends on (``cfg.lr_final_fraction`` of the rate;
    the adaptive rate, when ``cfg.desired_kl`` sets one, keeps adapting): a warm-start fine-tuning that continues a
    finished training (``cfg.refine_schedule = "continue"``)."""
    if getattr(model, "adaptive_lr", None) is not None:
        return
    model.lr_schedule = ConstantLR(AnnealedLR(cfg.learning_rate, cfg.anneal_after, cfg.lr_final_fraction)(0.0))


class ConstantLR:
    """SB3 learning-rate schedule that always returns ``value`` (picklable, unlike a lambda, for ``policy.zip``)."""

    def __init__(self, value: float) -> None:
        self.value = value

    def __call__(self, progress_remaining: float) -> float:
        return self.value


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


class GlamdringPPO(PPO):
    """SB3 PPO whose learning rate may follow :class:`AdaptiveLR` (``TrainingConfig.desired_kl``).

    This class owns two parts of SB3's loop openly, through SB3 methods that are not public API (pinned by the
    ``stable-baselines3`` version range in ``pyproject.toml``; ``tests/test_learning.py`` and
    ``tests/test_fused.py`` check the numbers): :meth:`collect_rollouts` runs
    :func:`glamdring_core.training.collect.collect_rollouts`, which computes SB3's numbers with less per-step overhead,
    and ``_update_current_progress_remaining`` measures progress against :attr:`schedule_timesteps`, because a
    training split over several ``learn`` calls must follow one schedule. SB3's public callbacks cannot do
    either: they see the loop but cannot replace it or the progress it passes to the schedules.
    """

    adaptive_lr: AdaptiveLR | None = None
    schedule_timesteps: int | None = None
    """Total env-steps the learning-rate (and clip-range) schedules run over. SB3 measures progress against
    the current ``learn`` call, so training in several calls (prior rounds, benchmark chunks) would restart
    the schedule each time, and with ``reset_num_timesteps=False`` anneal it almost from the start; set, the
    schedules read ``num_timesteps / schedule_timesteps`` whatever the calls (``training_callbacks`` sets it to
    the training's total). None: SB3's own progress."""
    lean_rollouts: bool = True
    """Collect with :func:`glamdring_core.training.collect.collect_rollouts` (SB3's numbers, less overhead) where it
    applies; False: SB3's own loop."""

    def collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps: int) -> bool:

        if self.lean_rollouts and ppo_loop.supported(self):
            return ppo_loop.collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps)
        return super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps)

    def _update_current_progress_remaining(self, num_timesteps: int, total_timesteps: int) -> None:
        super()._update_current_progress_remaining(num_timesteps, self.schedule_timesteps or total_timesteps)

    def train(self) -> None:
        super().train()
        if self.adaptive_lr is not None:
            self.adaptive_lr.update(self.logger.name_to_value.get("train/approx_kl"))


ADAM_KWARGS = {"eps": 1e-5, "foreach": True}
"""SB3's Adam settings for PPO (``eps`` 1e-5, what SB3 sets when no optimizer kwargs are given) with torch's
multi-tensor (``foreach``) update, which is bit-identical to the default per-tensor loop on CPU and cheaper per
minibatch. torch's ``fused`` Adam is not used because it differs in the last bit."""


def make_ppo(env, cfg: TrainingConfig, seed: int, tensorboard_log: str | None = None):
    """An SB3 PPO over ``env`` configured from ``cfg``."""

    # The update's Normal distributions need no argument checks (finite means by construction); skipping them
    # changes no number and saves their comparisons and reductions in every minibatch.
    torch.distributions.Distribution.set_default_validate_args(False)
    n_steps = cfg.n_steps
    adaptive = AdaptiveLR(cfg.learning_rate, cfg.desired_kl) if cfg.desired_kl else None
    schedule = AnnealedLR(cfg.learning_rate, cfg.anneal_after, cfg.lr_final_fraction)
    model = GlamdringPPO(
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

        # without a TensorBoard folder SB3 would create an empty /tmp/SB3-<date> folder per model
        model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def wrap_for_training(env, cfg: TrainingConfig):
    """``env`` as PPO sees it: wrapped in a rewards-only ``VecNormalize`` when ``cfg.normalize_reward``."""
    if not cfg.normalize_reward:
        return env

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
