"""The paper's Table "Emergent gaits": the gait of every design found, best and worst per gait, a random baseline."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from glamdring_core import schemas
from glamdring_core.errors import BundleError, FieldError
from glamdring_core.experiments.common import (
    ExperimentOptions,
    ExperimentResult,
    claim_dir,
    experiment_spec,
    header,
    options_dict,
    pct,
    run_synthesis,
    write_csv,
)
from glamdring_core.experiments.paper import (
    ABLATION_SPECS,
    GO2_LINK_LENGTH,
    PAPER_GAITS,
    PAPER_RANDOM_BASELINE,
    PAYLOAD_SPEC,
    RANDOM_BASELINE_SAMPLES,
)
from glamdring_core.plots import finish, subplots
from glamdring_core.result_record import RunResult
from glamdring_core.rundir import read_json, write_json, write_text


def _gait_fields(phases: Sequence[float]) -> dict[str, Any]:
    from glamdring_core.gaits import classify

    m = classify(list(phases))
    return {"phases": [float(p) for p in phases], "gait": m.gait, "distance": m.distance,
            "relative_phases": list(m.relative_phases), "distances": dict(m.all_distances)}


def collect_designs(roots: Sequence[Path]) -> list[dict[str, Any]]:
    """Every evaluated design under ``roots``: each variant of a synthesis (``result.json``), each fixed-geometry
    baseline (``baseline.json`` + ``evaluation.json``) and each payload-test variant at its training payload, with
    its feasibility verdict and the classification of its time-averaged phase row."""
    designs: list[dict[str, Any]] = []
    seen: set[Path] = set()
    for root in roots:
        root = Path(root)
        if not root.exists():
            continue
        for p in sorted(root.rglob("result.json")):
            if p.resolve() in seen:
                continue
            seen.add(p.resolve())
            try:
                r = RunResult.from_dict(read_json(p), str(p))
            except BundleError:
                continue  # not a synthesis result (or a damaged one): nothing to collect
            selected = r.design.variant if r.design is not None else None
            label = Path(str(r.spec.get("source", "spec"))).stem
            for v in r.variants:
                designs.append({"source": "synthesis", "run": str(p.parent), "spec": label,
                                "seed": r.spec["search"]["seed"], "index": v["index"],
                                "l_upper": v["link_lengths"]["upper"], "l_lower": v["link_lengths"]["lower"],
                                "velocity": v["metrics"]["velocity"], "upright": v["metrics"]["upright"],
                                "feasible": bool(v["feasible"]), "selected": v["index"] == selected,
                                **_gait_fields(v["gait"]["phases"])})
        for p in sorted(root.rglob("baseline.json")):
            d = p.parent
            if p.resolve() in seen or not (d / "evaluation.json").exists() or not (d / "verdict.json").exists():
                continue
            seen.add(p.resolve())
            meta, m = read_json(p), read_json(d / "evaluation.json", schemas.EVALUATION)[0]
            designs.append({"source": d.name, "run": str(d), "spec": Path(str(meta["spec"].get("source", ""))).stem,
                            "seed": meta["spec"]["search"]["seed"], "index": 0, "l_upper": GO2_LINK_LENGTH,
                            "l_lower": GO2_LINK_LENGTH, "velocity": m["velocity"], "upright": m["upright"],
                            "feasible": bool(read_json(d / "verdict.json")["feasible"]), "selected": False,
                            **_gait_fields(m["phases"])})
        for p in sorted(root.rglob("eval_*pct.json")):
            if p.parent.name != "zeroshot" or p.resolve() in seen:
                continue
            data = read_json(p)
            if pct(data.get("train_fraction", -1)) != pct(data.get("eval_fraction", -2)):
                continue
            seen.add(p.resolve())
            for v in data["variants"]:
                designs.append({"source": f"payload train {pct(data['train_fraction'])} %", "run": str(p.parent.parent),
                                "spec": PAYLOAD_SPEC, "seed": data["seed"], "index": v["index"],
                                "l_upper": v["l_upper"], "l_lower": v["l_lower"], "velocity": v["velocity"],
                                "upright": v["upright"], "feasible": bool(v["envelope_ok"]), "selected": False,
                                **_gait_fields(v["phases"])})
    return designs


def best_worst(designs: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Mapping[str, Any] | None]]:
    """Per canonical gait, the design classified as it with the smallest (B) and the largest (W) distance."""
    from glamdring_core.gaits import GAIT_NAMES

    out: dict[str, dict[str, Mapping[str, Any] | None]] = {}
    for g in GAIT_NAMES:
        sel = [d for d in designs if d["gait"] == g]
        out[g] = {"B": min(sel, key=lambda d: d["distance"]) if sel else None,
                  "W": max(sel, key=lambda d: d["distance"]) if sel else None}
    return out


def run_gaits(opts: ExperimentOptions, include: Sequence[Path] = ()) -> ExperimentResult:
    """The paper's § Gait-like coordination and Table "Best match converged phase patterns"."""
    from glamdring_core.gaits import random_baseline_distance

    out = opts.out
    include = [Path(p) for p in include]
    for p in include:
        if not p.is_dir():
            raise FieldError("<cli>", "--include", str(p), "an existing directory of experiment or synthesis runs",
                             "not a directory")
    claim_dir(out, "gaits")
    roots = [out, *include]
    designs = collect_designs(roots)
    if not designs:
        opts.say("gaits: no sub-runs found; running the ablation syntheses")
        for name in ABLATION_SPECS:
            for seed in opts.seed_list:
                run_synthesis(experiment_spec(name, opts.preset, seed), out / name / f"s{seed}" / "glamdring", opts)
        designs = collect_designs(roots)
    out.mkdir(parents=True, exist_ok=True)
    baseline = random_baseline_distance(RANDOM_BASELINE_SAMPLES, seed=0)
    feasible = [d for d in designs if d["feasible"]]
    bw, bw_all = best_worst(feasible), best_worst(designs)
    return _write_gaits(opts, designs, feasible, bw, bw_all, baseline)


