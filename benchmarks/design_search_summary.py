"""Summarise synthesis runs of one spec over seeds: the selected design per run and the spread of the answer.

    python benchmarks/design_search_summary.py D0 D1 D2 D3 D4 --out docs/data/design_search/default.json

Per run: exit status, wall time, selected link lengths and motors, ``metrics`` (velocity, CoT electrical and
mechanical, max actuator power, payload margin, mass), the policy source and the screen (size, wall time, estimate
error); over the runs: min, max and max/min of ``metrics.cot``. Prints a Markdown table.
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
                   finalists=[{k: f[k] for k in ("variant", "policy_source", "cot", "velocity", "feasible")}
                              for f in r.get("finalists") or []])
    return row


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
    print(json.dumps(spread))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"runs": rows, "spread": spread}, indent=1) + "\n")


if __name__ == "__main__":
    main()
