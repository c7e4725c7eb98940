"""A leaner rollout collection for SB3 PPO: the same numbers as ``OnPolicyAlgorithm.collect_rollouts``, less Python.

Per control step SB3 builds a ``torch.distributions.Normal`` (argument validation included), calls every layer
through ``nn.Module.__call__``, copies each array into the rollout buffer twice and converts tensors back and forth.
:func:`collect_rollouts` keeps every numeric operation of SB3 2.x's loop for the policies glamdring trains
(``ActorCriticPolicy`` with a diagonal Gaussian, Box actions, no gSDE, no squashing) in the same order — the layers'
own ``forward``, ``eps = empty().normal_()``, ``mean + eps · std``, Normal's log-density formula, the per-env
bootstrap of time-outs — under ``torch.inference_mode`` and writes straight into the buffer. It draws the same random
numbers, so a training run is the same run (``tests/test_fused.py`` compares the weights after PPO updates with
both loops). Any other policy or algorithm setting falls back to SB3's own loop (:func:`supported`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import FlattenExtractor

_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))


def supported(model: Any) -> bool:
    """Whether :func:`collect_rollouts` computes what SB3 would for ``model`` (else SB3's loop is used)."""

    p = model.policy
    return (type(p) is ActorCriticPolicy and isinstance(p.action_dist, DiagGaussianDistribution)
            and isinstance(model.action_space, spaces.Box) and isinstance(model.observation_space, spaces.Box)
            and len(model.observation_space.shape) == 1 and not model.use_sde and not p.squash_output
            and p.share_features_extractor and isinstance(p.features_extractor, FlattenExtractor)
            and str(model.device) == "cpu")


def _mlp(seq: Any, x: Any) -> Any:
    """``seq(x)`` for an ``nn.Sequential``, calling each layer's ``forward`` directly (no hooks are registered)."""
    for layer in seq:
        x = layer.forward(x)
    return x


def policy_step(policy: Any, obs: Any) -> tuple[Any, Any, Any]:
    """``ActorCriticPolicy.forward(obs)`` for a Flatten/MLP policy with a diagonal Gaussian: (actions, values,
    log-probabilities), op for op (``obs`` a float32 (n, d) tensor)."""
    features = obs.flatten(1)
    latent_pi = _mlp(policy.mlp_extractor.policy_net, features)
    latent_vf = _mlp(policy.mlp_extractor.value_net, features)
    values = policy.value_net.forward(latent_vf)
    mean = policy.action_net.forward(latent_pi)
    std = mean.new_ones(mean.shape) * policy.log_std.exp()
    eps = mean.new_empty(mean.shape).normal_()
    actions = mean + eps * std
    var = std**2
    log_prob = (-((actions - mean) ** 2) / (2 * var) - std.log() - _LOG_SQRT_2PI).sum(dim=1)
    return actions, values, log_prob


def collect_rollouts(model: Any, env: Any, callback: Any, rollout_buffer: Any, n_rollout_steps: int) -> bool:
    """``OnPolicyAlgorithm.collect_rollouts`` (SB3 2.x) for a :func:`supported` model; same return value."""

    policy = model.policy
    policy.set_training_mode(False)
    n_steps = 0
    rollout_buffer.reset()
    callback.on_rollout_start()
    low, high = model.action_space.low, model.action_space.high
    buf = rollout_buffer
    new_obs = dones = None
    while n_steps < n_rollout_steps:
        with th.inference_mode():
            actions_t, values, log_probs = policy_step(policy, th.as_tensor(model._last_obs).float())
        actions = actions_t.numpy()
        clipped_actions = np.clip(actions, low, high)
        new_obs, rewards, dones, infos = env.step(clipped_actions)
        model.num_timesteps += env.num_envs
        callback.update_locals(locals())
        if not callback.on_step():
            return False
        model._update_info_buffer(infos, dones)
        n_steps += 1
        for idx in np.flatnonzero(dones):  # time-outs: bootstrap with the value of the terminal observation
            info = infos[idx]
            if info.get("terminal_observation") is not None and info.get("TimeLimit.truncated", False):
                terminal_obs = policy.obs_to_tensor(info["terminal_observation"])[0]
                with th.no_grad():
                    terminal_value = policy.predict_values(terminal_obs)[0]
                rewards[idx] += model.gamma * terminal_value
        pos = buf.pos  # RolloutBuffer.add, without its defensive copies
        buf.observations[pos] = model._last_obs
        buf.actions[pos] = actions
        buf.rewards[pos] = rewards
        buf.episode_starts[pos] = model._last_episode_starts
        buf.values[pos] = values.numpy().ravel()
        buf.log_probs[pos] = log_probs.numpy()
        buf.pos += 1
        if buf.pos == buf.buffer_size:
            buf.full = True
        model._last_obs = new_obs
        model._last_episode_starts = dones
    with th.no_grad():
        values = policy.predict_values(th.as_tensor(new_obs).float())
    rollout_buffer.compute_returns_and_advantage(last_values=values, dones=dones)
    callback.update_locals(locals())
    callback.on_rollout_end()
    return True
