"""Learning study: one training configuration measured over several groups × seeds (docs/history.md, docs/results.md § 3).

For each search seed S and group G of a spec (K variants in groups of 4), train group G exactly as the synthesis
does (same variants, PD gains, seed ``S·1000 + G``, checkpoint selection), with the configuration's overrides of
:class:`~glamdring_core.spec.presets.TrainingConfig` (``--train key=value``) and
:class:`~glamdring_core.env.reward.RewardConfig` (``--reward key=value``), then evaluate its variants (10 s, MuJoCo)
and check them against the catalogue. Prints one JSON document: per group, every variant's velocity, upright flag
and feasibility, the fall fraction over the last 20 % of training and the time to quality (training seconds until
a checkpoint evaluation has 3 of 4 variants upright at ≥ 0.5 m/s).

    python benchmarks/learning_study.py --name A --seeds 0 1 --groups 0 1 2 --out runs/study/A \\
        --train log_std_init=-1.5 --reward velocity_reward=band
    python benchmarks/learning_study.py --table runs/study/A/study.json     # the Markdown table
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import attrs
import numpy as np
from common import QUALITY_SPEED, QUALITY_VARIANTS, spec_group  # the suite's time-to-quality bar

ROOT = Path(__file__).resolve().parents[1]


def _value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    if text in ("true", "false"):
        return text == "true"
    if text == "none":
        return None
    return text


def _pairs(items: list[str]) -> dict:
    return {k: _value(v) for k, v in (i.split("=", 1) for i in items)}


def time_to_quality(log: dict, n_variants: int = 4, need: int = QUALITY_VARIANTS,
                    speed: float = QUALITY_SPEED) -> float | None:
    """Training seconds until a checkpoint evaluation had ``need`` variants upright at ≥ ``speed`` (None: never)."""
    walls = dict(zip(log.get("timesteps", []), log.get("wall_seconds", []), strict=True))
    for sel in log.get("selection", []):
        ok = sum(1 for v, up in zip(sel["velocity"], sel["upright"], strict=True) if up and v >= speed)
        if ok >= min(need, n_variants):
            return walls.get(sel["timesteps"])
    return None


def run_one(args: tuple) -> dict:
    spec_path, seed, group, k, preset, train_over, reward_over, zeta, out = args
    from glamdring_core import api
    from glamdring_core.judge.feasibility import check_variant
    from glamdring_core.spec.loader import override
    from glamdring_core.training.group_job import evaluate_job
    from glamdring_core.training.group_training import train_group
    from glamdring_core.training.policy_files import load_policy

    if zeta is not None:
        import glamdring_robot_quadruped.pd as pd

        pd.tune_pd.__defaults__ = (pd.PDConstants(zeta=zeta), None)
    spec = override(api.load_spec(spec_path), preset=preset, seed=seed, k=k)
    ctx, variants, job = spec_group(spec, group, Path(out) / f"s{seed}")
    job = attrs.evolve(job, cfg=attrs.evolve(job.cfg, **train_over), reward=attrs.evolve(job.reward, **reward_over))
    t0 = time.time()
    directory = train_group(job)
    wall = time.time() - t0
    policy, meta = load_policy(directory)
    metrics = evaluate_job(job, policy)
    log = json.loads((directory / "training.json").read_text())
    t = spec.task
    members = [v for v in variants if v.group == group]
    rows = []
    for v, m in zip(members, metrics, strict=True):
        verdict = check_variant(m, t.v_min, t.v_max, t.p_max, ctx.catalog, ctx.margin)
        rows.append({"index": v.index, "links": [round(v.l_upper, 3), round(v.l_lower, 3)],
                     "velocity": round(m.velocity, 3), "upright": m.upright, "feasible": verdict.feasible,
                     "max_power": round(m.max_actuator_power, 1)})
    return {"seed": seed, "group": group, "wall_seconds": round(wall, 1), "timesteps": meta.get("num_timesteps"),
            "final_fall_fraction": log.get("final_fall_fraction"), "time_to_quality_s": time_to_quality(log),
            "selected_timesteps": (log.get("selected") or {}).get("timesteps"), "variants": rows}


def summarise(groups: list[dict]) -> dict:
    up = [sum(v["upright"] for v in g["variants"]) for g in groups]
    feas = [sum(v["feasible"] for v in g["variants"]) for g in groups]
    fastest = [max([v["velocity"] for v in g["variants"] if v["upright"]] or [0.0]) for g in groups]
    quality = [sum(1 for v in g["variants"] if v["upright"] and v["velocity"] >= QUALITY_SPEED) for g in groups]
    falls = [g["final_fall_fraction"] for g in groups if g["final_fall_fraction"] is not None]
    return {"groups": len(groups), "upright_per_group": up, "feasible_per_group": feas,
            "upright_at_0.5_per_group": quality, "fastest_upright_per_group": fastest,
            "final_fall_fraction_per_group": [g["final_fall_fraction"] for g in groups],
            "mean_final_fall_fraction": float(np.mean(falls)) if falls else None,
            "time_to_quality_s": [g["time_to_quality_s"] for g in groups]}


def markdown(doc: dict) -> str:
    """One configuration's table for the docs: a row per group, then the spread."""
    lines = [f"**{doc['name']}** — `{' '.join(doc['train'] + doc['reward']) or 'defaults'}`", "",
             "| seed | group | v̄ per variant (m/s; ✘ fell) | feasible | upright | fastest upright | falls, last 20 % | time to quality |",
             "|---|---|---|---|---|---|---|---|"]
    for g in doc["per_group"]:
        vs = ", ".join(f"{v['velocity']:.2f}{'' if v['upright'] else ' ✘'}" for v in g["variants"])
        feas = sum(v["feasible"] for v in g["variants"])
        up = sum(v["upright"] for v in g["variants"])
        fastest = max([v["velocity"] for v in g["variants"] if v["upright"]] or [0.0])
        ff = "—" if g["final_fall_fraction"] is None else f"{g['final_fall_fraction']:.2f}"
        ttq = "never" if g["time_to_quality_s"] is None else f"{g['time_to_quality_s']:.0f} s"
        lines.append(f"| {g['seed']} | {g['group']} | {vs} | {feas}/4 | {up}/4 | {fastest:.2f} | {ff} | {ttq} |")
    s = doc["summary"]
    feas, up, fast = s["feasible_per_group"], s["upright_per_group"], s["fastest_upright_per_group"]
    falls = [f for f in s["final_fall_fraction_per_group"] if f is not None]
    lines += ["", f"Total: {sum(feas)}/{4 * len(feas)} feasible (per group {min(feas)}–{max(feas)}), "
                  f"{sum(up)}/{4 * len(up)} upright, fastest upright per group {min(fast):.2f}–{max(fast):.2f} m/s, "
                  f"training falls over the last 20 % {min(falls):.2f}–{max(falls):.2f} (mean {np.mean(falls):.2f}).", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    if argv and argv[0] == "--table":  # python benchmarks/learning_study.py --table runs/study/*/study.json
        for path in argv[1:]:
            print(markdown(json.loads(Path(path).read_text())))
        return 0
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--name", required=True)
    ap.add_argument("--spec", default=str(ROOT / "specs" / "default.toml"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--groups", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--k", type=int, default=12)
    ap.add_argument("--preset", default="quick")
    ap.add_argument("--train", nargs="*", default=[], help="TrainingConfig overrides key=value")
    ap.add_argument("--reward", nargs="*", default=[], help="RewardConfig overrides key=value")
    ap.add_argument("--zeta", type=float, default=None, help="PD damping ratio (PDConstants.zeta)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    jobs = [(a.spec, s, g, a.k, a.preset, _pairs(a.train), _pairs(a.reward), a.zeta, a.out)
            for s in a.seeds for g in a.groups]
    with ProcessPoolExecutor(a.workers) as pool:
        groups = list(pool.map(run_one, jobs))
    doc = {"name": a.name, "train": a.train, "reward": a.reward, "zeta": a.zeta, "preset": a.preset,
           "summary": summarise(groups), "per_group": groups}
    Path(a.out).mkdir(parents=True, exist_ok=True)
    (Path(a.out) / "study.json").write_text(json.dumps(doc, indent=2))
    json.dump(doc, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
