"""Training throughput: ``CPGVecEnv`` collection steps/s per batch size and SB3 PPO end-to-end env-steps/s (batched
env vs the naive ``DummyVecEnv`` of gym envs), with an optional cProfile of the env hot path.

Run: ``python benchmarks/bench_training.py [--sizes 1,8,32,64] [--env-steps 3000] [--updates 2] [--profile 300]``.
``--profile N`` prints the top cProfile entries of N random-action steps at batch 32 instead (docs/performance.md);
``--split [--n-envs N --n-steps N --epochs N] [--updates U]`` where PPO's time goes per env-step (env, update, rest).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats

import common as c

from glamdring_core.spec.presets import PRESETS


def profile_env(steps: int, n_envs: int = 32, top: int = 20) -> None:
    """Print the ``top`` entries by own time of ``steps`` random-action steps of a ``CPGVecEnv`` of ``n_envs``."""
    from glamdring_core.env.vec_env import CPGVecEnv

    env = CPGVecEnv([c.default_robot()], n_envs, c.BAND)
    env.reset()
    run = c.drive(env, steps)
    prof = cProfile.Profile()
    prof.runcall(run)
    pstats.Stats(prof).sort_stats("tottime").print_stats(top)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1,8,32,64", help="comma-separated batch sizes")
    ap.add_argument("--env-steps", type=int, default=3000, help="env-steps (summed over envs) per batch size")
    ap.add_argument("--updates", type=int, default=2, help="timed PPO updates (after one warm-up update)")
    ap.add_argument("--profile", type=int, default=0, metavar="N", help="cProfile N steps at batch 32 and exit")
    ap.add_argument("--split", action="store_true",
                    help="print where PPO's time goes per env-step (env / update / rest) for the quick preset's "
                         "PPO config, or the one --n-envs/--n-steps/--epochs give, and exit")
    ap.add_argument("--n-envs", type=int)
    ap.add_argument("--n-steps", type=int)
    ap.add_argument("--epochs", type=int)
    args = ap.parse_args()
    if args.profile:
        profile_env(args.profile)
        return
    if args.split:
        import attrs

        changes = {k: v for k, v in (("n_envs", args.n_envs), ("n_steps", args.n_steps), ("n_epochs", args.epochs))
                   if v is not None}
        cfg = attrs.evolve(PRESETS["quick"], **changes)
        r = c.ppo_split(cfg, args.updates)
        print(f"{cfg.n_envs} envs × {cfg.n_steps} steps, {cfg.n_epochs} epochs: {r['rate']:,.0f} env-steps/s = "
              f"{r['over_raw_control']:.3f} of raw control; per env-step env {r['env_us']:.1f} µs, update "
              f"{r['update_us']:.1f} µs, rest {r['other_us']:.1f} µs")
        return
    robot = c.default_robot()
    print(f"{'n_envs':>6}{'control steps/s':>17}{'physics steps/s':>17}")
    for n in (int(s) for s in args.sizes.split(",")):
        r = c.env_collection(robot, n, max(20, args.env_steps // n))
        print(f"{n:>6}{r['control']:>17,.0f}{r['physics']:>17,.0f}")
    cfg = PRESETS["quick"]
    ppo = c.ppo_pair(cfg, args.updates)
    print(f"PPO (quick preset config, n_envs={cfg.n_envs}) env-steps/s: CPGVecEnv {ppo['batched']:,.0f}, "
          f"naive DummyVecEnv {ppo['naive']:,.0f}, ratio {ppo['ratio']:.2f}×")


if __name__ == "__main__":
    main()
