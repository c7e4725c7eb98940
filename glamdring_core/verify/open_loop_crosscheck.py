"""Cross-engine regression: the same variant under the same open-loop CPG command in MuJoCo and PyBullet.

The command is the Hopf CPG controller plugin at zero increments (the paper's initial ω = 5 rad/s, μ = 1, trot,
and the env's initial joint-map scales), driven through the same training env in each backend. Compared
quantities: standing height after :data:`SETTLE_SECONDS` of standing under PD, mean forward velocity (x displacement
/ time) and mean per-actuator electrical power over the gait, each within :data:`TOLERANCES`, the regression
baseline (docs/simulators.md explains the engines' gaps).
"""

from __future__ import annotations

import math

import numpy as np

from glamdring_core.base.limits import check_api
from glamdring_core.env.reward import Band
from glamdring_core.env.vec_env import CPGVecEnv, EnvConfig
from glamdring_core.extend.registry import registry
from glamdring_core.robot.description import RobotDescription
from glamdring_core.sim.backend import SimConfig

SETTLE_SECONDS = 1.0
"""Standing time before measuring the standing height, and CPG settling time before measuring the gait (s)."""
TOLERANCES = {"standing_height": 0.05, "velocity": 0.10, "mean_actuator_power": 0.35}
"""standing height: relative (±5 %); velocity: absolute m/s; power: relative. Wide enough for the engines' known
differences (soft vs hard contacts, armature; docs/simulators.md)."""


def run_engine(name: str, desc: RobotDescription, seconds: float, cfg: SimConfig | None = None) -> dict[str, float]:
    """Standing height (m), and under the zero-increment Hopf CPG trot (the controller plugin, open loop) the mean
    forward velocity (m/s) and mean per-actuator electrical power (W) over ``seconds`` after settling."""

    cfg = cfg or SimConfig()
    b = registry("simulator").get(name)([desc], cfg, 0)
    try:
        st = b.reset()
        stance = desc.q_stance()[None]
        for _ in range(int(round(SETTLE_SECONDS / cfg.control_dt))):
            st = b.step(stance)
        h = float(st.base_height[0])
    finally:
        b.close()
    env = CPGVecEnv([desc], 1, Band(0.0, 10.0, 1e4), env=EnvConfig(episode_seconds=seconds + SETTLE_SECONDS + 1.0, init_omega=None,
                                                                  backend=name, init_joint_noise=0.0, randomize_phases=False), sim=cfg)
    try:
        env.reset()
        zero = np.zeros((1, env.action_dim))
        fell = False
        p, n = 0.0, 0
        x0 = 0.0
        settle = int(round(SETTLE_SECONDS / cfg.control_dt))
        for k in range(settle + int(round(seconds / cfg.control_dt))):
            env.step_async(zero)
            _, _, done, _ = env.step_wait()
            fell |= bool(done[0])
            if k == settle - 1:
                x0 = float(env.state.base_pos[0, 0])
            elif k >= settle:
                p += float(env.state.power[0].mean())
                n += 1
        v = (float(env.state.base_pos[0, 0]) - x0) / seconds
    finally:
        env.close()
    return {"standing_height": h, "velocity": v, "mean_actuator_power": p / max(n, 1), "fell": fell}


def crosscheck(desc: RobotDescription, seconds: float = 5.0) -> dict:
    """Compare MuJoCo and PyBullet on ``desc``; ``ok`` when every quantity is finite and within :data:`TOLERANCES`.
    ``seconds``: :data:`glamdring_core.base.limits.API` ``crosscheck seconds`` (ArgumentError otherwise)."""


    seconds = check_api("crosscheck", "seconds", seconds)
    mj = run_engine("mujoco", desc, seconds)
    pb = run_engine("pybullet", desc, seconds)
    finite = all(isinstance(v, bool) or math.isfinite(float(v)) for r in (mj, pb) for v in r.values())
    ok = finite and (
        abs(mj["standing_height"] - pb["standing_height"]) <= TOLERANCES["standing_height"] * mj["standing_height"]
        and abs(mj["velocity"] - pb["velocity"]) <= TOLERANCES["velocity"]
        and abs(mj["mean_actuator_power"] - pb["mean_actuator_power"])
        <= TOLERANCES["mean_actuator_power"] * max(mj["mean_actuator_power"], 1e-9)
        and not mj["fell"] and not pb["fell"]
    )
    return {"mujoco": mj, "pybullet": pb, "tolerances": dict(TOLERANCES), "ok": bool(ok)}
