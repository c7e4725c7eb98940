"""The benchmark suite of issue 9: one table (or one JSON object) comparing glamdring with raw physics and naive SB3.

Run by hand, never in CI: ``python benchmarks/run.py [--quick] [--json]``. ``--quick`` (< 3 min on an idle 2-core
machine) uses fewer steps, a 60 s time-to-walk budget and the ``smoke`` preset for the synthesis rows; the full run
uses a 5 min budget, ``--preset quick`` for the synthesis row and K up to 16. Numbers are noisy on a shared machine:
compare the ratios of one run. Results are recorded in ``docs/performance.md`` ("Benchmark suite").

Rows: (1) bare engine loop of the default robot; (2) ``CPGVecEnv`` collection at batch 1/8/32/64 under random
actions; (3) SB3 PPO end to end with the quick preset's PPO config over ``CPGVecEnv`` vs over a ``DummyVecEnv`` of
per-env gym envs; (4) time-to-walk and time-to-quality (3 of 4 variants upright at ≥ 0.5 m/s) of the default
spec's group 0; (5) ``glamdring run`` wall time, peak RSS and
scaling in K (smoke preset with a per-group step budget large enough that training, not start-up, dominates;
a least-squares line wall = a + b·K with its R²) and workers, and one ``standard`` group trained alone.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import common as c

from glamdring_core.spec.presets import PRESETS

TARGETS = {"env_over_raw": 0.8, "ppo_over_naive": 5.0, "ppo_over_raw_control": 0.4, "time_to_walk_s": 300.0,
           "time_to_quality_s": 300.0, "peak_rss_mb": 2048.0}
"""The throughput issue's targets (env ≥ 80 % of raw physics at n = 32, PPO ≥ 5× naive and ≥ 40 % of the raw
control-step rate; issue 9 had 50 % and 3×); walk in ≤ 5 min, one worker ≤ 2 GB; the learning issue's: 3 of 4
variants upright at ≥ 0.5 m/s in ≤ 5 min of training."""
REPEATS = 3
"""Interleaved (raw, env) measurement pairs per batch size; the env row reports the median pair's ratio."""
SIZES = (1, 8, 32, 64)
ENV_BATCH = 32
"""The batch size of the headline ``env_over_raw`` (the throughput issue's target row)."""
MODES = {
    # raw physics steps, env-steps per batch size, timed PPO updates, time-to-walk budget (s), synthesis preset, Ks
    # K-scaling runs use the smoke preset with ``scale_steps`` PPO steps per group, so that training (which is what
    # grows with K) and not process start-up dominates; ``group`` is the preset of the one-group row (None: skipped).
    "quick": dict(raw=60_000, env=16_000, updates=2, walk_s=60.0, quality_s=60.0, preset="smoke", ks=(4, 8),
                  scale_steps=8_192, group=None),
    "full": dict(raw=200_000, env=30_000, updates=5, walk_s=300.0, quality_s=480.0, preset="quick", ks=(8, 16, 32),
                 scale_steps=32_768, group="standard"),
}


ROWS = ("raw", "env", "ppo", "walk", "quality", "synthesis", "scaling", "group")
"""The row groups of the suite, in table order; ``--rows`` picks some of them."""