def _gait_row(gait: str, kind: str, source: str, lu: float, ll: float, v: float, dist: float,
              phases: Sequence[float], where: str = "") -> str:
    ph = "[" + ", ".join(f"{p:.2f}" for p in phases) + "]"
    return f"| {gait.capitalize()} {kind} | {source} | ({lu:.3f}, {ll:.3f}) | {v:.3f} | {dist:.4f} | {ph} | {where} |"


def _gait_table(bw: Mapping[str, Mapping[str, Any]], with_paper: bool) -> list[str]:
    lines = ["| Gait | Source | (l_u, l_l) (m) | v̄ (m/s) | Dist. | φ_0j (rad) | run |", "|---|---|---|---|---|---|---|"]
    for g, pair in bw.items():
        for kind in ("B", "W"):
            d = pair[kind]
            if d is None:
                lines.append(f"| {g.capitalize()} {kind} | ours | — | — | — | — | no design classified {g} |")
            else:
                lines.append(_gait_row(g, kind, "ours", d["l_upper"], d["l_lower"], d["velocity"], d["distance"],
                                       d["phases"], f"{d['source']} {d['spec']} s{d['seed']} v{d['index']}"))
        if with_paper:
            for pg, kind, lu, ll, v, dist, ph in PAPER_GAITS:
                if pg == g:
                    lines.append(_gait_row(g, kind, "paper", lu, ll, v, dist, ph))
    return lines


