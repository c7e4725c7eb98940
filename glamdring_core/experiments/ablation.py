"""The paper's Table "Ablation": co-design vs the Go2 geometry with its own and with GLAMDRING's motors."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.base import schemas
from glamdring_core.base.atomic_io import read_json, write_json, write_text
from glamdring_core.base.errors import GlamdringError
from glamdring_core.base.figures import finish, subplots
from glamdring_core.env.observation import EnvConfig
from glamdring_core.evaluation.rollouts import VariantMetrics
from glamdring_core.experiments.common import (
    ExperimentOptions,
    ExperimentResult,
    claim_dir,
    executor_for,
    experiment_spec,
    header,
    marks,
    mean_std,
    options_dict,
    pm,
    run_synthesis,
    spec_key,
    write_csv,
)
from glamdring_core.experiments.paper import (
    ABLATION_SPECS,
    BASELINE_SEED_OFFSET,
    FAIL_MARKS,
    GO2_LINK_LENGTH,
    GO2_MOTOR,
    METHOD_LABELS,
    METHODS,
    PAPER_ABLATION,
    SPEC_LABELS,
)
from glamdring_core.judge.feasibility import check_with_actuators
from glamdring_core.judge.ranking import better_or_equal, score_with_actuators
from glamdring_core.pipeline.context import Context, evaluate_policy, robot_for, training_reward, tuned_variant
from glamdring_core.pipeline.synthesis import Outcome, run_group_jobs, stage_bounds
from glamdring_core.robot.design import Morphology
from glamdring_core.robot.family import default_layout
from glamdring_core.spec.fingerprint import fingerprint
from glamdring_core.spec.loader import Spec
from glamdring_core.training.group_job import GroupJob
from glamdring_core.training.prior import resolve_init


def _baseline_fingerprint(spec: Spec, backend: str, motors: Mapping[str, str]) -> str:
    blob = json.dumps({"run": fingerprint(spec, backend), "motors": dict(motors), "l": GO2_LINK_LENGTH}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def baseline_job(spec: Spec, out: Path, actuators: Mapping[str, Any], opts: ExperimentOptions) -> GroupJob:
    """A fixed-geometry baseline (thigh = calf = :data:`GO2_LINK_LENGTH`) with fixed ``actuators``: TunePD, the
    stance pose, and a one-variant training job with the spec's preset budget, built and trained with the motors it
    is judged with, started from the same init as the co-design (the spec's ``[training] init``: the shipped
    prior by default) and trained with the same reward (:func:`~glamdring_core.pipeline.context.training_reward`), its
    link lengths observed over the same box. Writes ``out/baseline.json``; refuses a
    directory that holds a baseline of another spec, backend or motor set."""
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(spec, out, load_catalog(spec.catalog.name), opts.backend, opts.executor, opts.workers, opts.progress)
    names = {j: actuators[j].name for j in default_layout().joint_types}
    fp = _baseline_fingerprint(spec, opts.backend, names)
    meta_path = out / "baseline.json"
    if meta_path.exists():
        old = read_json(meta_path, schemas.FINGERPRINT)["fingerprint"]
        if old != fp:
            raise GlamdringError(f"{out}: this directory holds a baseline of a different spec, backend or motors "
                                 f"(fingerprint {old} ≠ {fp}); use another --out or delete it")
    bounds = stage_bounds(ctx)

    ctx = attrs.evolve(ctx, init=resolve_init(spec, bounds))
    variant = tuned_variant(ctx, 0, Morphology(GO2_LINK_LENGTH, GO2_LINK_LENGTH), 0, actuators, ctx.payload)
    robot = robot_for(ctx, variant, actuators=actuators)
    if not meta_path.exists():
        write_json(meta_path, {"fingerprint": fp, "spec": spec.to_dict(), "backend": opts.backend,
                               "variant": variant.to_dict(), "actuators": names})
    return GroupJob(group=0, robots=(robot,), band=ctx.band, cfg=spec.training_config, reward=training_reward(ctx),
                    out_dir=str(out), seed=spec.search.seed * 1000 + BASELINE_SEED_OFFSET, backend=opts.backend,
                    bounds=ctx.observation_bounds(bounds), progress=opts.progress,
                    catalog=spec.catalog.name, margin=spec.catalog.margin, objective=spec.task.objective,
                    env=EnvConfig(controller=spec.controller.name, init_phases=ctx.initial_phases),
                    init_dir=None if ctx.prior is None else str(ctx.prior.directory))


def _codesign_record(spec_name: str, seed: int, outcome: Outcome, run_dir: Path, root: Path) -> dict[str, Any]:
    r = outcome.result
    rec: dict[str, Any] = {"spec": spec_name, "seed": seed, "method": "glamdring", "dir": str(run_dir.relative_to(root))}
    if r.design is not None and r.metrics is not None and r.gait is not None:
        m, d = r.metrics, r.design
        rec.update(status="ok", velocity=m.velocity, cot=m.cot, cot_mechanical=m.cot_mechanical, feasible=True,
                   policy_source=d.policy_source, max_actuator_power=m.max_actuator_power,
                   upright=m.upright, fails=[], reasons=[], l_upper=d.link_lengths["upper"],
                   l_lower=d.link_lengths["lower"],
                   actuators=dict(d.actuators), phases=r.gait.phases)
    else:
        checks: set[str] = set()
        fpath = run_dir / "feasibility.json"
        if fpath.exists():
            checks = {x["check"] for v in read_json(fpath) for x in v["reasons"]}
        rec.update(status="infeasible", velocity=None, cot=None, cot_mechanical=None, feasible=False,
                   max_actuator_power=None, upright=None, fails=sorted(checks), reasons=list(r.reasons),
                   l_upper=None, l_lower=None, actuators=None, phases=None)
    return rec


def _baseline_record(spec_name: str, seed: int, method: str, spec: Spec, job: GroupJob, actuators: Mapping[str, Any],
                     root: Path) -> dict[str, Any]:
    out = Path(job.out_dir)
    m, source = VariantMetrics.from_dict(read_json(out / "evaluation.json", schemas.EVALUATION)[0]), "trained"
    t = spec.task
    ok, reasons = check_with_actuators(m, actuators, t.v_min, t.v_max, t.p_max, spec.catalog.margin)
    if job.init_dir is not None:  # the co-design may keep its init policy as built; so may the baseline

        init_path = out / "init_evaluation.json"
        if not init_path.exists():
            write_json(init_path, evaluate_policy(job, Path(job.init_dir)).to_dict())
        mi = VariantMetrics.from_dict(read_json(init_path, schemas.METRICS))
        oki, ri = check_with_actuators(mi, actuators, t.v_min, t.v_max, t.p_max, spec.catalog.margin)

        def score(x: VariantMetrics) -> float | None:
            return score_with_actuators(t.objective, x, dict(actuators), spec.catalog.margin, t.v_min, t.v_max)

        if oki and (not ok or not better_or_equal(t.objective, score(m), score(mi))):
            m, ok, reasons, source = mi, oki, ri, "init"
    write_json(out / "verdict.json", {"feasible": ok, "reasons": [r.to_dict() for r in reasons],
                                      "policy_source": source})
    return {"spec": spec_name, "seed": seed, "method": method, "dir": str(out.relative_to(root)),
            "status": "ok" if ok else "fail", "velocity": m.velocity, "cot": m.cot if ok else None,
            "raw_cot": m.cot, "cot_mechanical": m.cot_mechanical, "policy_source": source,
            "feasible": ok, "max_actuator_power": m.max_actuator_power, "upright": m.upright,
            "fails": sorted({r.check for r in reasons}), "reasons": [r.message for r in reasons],
            "l_upper": GO2_LINK_LENGTH, "l_lower": GO2_LINK_LENGTH,
            "actuators": {j: actuators[j].name for j in default_layout().joint_types}, "phases": list(m.phases)}


def ablation_cell(recs: Sequence[Mapping[str, Any]], n: int) -> dict[str, Any]:
    """Aggregate one (spec, method) over seeds: v over seeds that measured one, CoT over seeds passing every check."""
    measured = [r for r in recs if r["velocity"] is not None]
    ok = [r for r in recs if r["status"] == "ok" and r["cot"] is not None]
    na = [r for r in recs if r["status"] == "n/a"]
    fails = [c for r in recs if r["status"] in ("fail", "infeasible") for c in r["fails"]]
    v = [r["velocity"] for r in measured]
    c = [r["cot"] for r in ok]
    cell: dict[str, Any] = {"n_seeds": n, "n_measured": len(measured), "n_ok": len(ok), "n_na": len(na),
                            "v_mean": mean_std(v)[0] if v else None, "v_std": mean_std(v)[1] if v else None,
                            "cot_mean": mean_std(c)[0] if c else None, "cot_std": mean_std(c)[1] if c else None,
                            "marks": marks(fails)}
    if len(na) == n:
        cell["v_text"], cell["cot_text"] = "n/a", "n/a"
        return cell
    if not measured:
        cell["v_text"], cell["cot_text"] = "no feasible design", "no feasible design"
        return cell
    cell["v_text"] = pm(v) + ("" if len(measured) == n else f" [{len(measured)}/{n}]")
    if len(ok) == len(measured):
        cell["cot_text"] = pm(c) + ("" if len(ok) == n else f" [{len(ok)}/{n}]")
    elif not ok:
        cell["cot_text"] = "NA" + cell["marks"]
    else:
        cell["cot_text"] = f"{pm(c)} [{len(ok)}/{n}; others NA{cell['marks']}]"
    return cell


def _paper_cell(spec_name: str, method: str) -> tuple[str, str]:
    if spec_name not in PAPER_ABLATION:
        return "—", "—"
    vm, vs, cm, cs, mark = PAPER_ABLATION[spec_name][method]
    d = 2 if vm >= 1.0 and spec_name == "power40w" else 3
    return f"{vm:.{d}f} ± {vs:.{d}f}", (f"{cm:.3f} ± {cs:.3f}" if cm is not None else "NA" + mark)


def run_ablation(opts: ExperimentOptions, specs: Sequence[str] = ABLATION_SPECS) -> ExperimentResult:
    """The paper's Table "Ablation": (a) co-design, (b) fixed Go2 geometry with GO-M8010-6 on every joint,
    (c) the same geometry with the motors co-design chose (per joint type; "n/a" where (a) is infeasible)."""
    out = opts.out
    out.mkdir(parents=True, exist_ok=True)
    records: list[dict[str, Any]] = []
    pending: list[tuple[str, int, str, Spec, GroupJob, dict[str, Any]]] = []
    claim_dir(out, "ablation")
    for spec_name in specs:
        for seed in opts.seed_list:
            spec = experiment_spec(spec_name, opts.preset, seed)
            name = spec_key(spec_name)
            base = out / name / f"s{seed}"
            outcome = run_synthesis(spec, base / "glamdring", opts)
            records.append(_codesign_record(name, seed, outcome, base / "glamdring", out))
            catalog = load_catalog(spec.catalog.name)
            own = {j: catalog.get(GO2_MOTOR) for j in default_layout().joint_types}
            pending.append((name, seed, "go2_own_motor", spec, baseline_job(spec, base / "go2_own_motor", own, opts), own))
            if outcome.result.design is not None:
                chosen = {j: catalog.get(outcome.result.design.actuators[j]) for j in default_layout().joint_types}
                job = baseline_job(spec, base / "go2_glamdring_motor", chosen, opts)
                pending.append((name, seed, "go2_glamdring_motor", spec, job, chosen))
            else:
                records.append({"spec": name, "seed": seed, "method": "go2_glamdring_motor", "status": "n/a",
                                "velocity": None, "cot": None, "cot_mechanical": None, "max_actuator_power": None,
                                "feasible": None, "fails": [], "reasons": [], "dir": None})
    todo = [p[4] for p in pending if not (Path(p[4].out_dir) / "evaluation.json").exists()]
    if todo:
        opts.say(f"training {len(todo)} fixed-geometry baseline(s)")
        run_group_jobs(executor_for(opts), todo, opts.progress)
    for name, seed, method, spec, job, acts in pending:
        records.append(_baseline_record(name, seed, method, spec, job, acts, out))
    specs = [spec_key(s) for s in specs]
    order = {(s, m): i for i, (s, m) in enumerate((s, m) for s in specs for m in METHODS)}
    records.sort(key=lambda r: (order[(r["spec"], r["method"])], r["seed"]))
    cells = {s: {m: ablation_cell([r for r in records if r["spec"] == s and r["method"] == m], opts.seeds)
                 for m in METHODS} for s in specs}
    return _write_ablation(opts, specs, records, cells)


def _write_ablation(opts: ExperimentOptions, specs: Sequence[str], records: list[dict[str, Any]],
                    cells: dict[str, dict[str, dict[str, Any]]]) -> ExperimentResult:
    out = opts.out
    head = "| Spec | Source | " + " | ".join(f"{METHOD_LABELS[m]} v (m/s) | {METHOD_LABELS[m]} CoT" for m in METHODS) + " |"
    lines = ["# Ablation: co-design vs. fixed Go2 geometry", "", header("ablation", opts), head,
             "|" + "---|" * (2 + 2 * len(METHODS))]
    for s in specs:
        ours = [x for m in METHODS for x in (cells[s][m]["v_text"], cells[s][m]["cot_text"])]
        paper = [x for m in METHODS for x in _paper_cell(s, m)]
        lines.append(f"| {SPEC_LABELS.get(s, s)} | ours | " + " | ".join(ours) + " |")
        lines.append("|  | paper | " + " | ".join(paper) + " |")
    lines += ["", "mean ± std over seeds (population std). CoT only for seeds passing every check; "
              "NA† fails the velocity band, NA‡ the power budget (the paper's marks); NA§ a fixed motor's torque–speed "
              "envelope and NA* fell (ours). [n/N]: only n of N seeds counted (the others infeasible or n/a). "
              "\"n/a\": (a) found no feasible design, so there is no co-design motor for (c). Paper: five seeds, "
              "K = 32, Isaac Lab / PhysX.", "", "## Per seed", "",
              f"| Spec | Seed | Method | v (m/s) | CoT | max P (W) | verdict | motors ({', '.join(default_layout().joint_types)}) |",
              "|---|---|---|---|---|---|---|---|"]
    for r in records:
        v = f"{r['velocity']:.3f}" if r.get("velocity") is not None else "—"
        cot = r.get("cot") if r.get("cot") is not None else r.get("raw_cot")
        c = f"{cot:.3f}" if cot is not None else "—"
        p = f"{r['max_actuator_power']:.1f}" if r.get("max_actuator_power") is not None else "—"
        verdict = {"ok": "feasible", "n/a": "n/a"}.get(r["status"], "fails " + ", ".join(r["fails"]))
        if r["status"] == "infeasible":
            verdict = "no feasible design" + (f" (variants: {', '.join(r['fails'])})" if r["fails"] else "")
        motors = ", ".join(r["actuators"][j] for j in default_layout().joint_types) if r.get("actuators") else "—"
        lines.append(f"| {SPEC_LABELS.get(r['spec'], r['spec'])} | {r['seed']} | {METHOD_LABELS[r['method']]} | {v} | {c} | "
                     f"{p} | {verdict} | {motors} |")
    write_text(out / "table.md", "\n".join(lines) + "\n")
    fields = ["spec", "seed", "method", "status", "feasible", "velocity", "cot", "raw_cot", "cot_mechanical",
              "max_actuator_power", "upright", "fails", "reasons", "l_upper", "l_lower", "actuators", "dir"]
    write_csv(out / "ablation.csv", records, fields)
    data = {"experiment": "ablation", "options": options_dict(opts), "specs": list(specs), "records": records,
            "cells": cells, "paper": PAPER_ABLATION, "marks": FAIL_MARKS}
    write_json(out / "ablation.json", data)
    _plot_ablation(out / "ablation.png", specs, cells)
    n_ok = sum(c["n_ok"] for s in specs for c in [cells[s]["glamdring"]])
    summary = f"ablation: co-design feasible in {n_ok}/{len(specs) * opts.seeds} spec×seed runs; table {out / 'table.md'}"
    files = {"table": out / "table.md", "csv": out / "ablation.csv", "json": out / "ablation.json", "plot": out / "ablation.png"}
    return ExperimentResult("ablation", out, files, summary, data)


def _plot_ablation(path: Path, specs: Sequence[str], cells: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> Path:
    """Two panels on linear axes: mean velocity and CoT per spec and method; bars = ours (mean ± std over seeds),
    black diamonds = the paper's values; a method without a feasible design gets an "n/a" label instead of a bar."""
    fig, axes = subplots(1, 2, figsize=(7.0, 2.9), constrained_layout=True)
    x = np.arange(len(specs))
    w = 0.26
    colors = ("tab:green", "tab:blue", "tab:orange")
    for ax, key, label, pi in ((axes[0], "v", "mean forward velocity (m/s)", 0),
                               (axes[1], "cot", "cost of transport (–)", 2)):
        for k, (m, col) in enumerate(zip(METHODS, colors, strict=True)):
            means = [cells[s][m][f"{key}_mean"] for s in specs]
            stds = [cells[s][m][f"{key}_std"] for s in specs]
            xs = x + (k - 1) * w
            ax.bar(xs, [np.nan if v is None else v for v in means], w * 0.95,
                   yerr=[0 if v is None else v for v in stds], color=col, alpha=0.85, capsize=2, lw=0,
                   error_kw={"lw": 0.8}, label=METHOD_LABELS[m] if key == "v" else None)
            paper = [PAPER_ABLATION.get(s, {}).get(m, (None,) * 5)[pi] for s in specs]
            ax.scatter(xs, [np.nan if v is None else v for v in paper], marker="D", color="k", s=10, zorder=3,
                       label="paper" if (k == 0 and key == "v") else None)
            for xi, mean in zip(xs, means, strict=True):
                if mean is None:
                    ax.text(xi, 0.01, "n/a", rotation=90, ha="center", va="bottom", fontsize=6,
                            transform=ax.get_xaxis_transform())
        ax.set_xticks(x, [SPEC_LABELS.get(s, s) for s in specs], fontsize=7)
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3, axis="y")
    fig.legend(loc="outside lower center", ncol=4, fontsize=7, frameon=False)
    fig.suptitle("Ablation: bars = ours (mean ± std over seeds), ◆ = paper; n/a = no feasible design", fontsize=8)
    finish(fig, path, dpi=200)
    return path