def measure(mode: str, rows: tuple[str, ...] = ROWS) -> dict[str, Any]:
    """Run the measurements of ``rows`` in ``mode`` and return the JSON object (keys of the rows left out absent)."""
    m = MODES[mode]
    started = time.perf_counter()
    robot = c.default_robot()
    ppo_cfg = PRESETS["quick"]
    out: dict[str, Any] = {"mode": mode, "rows": list(rows)}
    if "raw" in rows or "env" in rows:
        raw = c.raw_physics(robot, m["raw"])
        out.update({"raw_physics_steps_per_s": raw["mujoco"], "raw_physics_steps_per_s_by_engine": raw})
    if "env" in rows:
        env = {n: c.env_over_raw(robot, n, max(20, m["env"] // n), m["raw"] // 2, REPEATS) for n in SIZES}
        batch = ENV_BATCH  # the headline env row (the target row); the preset's own batch is in the table
        out.update({
            "env_collection": {str(n): r for n, r in env.items()},
            "env_batch": batch, "env_control_steps_per_s": env[batch]["control"],
            "env_physics_steps_per_s": env[batch]["physics"], "env_over_raw": env[batch]["over_raw"]})
    if "ppo" in rows:
        ppo = c.ppo_pair(ppo_cfg, m["updates"], m["raw"])
        out.update({"ppo_n_envs": ppo_cfg.n_envs, "ppo_steps_per_s": ppo["batched"],
                    "naive_ppo_steps_per_s": ppo["naive"], "ppo_over_naive": ppo["ratio"],
                    "naive_fused_ppo_steps_per_s": ppo["naive_fused"], "ppo_over_naive_fused": ppo["ratio_fused"],
                    "raw_control_steps_per_s": ppo["raw_control"], "ppo_over_raw_control": ppo["over_raw_control"]})
    if "walk" in rows:
        walk = c.time_to_walk(m["walk_s"])
        out.update({"time_to_walk_s": walk["seconds"], "time_to_walk": {**walk, "budget_s": m["walk_s"]}})
    if "quality" in rows:
        quality = c.time_to_quality(m["quality_s"])
        out.update({"time_to_quality_s": quality["seconds"],
                    "time_to_quality": {**quality, "budget_s": m["quality_s"], "speed": c.QUALITY_SPEED,
                                        "variants": c.QUALITY_VARIANTS}})
    if "synthesis" in rows:
        preset_run = c.synthesis_run(m["preset"], workers=2)  # the default on this 2-core machine: one group per core
        out.update({"peak_rss_mb": preset_run["peak_rss_mb"], "synthesis": preset_run})
    if "scaling" in rows:
        budget = {"total_timesteps": m["scale_steps"]}
        smoke = [c.synthesis_run("smoke", k, overrides=budget) for k in m["ks"]]
        two_workers = c.synthesis_run("smoke", m["ks"][-1], workers=2, overrides=budget)
        fit = c.linear_fit([p["k"] for p in smoke], [p["wall_s"] for p in smoke])
        out.update({"scaling": smoke + [two_workers],
                    "scaling_fit": {**fit, "seconds_per_variant": fit["slope"],
                                    "intercept_fraction_at_max_k": fit["intercept"] / smoke[-1]["wall_s"]}})
    if "group" in rows:
        out["group"] = c.group_run(m["group"]) if m["group"] else None
    out["bench_peak_rss_mb"] = c.self_peak_rss_mb()
    out["wall_s"] = time.perf_counter() - started
    return out


def check(key: str, value: float | None) -> str:
    """'ok' / 'MISSED' against :data:`TARGETS` (ratios must reach the target, times and memory stay below it)."""
    higher = key in ("env_over_raw", "ppo_over_naive", "ppo_over_raw_control")
    goal = f"({'≥' if higher else '≤'} {TARGETS[key]:g})"
    if value is None:
        return f"not reached {goal}"
    ok = value >= TARGETS[key] if higher else value <= TARGETS[key]
    return f"{'ok' if ok else 'MISSED'} {goal}"


def _time_row(r: dict[str, Any], key: str, label: str) -> tuple[str, ...]:
    w = r[key]
    best = max((max(p["velocities"]) for p in w["curve"]), default=float("nan"))
    value = f"{w['seconds']:.0f} s" if w["seconds"] is not None else "null"
    return ("4 learn", f"{label} ({w['budget_s']:.0f} s budget)", value, f"{w['timesteps']:,} steps, max v̄ {best:.2f}",
            check(f"{key}_s", w["seconds"]))


def rows(r: dict[str, Any]) -> list[tuple[str, ...]]:
    """The table rows: (section, measurement, value, ratio, target) of the measurements present in ``r``."""
    out = [("1 raw", f"{e} bare step loop, physics/s", f"{v:,.0f}", "", "")
           for e, v in r.get("raw_physics_steps_per_s_by_engine", {}).items()]
    for n, e in r.get("env_collection", {}).items():
        target = check("env_over_raw", e["over_raw"]) if int(n) == r["env_batch"] else ""
        out.append(("2 env", f"CPGVecEnv n={n}: control/s | physics/s", f"{e['control']:,.0f} | {e['physics']:,.0f}",
                    f"{e['over_raw']:.2f} of raw", target))
    if "ppo_steps_per_s" in r:
        n = r["ppo_n_envs"]
        out += [("3 PPO", f"PPO over CPGVecEnv (n={n}), env-steps/s", f"{r['ppo_steps_per_s']:,.0f}",
                 f"{r['ppo_over_naive']:.2f}× naive", check("ppo_over_naive", r["ppo_over_naive"])),
                ("3 PPO", "PPO env-steps/s over the raw control-step rate", f"{r['raw_control_steps_per_s']:,.0f}",
                 f"{r['ppo_over_raw_control']:.2f} of raw control", check("ppo_over_raw_control", r["ppo_over_raw_control"])),
                ("3 PPO", f"PPO over DummyVecEnv of {n} gym envs (numpy path)", f"{r['naive_ppo_steps_per_s']:,.0f}", "", ""),
                ("3 PPO", f"PPO over DummyVecEnv of {n} gym envs (fused path)", f"{r['naive_fused_ppo_steps_per_s']:,.0f}",
                 f"{r['ppo_over_naive_fused']:.2f}×", "")]
    if "time_to_walk" in r:
        out.append(_time_row(r, "time_to_walk", f"train s to one variant upright at v̄ ≥ {c.WALK_SPEED} m/s"))
    if "time_to_quality" in r:
        out.append(_time_row(r, "time_to_quality", f"train s to {c.QUALITY_VARIANTS}/4 upright at v̄ ≥ {c.QUALITY_SPEED} m/s"))
    s = r.get("synthesis")
    if s:
        out.append(("5 run", f"glamdring run --preset {s['preset']}, {s['workers']} workers: wall | peak RSS",
                    f"{s['wall_s']:.1f} s | {s['peak_rss_mb']:.0f} MB", "", check("peak_rss_mb", s["peak_rss_mb"])))
    g = r.get("group")
    if g:
        out.append(("5 group", f"glamdring train --group 0 --preset {g['preset']}: wall | peak RSS",
                    f"{g['wall_s']:.1f} s | {g['peak_rss_mb']:.0f} MB", "", check("peak_rss_mb", g["peak_rss_mb"])))
    if "scaling" in r:
        base = r["scaling"][0]
        for p in r["scaling"]:
            steps = p.get("overrides", {}).get("total_timesteps")
            out.append(("5 scale", f"smoke K={p['k']} ({steps:,} steps/group), workers={p['workers']}: wall",
                        f"{p['wall_s']:.1f} s", f"{p['wall_s'] / base['wall_s']:.2f}× K={base['k']}", ""))
        f = r["scaling_fit"]
        out.append(("5 scale", "linear fit wall = a + b·K (workers=1)", f"b = {f['slope']:.2f} s/variant",
                    f"a = {f['intercept']:.1f} s, R² = {f['r2']:.3f}", ""))
    return out


def print_table(r: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"glamdring benchmarks ({r['mode']}, {r['wall_s']:.0f} s)")
    for col in ("", "measurement", "value", "ratio", "target"):
        t.add_column(col, no_wrap=True)
    for row in rows(r):
        t.add_row(*row)
    Console(width=160).print(t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small budgets (< 3 min on an idle 2-core machine)")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    ap.add_argument("--rows", nargs="+", default=list(ROWS), metavar="ROW",
                    help=f"measure only these rows ({', '.join(ROWS)}); e.g. --rows quality")
    args = ap.parse_args()
    names = tuple(x for arg in args.rows for x in arg.split(",") if x)
    unknown = sorted(set(names) - set(ROWS))
    if unknown:
        ap.error(f"--rows: unknown {', '.join(unknown)}; allowed: {', '.join(ROWS)}")
    result = measure("quick" if args.quick else "full", tuple(r for r in ROWS if r in names))
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print_table(result)


if __name__ == "__main__":
    main()
