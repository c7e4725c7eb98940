"""How the screen's size N moves the design search's pre-training answer, over seeds.

    python benchmarks/screen_size.py specs/default.toml --seeds 0 1 2 --sizes 128 256 512 2048 --out OUT

For each seed one screen of max(sizes) bodies is evaluated (``OUT/sSEED/screen.json``); a screen of N bodies is its
first N (the Sobol sequence is the same, so a smaller screen is a prefix of a larger one). Per (seed, N): the as-built
check of the 4·K best bodies (``screen_rebuilt_N.json``) and the best as-built score — the answer the screen alone
would give, before any training — with the wall time of the screen and the check. Prints one JSON document (also
``OUT/screen_size.json``): per seed and N the best body, motors and score, and per N the spread over seeds and the
gap to the best score any (seed, N) found.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import attrs


def main() -> None:
    from glamdring_core.pipeline import design_search as ds
    from glamdring_core.pipeline.context import Context
    from glamdring_core.pipeline.synthesis import stage_bounds
    from glamdring_core.spec.loader import load_spec
    from glamdring_core.training.prior import resolve_init

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("spec", type=Path)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--sizes", type=int, nargs="+", default=[128, 256, 512, 2048])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    base = load_spec(args.spec)
    n_max = max(args.sizes)
    rows = []
    for seed in args.seeds:
        spec = attrs.evolve(base, search=attrs.evolve(base.search, seed=seed, screen=n_max))
        out = args.out / f"s{seed}"
        ctx = Context.create(spec, out, "mujoco", workers=args.workers)
        bounds = stage_bounds(ctx)
        ctx = attrs.evolve(ctx, init=resolve_init(spec, bounds))
        t0 = time.time()
        bodies, _ = ds.stage_screen(ctx, bounds, print)
        per_body = (time.time() - t0) / len(bodies)
        for n in sorted(args.sizes):
            t1 = time.time()
            prefix = bodies[:n]
            sub = attrs.evolve(ctx, out=out / f"n{n}")
            sub.out.mkdir(parents=True, exist_ok=True)
            rebuilt, errors = ds.stage_rebuild(sub, bounds, prefix, print)
            best = ds.ranked(sub, rebuilt)[0]
            assert best.best is not None
            rows.append({"seed": seed, "n": n, "upper": best.l_upper, "lower": best.l_lower,
                         "actuators": best.best.actuators, "score": best.score, "velocity": best.metrics.velocity,
                         "screen_seconds_est": per_body * n, "check_seconds": time.time() - t1,
                         "meeting_spec": sum(b.score is not None for b in prefix)})
    best_any = min(r["score"] for r in rows)
    summary = {}
    for n in sorted(args.sizes):
        s = [r["score"] for r in rows if r["n"] == n]
        summary[str(n)] = {"seeds": len(s), "min": min(s), "max": max(s), "max_over_min": max(s) / min(s),
                           "worst_over_best_any": max(s) / best_any}
    doc = {"spec": str(args.spec), "objective": base.task.objective, "rows": rows, "by_n": summary,
           "best_any": best_any}
    (args.out / "screen_size.json").write_text(json.dumps(doc, indent=1) + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
