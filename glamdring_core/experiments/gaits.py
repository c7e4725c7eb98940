"""The paper's Table "Emergent gaits": the gait of every design found, best and worst per gait, a random baseline."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from glamdring_core.base import schemas
from glamdring_core.base.atomic_io import read_json, write_json, write_text
from glamdring_core.base.errors import BundleError, FieldError
from glamdring_core.base.figures import finish, subplots
from glamdring_core.bundle.record import RunResult
from glamdring_core.env.gaits import (
    CANONICAL_GAITS,
    GAIT_NAMES,
    circular_differences,
    classify,
    initial_phases,
    random_baseline_distance,
)
from glamdring_core.experiments.common import (
    ExperimentOptions,
    ExperimentResult,
    claim_dir,
    executor_for,
    experiment_spec,
    header,
    options_dict,
    pct,
    write_csv,
)
from glamdring_core.experiments.paper import (
    GAIT_SWEEP,
    GAIT_SWEEP_K,
    GO2_LINK_LENGTH,
    PAPER_GAITS,
    PAPER_RANDOM_BASELINE,
    PAYLOAD_SPEC,
    RANDOM_BASELINE_SAMPLES,
    GaitSetting,
)
from glamdring_core.experiments.payload import trained_rows
from glamdring_core.pipeline.context import Context, tuned_variant
from glamdring_core.pipeline.synthesis import group_jobs, run_group_jobs, stage_bounds, stage_variants
from glamdring_core.robot.design import Morphology, nominal_actuators
from glamdring_core.spec.fingerprint import check_run_dir
from glamdring_core.spec.loader import Spec, bundled_spec, spec_from_dict
from glamdring_core.spec.resolved import spec_to_toml_dict
from glamdring_core.training.prior import resolve_init


def _gait_fields(phases: Sequence[float], init_gait: str = "trot",
                 start: Sequence[float] | None = None) -> dict[str, Any]:
    """The classification of a time-averaged phase row, and how far it ended from its start pattern
    (``start_distance``, cycles, the same norm as the gait distances; ``start`` relative phases, default the
    canonical ``init_gait``)."""

    m = classify(list(phases))
    s = np.asarray(CANONICAL_GAITS[init_gait] if start is None else start, dtype=float)
    moved = float(np.linalg.norm(circular_differences(np.asarray(m.relative_phases), s)))
    return {"phases": [float(p) for p in phases], "gait": m.gait, "distance": m.distance,
            "relative_phases": list(m.relative_phases), "distances": dict(m.all_distances),
            "init_gait": init_gait, "start_phases": [float(x) for x in s], "start_distance": moved}


def sweep_spec(setting: GaitSetting, preset: str) -> Spec:
    """The spec of one gait-test setting: the default spec with the setting's v_min, P_max, start pattern, init
    and seed; K = :data:`GAIT_SWEEP_K` Latin-hypercube bodies, or its one fixed body."""

    data = spec_to_toml_dict(experiment_spec(PAYLOAD_SPEC, preset, setting.seed, init=setting.init))
    data["task"].update(v_min=float(setting.v_min), p_max=float(setting.p_max))
    data["controller"]["init_gait"] = setting.init_gait
    k = GAIT_SWEEP_K if setting.links is None else 1
    data["search"].update(K=k, group_size=k)
    return spec_from_dict(data, str(bundled_spec(PAYLOAD_SPEC)))


def run_sweep(opts: ExperimentOptions, settings: Sequence[GaitSetting] = GAIT_SWEEP) -> None:
    """Train every setting of the gait test into ``DIR/sweep/<name>`` (all groups batched through the executor,
    each finished group kept) and write each setting's classified designs to ``designs.json``."""


    runs, jobs = [], []
    for s in settings:
        spec = sweep_spec(s, opts.preset)
        ctx = Context.create(spec, opts.out / "sweep" / s.name, opts.backend, opts.executor, opts.workers,
                             opts.progress)
        check_run_dir(ctx.out, ctx.spec, ctx.backend)
        bounds = stage_bounds(ctx)
        ctx = attrs.evolve(ctx, init=resolve_init(spec, bounds))
        fixed = None if s.links is None else [
            tuned_variant(ctx, 0, Morphology(*s.links), 0, nominal_actuators(ctx.family.joint_types, spec.catalog.name), ctx.payload)]
        variants = stage_variants(ctx, bounds, fixed)
        runs.append((s, ctx, variants))
        jobs += group_jobs(ctx, variants, bounds)
    todo = [j for j in jobs if not (Path(j.out_dir) / "evaluation.json").exists()]
    if todo:
        opts.say(f"gaits: training {len(todo)} group(s) of {len(settings)} settings")
        run_group_jobs(executor_for(opts), todo, opts.progress)
    for s, ctx, variants in runs:
        rows = trained_rows(ctx, variants)
        start = ctx.initial_phases or CANONICAL_GAITS["trot"]
        write_json(ctx.out / "designs.json", {"setting": attrs.asdict(s), "start_phases": list(start),
                                              "init_used": ctx.init.mode if ctx.init else "scratch",
                                              "variants": rows})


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
            start_gait = str((r.spec.get("controller") or {}).get("init_gait", "trot"))
            start = initial_phases(start_gait, int(r.spec["search"]["seed"]))
            for v in r.variants:
                designs.append({"source": "synthesis", "run": str(p.parent), "spec": label,
                                "seed": r.spec["search"]["seed"], "index": v["index"],
                                "l_upper": v["link_lengths"]["upper"], "l_lower": v["link_lengths"]["lower"],
                                "velocity": v["metrics"]["velocity"], "upright": v["metrics"]["upright"],
                                "feasible": bool(v["feasible"]), "selected": v["index"] == selected,
                                "init": r.spec["training"].get("init", "prior"),
                                **_gait_fields(v["gait"]["phases"], start_gait, start)})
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
        for p in sorted(root.rglob("designs.json")):
            if p.resolve() in seen:
                continue
            seen.add(p.resolve())
            data = read_json(p)
            s = data["setting"]
            for v in data["variants"]:
                designs.append({"source": "gait test", "run": str(p.parent), "spec": s["name"], "seed": s["seed"],
                                "index": v["index"], "l_upper": v["l_upper"], "l_lower": v["l_lower"],
                                "velocity": v["velocity"], "upright": v["upright"], "feasible": bool(v["envelope_ok"]),
                                "selected": False, "init": data["init_used"], "v_min": s["v_min"], "p_max": s["p_max"],
                                **_gait_fields(v["phases"], s["init_gait"], data["start_phases"])})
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

    out: dict[str, dict[str, Mapping[str, Any] | None]] = {}
    for g in GAIT_NAMES:
        sel = [d for d in designs if d["gait"] == g]
        out[g] = {"B": min(sel, key=lambda d: d["distance"]) if sel else None,
                  "W": max(sel, key=lambda d: d["distance"]) if sel else None}
    return out


