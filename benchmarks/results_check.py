"""Check the numbers of docs/results.md § 6 (the paper's three findings) against their data files in docs/data.

    python benchmarks/results_check.py [--results docs/results.md] [--data docs/data]

Every number this script knows how to recompute is recomputed from ``payload32/payload.json`` and
``gaits/gaits.json`` and compared with the text of § 6: the payload table's cells (variants passing velocity +
power / also an envelope, per training and evaluation payload), the envelope gap counts, the gait table's
feasible counts and start distances (median and max, two decimals), the gait test's design count and range, the
classified totals and the random baseline. Exit 0 when all agree; 1 with one line per mismatch. CI runs it
(``.ci/run``), so a § 6 number edited away from its data fails the build.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

GAIT_ROWS = {
    "sweep v_min 0.3, 0.6 × P_max 40, 100 W": ("v0.3_p100", "v0.3_p40", "v0.6_p100", "v0.6_p40"),
    "sweep v_min 1.0 × P_max 40, 100 W": ("v1_p100", "v1_p40"),
    "(0.538, 0.448) m at v_min 0.8 / 1.2": ("pair_v0.8", "pair_v1.2"),
    "v_min 0.3, 100 W / v_min 1.0, 40 W": ("v0.3_p100_scratch", "v1_p40_scratch"),
    "random phases, seeds 0 and 1": ("random_s0", "random_s1"),
    "random phases, seed 0": ("random_scratch_s0",),
    "pace": ("pace_start",),
    "bound": ("bound_start",),
}
"""The gait table's rows (their first cell) and the gait-test settings (``spec`` in gaits.json) each one pools."""


def section(text: str, number: int) -> str:
    """The text of ``## <number>.`` up to the next ``## `` heading."""
    m = re.search(rf"^## {number}\..*?(?=^## |\Z)", text, flags=re.S | re.M)
    if m is None:
        raise SystemExit(f"results.md has no section {number}")
    return m.group(0)


def table_rows(text: str, first_cell: str) -> list[list[str]]:
    """The cells of every Markdown table row of ``text`` whose first cell is ``first_cell``."""
    rows = []
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells and cells[0] == first_cell:
            rows.append(cells)
    return rows


def counts(cell: str) -> tuple[int, int]:
    """``"25 / **23**"`` → (25, 23)."""
    a, b = re.findall(r"\d+", cell.split("(")[0])[:2]
    return int(a), int(b)


def check_payload(s6: str, payload: dict, problems: list[str]) -> None:
    cells = {(c["train_fraction"], c["eval_fraction"]): c for c in payload["summary"]}
    gaps = []
    for ev in payload["eval_fractions"]:
        label = f"{round(ev * 100):d} %"
        rows = table_rows(s6, label)
        if not rows:
            problems.append(f"payload table: no row for evaluation payload {label}")
            continue
        for tr, cell in zip(payload["train_fractions"], rows[0][1:], strict=False):
            c = cells[(tr, ev)]
            want = (c["n_velocity_power"], c["n_envelope"])
            gaps.append(want[0] - want[1])
            if counts(cell) != want:
                problems.append(f"payload table {label}, trained at {round(tr * 100)} %: says {counts(cell)}, "
                                f"data {want}")
    zero, other = sum(g == 0 for g in gaps), [g for g in gaps if g > 0]
    claim = f"gap is 0 in {zero} of {len(gaps)} cells and {min(other, default=0)}–{max(other, default=0)}"
    if claim not in " ".join(s6.split()):
        problems.append(f"payload text: expected '{claim}' (from the data)")


def _dist(values: list[float]) -> str:
    return f"{statistics.median(values):.2f} ({max(values):.2f})"


def check_gaits(s6: str, gaits: dict, problems: list[str]) -> None:
    designs = [d for d in gaits["designs"] if d["source"] == "gait test"]
    for label, specs in GAIT_ROWS.items():
        rows = table_rows(s6, label)
        pooled = [d for d in designs if d["spec"] in specs]
        if not rows or not pooled:
            problems.append(f"gait table: no row '{label}' or no data for {specs}")
            continue
        cells = rows[0]
        feasible = sum(d["feasible"] for d in pooled)
        said = re.findall(r"\d+", cells[3])[:2]
        if [int(x) for x in said] != [feasible, len(pooled)]:
            problems.append(f"gait table '{label}': feasible / designs says {said}, data {feasible} / {len(pooled)}")
        want = _dist([d["start_distance"] for d in pooled])
        if cells[-1] != want:
            problems.append(f"gait table '{label}': distance says {cells[-1]}, data {want}")
    start = [d["start_distance"] for d in designs]
    flat = " ".join(s6.split())
    claim = (f"{len(designs)} gait-test designs over {len({d['spec'] for d in designs})} settings end "
             f"{min(start):.2f}–{max(start):.2f} cycles from their start pattern (median {statistics.median(start):.2f}; "
             f"random baseline {gaits['random_baseline']:.2f})")
    if claim not in flat:
        problems.append(f"findings table (3): expected '{claim}'")
    classified = gaits["designs"]
    feas = [d for d in classified if d["feasible"]]
    by = {g: sum(d["gait"] == g for d in feas) for g in ("trot", "bound", "pace", "walk")}
    claim = (f"classifies {len(classified)} designs, {len(feas)} of them feasible ({by['trot']} trot, {by['bound']} "
             f"bound, {by['pace']} pace, {by['walk']} walk)")
    if claim not in flat:
        problems.append(f"gait text: expected '{claim}'")
    if f"random-phase baseline is {gaits['random_baseline']:.3f}" not in flat:
        problems.append(f"gait text: random-phase baseline is {gaits['random_baseline']:.3f} in the data")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=ROOT / "docs" / "results.md")
    ap.add_argument("--data", type=Path, default=ROOT / "docs" / "data")
    a = ap.parse_args(argv)
    s6 = section(a.results.read_text(encoding="utf-8"), 6)
    problems: list[str] = []
    check_payload(s6, json.loads((a.data / "payload32" / "payload.json").read_text()), problems)
    check_gaits(s6, json.loads((a.data / "gaits" / "gaits.json").read_text()), problems)
    for p in problems:
        print(f"{a.results}: § 6: {p}")
    if not problems:
        print(f"{a.results}: § 6 agrees with {a.data}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
