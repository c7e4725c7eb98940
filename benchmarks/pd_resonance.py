"""Does the PD loop resonate with the CPG? Zero-increment CPG on the default spec's bodies, ω × ζ (docs/history.md).

The PD gains place every joint at ω_n = 10 rad/s with damping ratio ζ (``PDConstants``) while training starts the
CPG at ω = 10 rad/s. For ω ∈ {8, 10, 12, 14} rad/s and ζ ∈ {0.12, 0.3} this holds the CPG's initial parameters
(no policy) for 10 s on each of the K sampled bodies and reports the pitch RMS (rad, from the projected gravity),
the number of bodies that fell and their mean forward velocity (m/s).

    python benchmarks/pd_resonance.py [--k 8] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import attrs
import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def measure(omega: float, zeta: float, k: int = 8, seconds: float = 10.0, seed: int = 0) -> dict:
    import glamdring_robot_quadruped.pd as pd
    from glamdring_core import api
    from glamdring_core.env.vec_env import CPGVecEnv, EnvConfig
    from glamdring_core.pipeline import synthesis
    from glamdring_core.sim.backend import SimConfig

    defaults = pd.tune_pd.__defaults__
    pd.tune_pd.__defaults__ = (pd.PDConstants(zeta=zeta), None)
    try:
        spec = api.override(api.load_spec(ROOT / "specs" / "default.toml"), seed=seed, k=k)
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            ctx = synthesis.Context.create(spec, Path(tmp))
            bounds = synthesis.stage_bounds(ctx)
            variants = synthesis.stage_variants(ctx, bounds)
            robots = [synthesis.robot_for(ctx, v) for v in variants]
    finally:
        pd.tune_pd.__defaults__ = defaults
    env = CPGVecEnv(robots, len(robots), synthesis.Context.band.fget(ctx),
                    env=attrs.evolve(EnvConfig(), init_omega=omega, init_joint_noise=0.0, randomize_phases=False,
                                     episode_seconds=seconds + 1.0), sim=SimConfig())
    env.reset()
    n = len(robots)
    alive = np.ones(n, bool)
    x0 = env.state.base_pos[:, 0].copy()
    x_end = x0.copy()
    t_up = np.zeros(n)
    pitch_sq = np.zeros(n)
    for _ in range(int(round(seconds / env.dt))):
        env.step_async(np.zeros((n, env.action_space.shape[0])))
        _, _, dones, _ = env.step_wait()
        alive &= ~dones
        g = env.state.projected_gravity
        pitch = np.arcsin(np.clip(g[:, 0], -1, 1))
        pitch_sq += np.where(alive, pitch**2, 0.0)
        t_up += alive * env.dt
        x_end = np.where(alive, env.state.base_pos[:, 0], x_end)
    env.close()
    up = t_up > 0
    return {"omega": omega, "zeta": zeta, "fell": int((~alive).sum()), "bodies": n,
            "pitch_rms_rad": float(np.sqrt(pitch_sq[up].sum() / max(t_up[up].sum() / env.dt, 1))),
            "velocity": float(np.mean((x_end - x0)[up] / t_up[up]))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--k", type=int, default=8)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    rows = [measure(w, z, a.k) for z in (0.12, 0.3) for w in (8.0, 10.0, 12.0, 14.0)]
    if a.json:
        print(json.dumps(rows, indent=2))
    else:
        print("| ζ | ω (rad/s) | fell | pitch RMS (rad) | v̄ (m/s) |\n|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['zeta']} | {r['omega']:.0f} | {r['fell']}/{r['bodies']} | {r['pitch_rms_rad']:.3f} | {r['velocity']:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
