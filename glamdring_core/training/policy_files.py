"""Policy weights on disk: safetensors tensors plus JSON metadata, never pickles.

Loading a checkpoint or a shared bundle therefore cannot execute code: :func:`load_state_dict` refuses links,
oversized files, pickles and zips, and non-finite weights. :func:`write_sb3_zip` also writes SB3's own ``.zip`` for
SB3 users; glamdring never loads it.
"""

from __future__ import annotations

import stat
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from glamdring_core.base.atomic_io import atomic_path, write_json
from glamdring_core.base.errors import BundleError
from glamdring_core.bundle.policy_meta import (
    CHECKPOINT_META,
    CHECKPOINT_WEIGHTS,
    MAX_WEIGHTS_BYTES,
    POLICY_META,
    POLICY_WEIGHTS,
    read_policy_meta,
)
from glamdring_core.spec.presets import TrainingConfig


def save_policy(model, directory: Path, weights: str = POLICY_WEIGHTS, meta_name: str = POLICY_META,
                extra: dict[str, Any] | None = None) -> None:
    """Write the policy's tensors as safetensors and its architecture as JSON (atomically)."""
    from safetensors.torch import save_file  # deferred: torch (the training stack)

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

    with atomic_path(directory / weights) as tmp_w:
        save_file(state, str(tmp_w))
    write_json(directory / meta_name, meta)


def load_state_dict(path: Path) -> dict:
    """Load tensors from a safetensors file without unpickling; anything else is refused with a clear message."""

    from safetensors import SafetensorError  # deferred: torch (the training stack)
    from safetensors.torch import load_file  # deferred: torch (the training stack)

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
    import torch  # deferred: torch (the training stack)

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
    import torch  # deferred: torch (the training stack)
    from stable_baselines3.common.policies import ActorCriticPolicy  # deferred: torch (the training stack)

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


def training_state(directory: Path) -> dict[str, Any]:
    """The training state (return statistics, adaptive learning rate) a policy in ``directory`` was trained with:
    from its own metadata, else from the last checkpoint of the training that produced it (``directory`` itself, or
    the group directory above a per-variant best); empty when none is recorded."""
    meta = read_policy_meta(directory) if (directory / POLICY_META).exists() else {}
    if "return_rms" in meta:
        return meta
    for d in (directory, directory.parent):
        if (d / CHECKPOINT_META).exists() and (d / CHECKPOINT_WEIGHTS).exists():
            return read_policy_meta(d, CHECKPOINT_META)
    return {}


def checkpoint_extra(model) -> dict[str, Any]:
    """What a checkpoint needs besides the weights for an exact resume: return statistics, adaptive rate."""
    extra = _return_stats(model.get_env())
    if getattr(model, "adaptive_lr", None) is not None:
        extra["learning_rate"] = model.adaptive_lr.value
    return extra


def write_sb3_zip(policy: Any, cfg: TrainingConfig, path: Path) -> Path:
    """Write ``policy`` (weights already verified, e.g. from :func:`load_policy`) as SB3's ``policy.zip`` at ``path``
    (atomically, never through a link): a plain ``stable_baselines3.PPO`` with the run's PPO settings as constants,
    so SB3 users can ``PPO.load`` it without glamdring installed. The bundle's zip is always rebuilt this way from
    the safetensors weights, never copied from a cache, so what SB3 users load is exactly what glamdring verified."""
    import torch  # deferred: torch (the training stack)
    from stable_baselines3 import PPO  # deferred: torch (the training stack)
    from stable_baselines3.common.vec_env import DummyVecEnv  # deferred: torch (the training stack)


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
