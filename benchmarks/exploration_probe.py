"""How often does a trained group policy fall under its own exploration noise, and through which action channels?

Rebuilds the training env of group ``--group`` of a finished run (same spec, seed and bodies; the training resets),
runs the policy's mean action plus Gaussian noise of its own σ (scaled per channel) for ``--steps`` control steps
on 32 envs, and counts the episodes that end in a fall, per variant. Modes: ``none`` (deterministic), ``all``
(the training noise), ``all_half`` (σ/2 everywhere), and the noise on one channel group only (``omega``, ``mu``,
``phi``, ``s``, ``b``)::

    python benchmarks/exploration_probe.py specs/default.toml --seed 2 --group 1 --run D2 --steps 3000

Used in docs/history.md (the late-training falls): the fall count of a fixed policy rises steeply with σ, which is
why the CPU presets converge σ and the learning rate at the end of training.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

CHANNELS = {"omega": [0], "mu": [1], "phi": list(range(2, 8)), "s": [8, 10, 12], "b": [9, 11, 13]}


def noise_scale(mode: str, dim: int) -> np.ndarray:
    """Per-channel multiplier of the policy's σ for one probe mode."""
    scale = np.zeros(dim)
    if mode == "all":
        scale[:] = 1.0
    elif mode == "all_half":
        scale[:] = 0.5
    elif mode in CHANNELS:
        scale[CHANNELS[mode]] = 1.0
    elif mode != "none":
        raise ValueError(f"unknown mode {mode!r}")
    return scale


def probe(spec_path: str, seed: int, group: int, run_dir: Path, steps: int, modes: list[str]) -> list[dict]:
    import torch
    from common import spec_group

    from glamdring_core import api
    from glamdring_core.spec.loader import override
    from glamdring_core.training.group_job import make_env
    from glamdring_core.training.policy_files import load_policy

    with tempfile.TemporaryDirectory() as tmp:
        job = spec_group(override(api.load_spec(spec_path), seed=seed), group, Path(tmp) / "ctx")[2]
    policy, _ = load_policy(run_dir / "groups" / f"g{group:02d}")
    sigma = np.exp(policy.log_std.detach().numpy())
    rows = []
    for mode in modes:
        env = make_env(job, n_envs=32, seed_offset=7)
        obs, rng = env.reset(), np.random.default_rng(1)
        scale = sigma * noise_scale(mode, sigma.size)
        falls, ended = np.zeros(len(job.robots), int), 0
        for _ in range(steps):
            with torch.inference_mode():
                mean = policy.get_distribution(torch.as_tensor(obs)).distribution.mean.numpy().astype(np.float64)
            env.step_async(mean + scale * rng.standard_normal(mean.shape))
            obs, _, dones, infos = env.step_wait()
            for i in np.flatnonzero(dones):
                ended += 1
                falls[infos[i]["episode_variant"]] += bool(infos[i]["episode_fell"])
        env.close()
        rows.append({"mode": mode, "falls": int(falls.sum()), "falls_per_variant": falls.tolist(),
                     "episodes_ended": ended})
        print(f"{mode:9s} falls {int(falls.sum()):3d} per variant {falls.tolist()} episodes ended {ended}", flush=True)
    print("policy sigma", np.round(sigma, 3).tolist())
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("spec")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--group", type=int, default=0)
    ap.add_argument("--run", required=True, help="the finished run directory (glamdring run --out)")
    ap.add_argument("--steps", type=int, default=3000, help="control steps per mode (10 ms each)")
    ap.add_argument("--modes", nargs="+", default=["none", "all", "all_half", *CHANNELS])
    a = ap.parse_args(argv)
    probe(a.spec, a.seed, a.group, Path(a.run), a.steps, a.modes)
    return 0


if __name__ == "__main__":
    sys.exit(main())
