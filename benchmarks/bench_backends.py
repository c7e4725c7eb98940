"""Backend throughput: raw engine steps/s vs backend control steps/s (PD + envelope + readouts), per batch size.

Run: ``python benchmarks/bench_backends.py [--steps N] [--sizes 1,8,32,64]``. Numbers are recorded in
docs/performance.md. "raw" = bare mj_step loop over n MjData / one stepSimulation per substep for n robots,
expressed as env control steps/s (2 physics substeps each) so the ratio is like for like.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from glamdring_core.sim.backend import SimConfig
from glamdring_robot_quadruped.description import build_robot
from glamdring_sim_mujoco.backend import MujocoBackend, compile_model
from glamdring_sim_pybullet.backend import PybulletBackend, pb


def raw_mujoco(desc, n, steps, cfg):
    m = compile_model(desc, cfg)
    ds = [mujoco.MjData(m) for _ in range(n)]
    t = time.perf_counter()
    for _ in range(steps * cfg.substeps):
        for d in ds:
            mujoco.mj_step(m, d)
    return n * steps / (time.perf_counter() - t)


def raw_pybullet(desc, n, steps, cfg):
    b = PybulletBackend([desc] * n, cfg)
    t = time.perf_counter()
    for _ in range(steps * cfg.substeps):
        pb.stepSimulation(physicsClientId=b.cid)
    r = n * steps / (time.perf_counter() - t)
    b.close()
    return r


def backend_rate(make, desc, n, steps):
    b = make([desc] * n)
    target = np.tile(desc.q_stance(), (n, 1))
    b.step(target)
    t = time.perf_counter()
    for _ in range(steps):
        b.step(target)
    r = n * steps / (time.perf_counter() - t)
    b.close()
    return r


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--sizes", default="1,8,32,64")
    args = ap.parse_args()
    cfg = SimConfig()
    desc = build_robot((0.3, 0.3))
    print(f"{'engine':<18}{'n':>4}{'raw steps/s':>14}{'backend steps/s':>17}{'ratio':>8}")
    for n in [int(s) for s in args.sizes.split(",")]:
        raw = raw_mujoco(desc, n, args.steps, cfg)
        for route in ("rollout", "loop", "fused"):
            be = backend_rate(lambda r, route=route: MujocoBackend(r, cfg, route=route), desc, n, args.steps)
            print(f"{'mujoco/' + route:<18}{n:>4}{raw:>14.0f}{be:>17.0f}{be / raw:>8.2f}")
        raw = raw_pybullet(desc, n, args.steps, cfg)
        be = backend_rate(lambda r: PybulletBackend(r, cfg), desc, n, args.steps)
        print(f"{'pybullet':<18}{n:>4}{raw:>14.0f}{be:>17.0f}{be / raw:>8.2f}")


if __name__ == "__main__":
    main()