def run_gaits(opts: ExperimentOptions, include: Sequence[Path] = (),
              settings: Sequence[GaitSetting] = GAIT_SWEEP) -> ExperimentResult:
    """The paper's § Gait-like coordination and Table "Best match converged phase patterns", with a test that can
    fail: the gait test's ``settings`` (:data:`GAIT_SWEEP`: a spec sweep and start-pattern controls) trained into
    ``DIR/sweep``, and every design found there and under ``include`` classified."""

    out = opts.out
    include = [Path(p) for p in include]
    for p in include:
        if not p.is_dir():
            raise FieldError("<cli>", "--include", str(p), "an existing directory of experiment or synthesis runs",
                             "not a directory")
    claim_dir(out, "gaits")
    run_sweep(opts, settings)
    designs = collect_designs([out, *include])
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
              "", "## The gait test: where the phases start and where they end", "",
              "One row per setting of the gait test (``DIR/sweep``): its task, where the policy starts (prior or "
              "scratch) and the CPG's start pattern; the nearest canonical gait of each feasible design, and how far "
              "the designs ended from their start pattern (median of ``start_distance``, cycles; 0 = kept exactly, "
              f"the random baseline {baseline:.3f} = no memory of it).", "",
              "| setting | v_min (m/s) | P_max (W) | init | start | feasible / designs | gaits (feasible) "
              "| median dist. to start | median dist. to gait |", "|---|---|---|---|---|---|---|---|---|"]
    sweep = sweep_summary(designs)
    for row in sweep:
        gaits = ", ".join(f"{g} {n}" for g, n in row["gaits"].items() if n) or "—"
        med_s = "—" if row["median_start_distance"] is None else f"{row['median_start_distance']:.3f}"
        med_g = "—" if row["median_distance"] is None else f"{row['median_distance']:.3f}"
        lines.append(f"| {row['setting']} | {row['v_min']:g} | {row['p_max']:g} | {row['init']} | {row['init_gait']} "
                     f"| {row['feasible']}/{row['designs']} | {gaits} | {med_s} | {med_g} |")
    lines += ["", "## All evaluated designs (pre-filter)", ""]
    lines += _gait_table(bw_all, with_paper=False)
    write_text(out / "table.md", "\n".join(lines) + "\n")
    fields = ["source", "spec", "seed", "index", "l_upper", "l_lower", "velocity", "upright", "feasible", "selected",
              "gait", "distance", "phases", "relative_phases", "distances", "init", "init_gait", "start_distance",
              "run"]
    write_csv(out / "gaits.csv", designs, fields)
    data = {"experiment": "gaits", "options": options_dict(opts), "random_baseline": baseline,
            "random_baseline_samples": RANDOM_BASELINE_SAMPLES, "designs": designs,
            "best_worst": bw, "best_worst_all": bw_all, "counts": counts, "closer_than_baseline": below,
            "sweep": sweep, "n_feasible": len(feasible),
            "paper": {"table": [dict(zip(("gait", "kind", "l_upper", "l_lower", "velocity", "distance", "phases"), r, strict=True))
                                for r in PAPER_GAITS], "random_baseline": PAPER_RANDOM_BASELINE}}
    write_json(out / "gaits.json", data)
    _plot_gaits(out / "gaits.png", designs, baseline)
    summary = (f"gaits: {len(feasible)}/{len(designs)} designs feasible, {below} closer than the random baseline "
               f"{baseline:.3f}; table {out / 'table.md'}")
    files = {"table": out / "table.md", "csv": out / "gaits.csv", "json": out / "gaits.json", "plot": out / "gaits.png"}
    return ExperimentResult("gaits", out, files, summary, data)