def _write_gaits(opts: ExperimentOptions, designs: list[dict[str, Any]], feasible: list[dict[str, Any]],
                 bw: Mapping[str, Any], bw_all: Mapping[str, Any], baseline: float) -> ExperimentResult:
    from glamdring_core.gaits import GAIT_NAMES

    out = opts.out
    lines = ["# Gait-like coordination: best/worst match per canonical gait", "", header("gaits", opts),
             f"{len(feasible)} feasible designs of {len(designs)} evaluated (every sampled variant of every synthesis, "
             "the fixed-geometry baselines and the payload-test variants at their training payload found in the run "
             "directories). Distance: Euclidean norm over the four legs of the circular differences of the relative "
             "phases p_j = φ_0j/2π mod 1 to the gait's (cycles); B = best (smallest), W = worst (largest) among the "
             "designs nearest to that gait.", "",
             f"Random-phase baseline distance (computed, {RANDOM_BASELINE_SAMPLES:,} Monte-Carlo samples): "
             f"**{baseline:.4f}**; the paper quotes ≈ {PAPER_RANDOM_BASELINE}.", "",
             "## Feasible designs (ours) and the paper's table", ""]
    lines += _gait_table(bw, with_paper=True)
    lines += ["", "## Counts", "", "| Gait | feasible designs | mean dist. (feasible) | all designs | mean dist. (all) |",
              "|---|---|---|---|---|"]
    counts = {}
    for g in GAIT_NAMES:
        f = [d["distance"] for d in feasible if d["gait"] == g]
        a = [d["distance"] for d in designs if d["gait"] == g]
        counts[g] = {"feasible": len(f), "all": len(a), "mean_feasible": float(np.mean(f)) if f else None,
                     "mean_all": float(np.mean(a)) if a else None}
        mf = f"{np.mean(f):.4f}" if f else "—"
        ma = f"{np.mean(a):.4f}" if a else "—"
        lines.append(f"| {g} | {len(f)} | {mf} | {len(a)} | {ma} |")
    below = sum(d["distance"] < baseline for d in feasible)
    lines += ["", f"{below}/{len(feasible)} feasible designs lie closer to a canonical gait than the random baseline.",
              "", "## All evaluated designs (pre-filter)", ""]
    lines += _gait_table(bw_all, with_paper=False)
    write_text(out / "table.md", "\n".join(lines) + "\n")
    fields = ["source", "spec", "seed", "index", "l_upper", "l_lower", "velocity", "upright", "feasible", "selected",
              "gait", "distance", "phases", "relative_phases", "distances", "run"]
    write_csv(out / "gaits.csv", designs, fields)
    data = {"experiment": "gaits", "options": options_dict(opts), "random_baseline": baseline,
            "random_baseline_samples": RANDOM_BASELINE_SAMPLES, "designs": designs,
            "best_worst": bw, "best_worst_all": bw_all, "counts": counts, "closer_than_baseline": below,
            "paper": {"table": [dict(zip(("gait", "kind", "l_upper", "l_lower", "velocity", "distance", "phases"), r, strict=True))
                                for r in PAPER_GAITS], "random_baseline": PAPER_RANDOM_BASELINE}}
    write_json(out / "gaits.json", data)
    _plot_gaits(out / "gaits.png", designs, baseline)
    summary = (f"gaits: {len(feasible)}/{len(designs)} designs feasible, {below} closer than the random baseline "
               f"{baseline:.3f}; table {out / 'table.md'}")
    files = {"table": out / "table.md", "csv": out / "gaits.csv", "json": out / "gaits.json", "plot": out / "gaits.png"}
    return ExperimentResult("gaits", out, files, summary, data)


def _plot_gaits(path: Path, designs: Sequence[Mapping[str, Any]], baseline: float) -> Path:
    from glamdring_core.gaits import GAIT_NAMES

    fig, ax = subplots(figsize=(8, 4.8), constrained_layout=True)
    for g, col in zip(GAIT_NAMES, ("tab:blue", "tab:orange", "tab:green", "tab:red"), strict=True):
        f = [d for d in designs if d["gait"] == g and d["feasible"]]
        n = [d for d in designs if d["gait"] == g and not d["feasible"]]
        ax.scatter([d["velocity"] for d in f], [d["distance"] for d in f], color=col, s=30, label=f"{g} (feasible)")
        ax.scatter([d["velocity"] for d in n], [d["distance"] for d in n], facecolors="none", edgecolors=col, s=18,
                   alpha=0.6, label=f"{g} (infeasible)")
    ax.axhline(baseline, color="k", ls="--", lw=1, label=f"random baseline {baseline:.3f} (computed)")
    ax.axhline(PAPER_RANDOM_BASELINE, color="0.5", ls=":", lw=1, label=f"paper's baseline ≈ {PAPER_RANDOM_BASELINE}")
    ax.set_xlabel("mean forward velocity (m/s)")
    ax.set_ylabel("distance to nearest canonical gait (cycles)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.suptitle("Nearest canonical gait of every evaluated design")
    finish(fig, path, dpi=110)
    return path
