"""Training spread: how far apart two trainings of ONE body end, as the design search trains and refines it.

One fixed body (link lengths, m) with fixed motors is trained ``R`` times. Replica ``r`` is the body as a finalist
of the default spec's design search with search seed ``r``: its group is the body plus ``--mates`` bodies drawn by
the ``lhs`` sampler with that seed (every replica has other group mates), built with the same motors, trained from
the spec's init policy (the shipped prior) with the group seed ``r·1000``, then refined as built (zero-shot, the
fine-tuned and the init policy, the best feasible one kept: ``pipeline.context.refine``). Per replica it records the
CoT, velocity, peak actuator power and which policy was kept; the summary gives min / median / max and max/min of
the CoT over the replicas.

    python benchmarks/training_spread.py --body 0.318 0.350 --replicas 5 --out runs/spread/b0 \\
        --json docs/data/spread/training_spread_b0.json

``--paired 2`` adds ``pipeline_summary``: the body as the design search trains a finalist with ``[search] replicas =
2`` — two trainings, the best shipped — taking replicas r and r + R/2 as one pipeline training.

Replicas run ``--workers`` at a time (one torch thread each); a rerun with the same ``--out`` reuses finished
replicas (each writes ``replica.json`` last).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import attrs

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MOTORS = ("RobStride 03", "RobStride 04", "RobStride 04")


def run_replica(args: tuple) -> dict:
    """Train and refine the body once (replica ``seed``); the record of :func:`main`'s ``replicas``."""
    spec_path, body, motors, seed, mates, preset, out = args
    from glamdring_core import api
    from glamdring_core.actuators.catalog import load_catalog
    from glamdring_core.extend.registry import registry
    from glamdring_core.pipeline.context import Context, refine, robot_for, tuned_variant
    from glamdring_core.pipeline.synthesis import group_job, stage_bounds, train_and_evaluate
    from glamdring_core.robot.design import Morphology
    from glamdring_core.spec.loader import override
    from glamdring_core.training.prior import resolve_init

    out = Path(out)
    done = out / "replica.json"
    if done.exists():
        return json.loads(done.read_text())
    spec = override(api.load_spec(spec_path), preset=preset, seed=seed)
    ctx = Context(spec, out, load_catalog(spec.catalog.name), "mujoco", "local", 1, False)
    bounds = stage_bounds(ctx)
    ctx = attrs.evolve(ctx, init=resolve_init(spec, bounds))
    family = ctx.family
    acts = dict(zip(family.joint_types, (ctx.catalog.get(n) for n in motors), strict=True))
    others = registry("sampler").get("lhs")(bounds, mates, seed, family.rules)
    morphs = [Morphology(*body), *(Morphology(float(m.l_upper), float(m.l_lower)) for m in others)]
    variants = [tuned_variant(ctx, i, m, 0, acts, ctx.payload, record_motors=True) for i, m in enumerate(morphs)]
    job = group_job(ctx, 0, variants, bounds)
    t0 = time.time()
    group_metrics = train_and_evaluate(job)
    train_s = time.time() - t0
    rf = refine(ctx, 0, variants[0], acts, bounds, with_init=True)
    m = rf.metrics
    record = {
        "seed": seed, "body": list(body), "motors": list(motors),
        "mates": [[round(x.l_upper, 4), round(x.l_lower, 4)] for x in morphs[1:]],
        "feasible": rf.feasible, "policy_source": rf.policy_source, "cot": m.cot, "velocity": m.velocity,
        "max_actuator_power": m.max_actuator_power, "upright": m.upright,
        "group_cot": group_metrics[0].get("cot") if isinstance(group_metrics[0], dict) else None,
        "reasons": [r.to_dict() for r in rf.reasons], "train_seconds": round(train_s, 1),
        "robot_mass": robot_for(ctx, variants[0]).total_mass,
    }
    done.write_text(json.dumps(record, indent=1))
    return record


def summary(records: list[dict]) -> dict:
    """min / median / max of the CoT and velocity over the feasible replicas, and max/min of the CoT."""
    cots = sorted(r["cot"] for r in records if r["feasible"] and r["cot"] is not None)
    vels = sorted(r["velocity"] for r in records if r["feasible"])
    out = {"replicas": len(records), "feasible": len(cots),
           "policy_sources": [r["policy_source"] for r in records]}
    if cots:
        out |= {"cot_min": cots[0], "cot_median": statistics.median(cots), "cot_max": cots[-1],
                "cot_max_over_min": cots[-1] / cots[0], "velocity_min": vels[0], "velocity_max": vels[-1]}
    return out


def paired_summary(records: list[dict], per_body: int) -> dict:
    """The design search's outcome for the body with ``[search] replicas = per_body``: replicas split into
    consecutive blocks of ``len(records) // per_body`` seeds, and the best feasible CoT of replica ``r``,
    ``r + n``, … (one per block) is one pipeline training of the body (its best replica is the one shipped); min /
    median / max and max/min over those pipeline trainings."""
    n = len(records) // per_body
    outcomes = []
    for r in range(n):
        block = [records[r + j * n] for j in range(per_body)]
        cots = [b["cot"] for b in block if b["feasible"] and b["cot"] is not None]
        outcomes.append({"seeds": [b["seed"] for b in block], "cot": min(cots) if cots else None})
    ok = sorted(o["cot"] for o in outcomes if o["cot"] is not None)
    out: dict = {"per_body": per_body, "trainings": outcomes}
    if ok:
        out |= {"cot_min": ok[0], "cot_median": statistics.median(ok), "cot_max": ok[-1],
                "cot_max_over_min": ok[-1] / ok[0]}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--spec", default=str(ROOT / "specs" / "default.toml"))
    ap.add_argument("--body", type=float, nargs=2, required=True, metavar=("L_UPPER", "L_LOWER"), help="link lengths (m)")
    ap.add_argument("--motors", default=",".join(DEFAULT_MOTORS), help="catalogue names per joint type, comma-separated")
    ap.add_argument("--replicas", type=int, default=5)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--mates", type=int, default=3, help="other bodies in the group (the spec's group size − 1)")
    ap.add_argument("--preset", default=None,
                    help="training preset (default: the spec's own, keeping its [training.overrides] budget fields)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", required=True)
    ap.add_argument("--json", default=None, help="also write the document here (e.g. under docs/data)")
    ap.add_argument("--paired", type=int, default=None, metavar="R",
                    help="also summarise the body as a design search with [search] replicas = R trains it: the best "
                         "of replicas r, r + n, … (n = replicas / R) per pipeline training")
    a = ap.parse_args(argv)
    from glamdring_core import api
    motors = tuple(m.strip() for m in a.motors.split(","))
    jobs = [(a.spec, tuple(a.body), motors, s, a.mates, a.preset, str(Path(a.out) / f"r{s}"))
            for s in range(a.first_seed, a.first_seed + a.replicas)]
    t0 = time.time()
    with ProcessPoolExecutor(max_workers=a.workers) as pool:
        records = list(pool.map(run_replica, jobs))
    doc = {"benchmark": "training_spread", "spec": Path(a.spec).name, "preset": a.preset or "the spec's",
           "training_overrides": dict(api.load_spec(a.spec).training.overrides), "body": a.body,
           "motors": list(motors), "mates": a.mates, "wall_seconds": round(time.time() - t0, 1),
           "summary": summary(records), "replicas": records}
    if a.paired:
        doc["pipeline_summary"] = paired_summary(records, a.paired)
    text = json.dumps(doc, indent=1)
    print(text)
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
