"""Summarise runs of the paper's pipeline (``glamdring run SPEC --pipeline paper``): per run its verdict, every
variant's evaluation and every group's late-training fall fraction, and the counts the paper-method issue asks for
(variants upright and feasible across the runs, the worst group's late falls).

    python benchmarks/paper_pipeline_summary.py P0 P1 P2 --out docs/data/paper/pipeline_quick_k8.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def summarise(run: Path) -> dict:
    """One run's record: ``spec`` (its source), ``seed``, ``K``, ``method`` (mode and the training settings that
    differ from the paper), ``status``, ``variants`` and ``groups``."""
    r = json.loads((run / "result.json").read_text())
    spec = r["spec"]
    pipeline = r.get("pipeline") or {"mode": "glamdring", "departures": []}
    variants = [{"index": v["index"], "group": v["group"], "l_upper": v["link_lengths"]["upper"],
                 "l_lower": v["link_lengths"]["lower"], "velocity": v["metrics"]["velocity"],
                 "cot": v["metrics"].get("cot"), "cot_mechanical": v["metrics"].get("cot_mechanical"),
                 "upright": v["metrics"]["upright"], "feasible": v["feasible"], "reasons": v["reasons"]}
                for v in r["variants"]]
    return {"run": str(run), "spec": spec.get("source"), "seed": spec["search"]["seed"], "K": spec["search"]["K"],
            "method": {"mode": pipeline["mode"],
                       "training": {k: spec["training"][k] for k in ("action_mode", "log_std_init", "anneal_after",
                                                                    "log_std_final", "lr_final_fraction")},
                       "init": spec["training"]["init"],
                       "departures": [d["what"] for d in pipeline["departures"]]},
            "status": r["status"], "cot": (r.get("metrics") or {}).get("cot"),
            "velocity": (r.get("metrics") or {}).get("velocity"), "wall_seconds": r.get("wall_seconds"),
            "variants": variants,
            "groups": [{"group": t["group"], "fall_fraction_last20": t.get("fall_fraction_last20")}
                       for t in r.get("training", [])]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    runs = [summarise(r) for r in args.runs]
    variants = [v for r in runs for v in r["variants"]]
    falls = [g["fall_fraction_last20"] for r in runs for g in r["groups"] if g["fall_fraction_last20"] is not None]
    summary = {"runs": len(runs), "feasible_runs": sum(r["status"] == "feasible" for r in runs),
               "variants": len(variants), "upright": sum(v["upright"] for v in variants),
               "feasible": sum(v["feasible"] for v in variants),
               "group_falls_min": min(falls, default=None), "group_falls_max": max(falls, default=None),
               "groups_at_most_0_3": sum(f <= 0.3 for f in falls), "groups": len(falls)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"benchmark": "paper_pipeline_summary", "summary": summary, "runs": runs},
                                   indent=1) + "\n")
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
