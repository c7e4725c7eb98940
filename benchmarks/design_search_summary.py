"""Summarise synthesis runs of one spec over seeds: the selected design per run and the spread of the answer.

    python benchmarks/design_search_summary.py D0 D1 D2 D3 D4 --out docs/data/design_search/default.json

Per run: exit status, wall time, selected link lengths and motors, ``metrics`` (velocity, CoT electrical and
mechanical, max actuator power, payload margin, mass), the policy source, the screen (size, wall time, estimate
error), the finalists with their replicas and every trained body's replicas (``trained``); over the runs: min, max
and max/min of ``metrics.cot`` and, with ``[search] replicas`` > 1, the median and max over bodies of max/min
between one body's replicas. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def summarise(run: Path) -> dict:
    r = json.loads((run / "result.json").read_text())
    row: dict = {"run": str(run), "seed": r["spec"]["search"]["seed"], "status": r["status"],
                 "wall_seconds": r["wall_seconds"], "screen": r.get("screen"),
                 "variants_feasible": sum(v["feasible"] for v in r["variants"]), "variants": len(r["variants"])}
    if r["status"] == "feasible":
        d, m = r["design"], r["metrics"]
        row.update(upper=d["link_lengths"]["upper"], lower=d["link_lengths"]["lower"], actuators=d["actuators"],
                   cost_usd=d["actuator_cost_usd"], policy_source=d.get("policy_source"),
                   **{k: m[k] for k in ("velocity", "cot", "cot_mechanical", "max_actuator_power", "payload_margin",
                                        "total_mass")},
                   finalists=[{k: f.get(k) for k in ("variant", "policy_source", "cot", "velocity", "feasible",
                                                      "replicas", "replica_spread")}
                              for f in r.get("finalists") or []])
    engines = r.get("engines")
    if engines:
        row["engines"] = {"agree": engines.get("agree"),
                          **{e: {k: engines[e].get(k) for k in ("velocity", "cot", "feasible", "velocity_gap")}
                             for e in engines.get("required", []) if isinstance(engines.get(e), dict)},
                          "checked": [{"variant": c["design"]["variant"], "passed": c["passed"]}
                                      for c in engines.get("checked", [])]}
    row["trained"] = trained_replicas(run)
    return row


def trained_replicas(run: Path) -> list[dict]:
    """Every trained body's replicas as their group trainings ended (``evaluations.json``, the motors they trained
    with) and as built after the motor revisit (``revisit.json``): per body its link lengths and each replica's
    CoT, and max/min over its replicas — the training spread that the design search samples in every run."""
    variants = json.loads((run / "variants.json").read_text())
    evals = json.loads((run / "evaluations.json").read_text())
    revisit_path = run / "revisit.json"
    revisit = json.loads(revisit_path.read_text()) if revisit_path.exists() else [None] * len(variants)
    bodies: dict[int, dict] = {}
    for v, m, a in zip(variants, evals, revisit, strict=True):
        b = bodies.setdefault(v.get("body", v["index"]), {"upper": v["l_upper"], "lower": v["l_lower"],
                                                            "variants": [], "cot": [], "cot_as_built": []})
        b["variants"].append(v["index"])
        b["cot"].append(m.get("cot"))
        b["cot_as_built"].append(None if a is None or not a["feasible"] else a["metrics"].get("cot"))
    for b in bodies.values():
        ok = [c for c in b["cot"] if c is not None]
        b["cot_max_over_min"] = max(ok) / min(ok) if len(ok) > 1 else None
    return list(bodies.values())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, default=None, help="write the rows and the spread as JSON")
    args = ap.parse_args()
    rows = [summarise(r) for r in args.runs]
    cots = [r["cot"] for r in rows if r["status"] == "feasible" and r.get("cot") is not None]
    spread = {"n": len(rows), "feasible": len(cots), "cot_min": min(cots) if cots else None,
              "cot_max": max(cots) if cots else None,
              "cot_max_over_min": max(cots) / min(cots) if cots else None}
    print("| seed | status | wall (s) | l_u, l_l (m) | motors (hr / hp / k) | v̄ (m/s) | CoT | CoT mech | max P (W) | "
          "policy |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if r["status"] != "feasible":
            print(f"| {r['seed']} | {r['status']} | {r['wall_seconds']:.0f} | | | | | | | |")
            continue
        a = r["actuators"]
        print(f"| {r['seed']} | {r['status']} | {r['wall_seconds']:.0f} | {r['upper']:.3f}, {r['lower']:.3f} | "
              f"{a['hip_roll']} / {a['hip_pitch']} / {a['knee']} | {r['velocity']:.3f} | {r['cot']:.3f} | "
              f"{r['cot_mechanical']:.3f} | {r['max_actuator_power']:.1f} | {r['policy_source']} |")
    pairs = [b["cot_max_over_min"] for r in rows for b in r["trained"] if b["cot_max_over_min"] is not None]
    if pairs:
        spread["body_replicas_max_over_min"] = {"n": len(pairs), "median": sorted(pairs)[len(pairs) // 2],
                                                "max": max(pairs)}
    print(json.dumps(spread))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"runs": rows, "spread": spread}, indent=1) + "\n")


if __name__ == "__main__":
    main()