def sweep_summary(designs: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per gait-test setting: its task, init and start pattern, design counts, the gaits of its feasible designs
    and the medians of their distance to the start pattern and to the nearest gait (None without feasible ones)."""

    out = []
    for name in dict.fromkeys(d["spec"] for d in designs if d["source"] == "gait test"):
        sel = [d for d in designs if d["source"] == "gait test" and d["spec"] == name]
        ok = [d for d in sel if d["feasible"]]
        out.append({"setting": name, "v_min": sel[0]["v_min"], "p_max": sel[0]["p_max"], "init": sel[0]["init"],
                    "init_gait": sel[0]["init_gait"], "designs": len(sel), "feasible": len(ok),
                    "gaits": {g: sum(d["gait"] == g for d in ok) for g in GAIT_NAMES},
                    "median_start_distance": float(np.median([d["start_distance"] for d in ok])) if ok else None,
                    "median_distance": float(np.median([d["distance"] for d in ok])) if ok else None})
    return out


def _plot_gaits(path: Path, designs: Sequence[Mapping[str, Any]], baseline: float) -> Path:

    """Left: every design's distance to its nearest canonical gait against its velocity, by gait. Right: the gait
    test's designs, distance to the start pattern against distance to the nearest gait, by start pattern (a design
    that kept its start sits on the left edge)."""
    fig, (ax, ax2) = subplots(1, 2, figsize=(11, 4.6), constrained_layout=True, gridspec_kw={"width_ratios": [3, 2]})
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
    ax.set_title("nearest canonical gait of every evaluated design", fontsize=9)
    test = [d for d in designs if d["source"] == "gait test"]
    starts = list(dict.fromkeys(d["init_gait"] for d in test))
    colors = {"trot": "tab:orange", "walk": "tab:blue", "pace": "tab:green", "bound": "tab:red", "random": "tab:purple"}
    for s in starts:
        for init, marker in (("prior", "o"), ("scratch", "^")):
            sel = [d for d in test if d["init_gait"] == s and d["init"] == init]
            if not sel:
                continue
            f = [d for d in sel if d["feasible"]]
            n = [d for d in sel if not d["feasible"]]
            ax2.scatter([d["start_distance"] for d in f], [d["distance"] for d in f], marker=marker, s=30,
                        color=colors.get(s, "k"), label=f"start {s}, {init} (feasible)")
            ax2.scatter([d["start_distance"] for d in n], [d["distance"] for d in n], marker=marker, s=18,
                        facecolors="none", edgecolors=colors.get(s, "k"), alpha=0.6)
    ax2.axhline(baseline, color="k", ls="--", lw=1)
    ax2.axvline(baseline, color="k", ls="--", lw=1)
    ax2.set_xlabel("distance to the start pattern (cycles)")
    ax2.set_ylabel("distance to nearest canonical gait (cycles)")
    ax2.set_ylim(bottom=0)
    ax2.set_xlim(0, max(ax2.get_ylim()[1], 1.1 * baseline))
    ax2.grid(alpha=0.3)
    ax2.set_title("gait test: kept or moved (hollow: infeasible)", fontsize=9)
    if test:
        ax2.legend(fontsize=6)
    finish(fig, path, dpi=110)
    return path
