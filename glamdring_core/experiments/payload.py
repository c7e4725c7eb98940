"""The paper's Figure "Payload robustness": train at each payload, evaluate every variant zero-shot at each payload."""

from __future__ import annotations

import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.base import schemas
from glamdring_core.base.atomic_io import read_json, write_bytes, write_json, write_text
from glamdring_core.base.figures import finish, subplots
from glamdring_core.evaluation.rollouts import VariantMetrics, evaluate_variants
from glamdring_core.experiments.common import (
    ExperimentOptions,
    ExperimentResult,
    claim_dir,
    executor_for,
    experiment_spec,
    header,
    map_landing,
    mean_std,
    options_dict,
    pct,
    write_csv,
)
from glamdring_core.experiments.paper import (
    EVAL_PAYLOAD_FRACTIONS,
    PAPER_PAYLOAD_115,
    PAYLOAD_SPEC,
    TRAIN_PAYLOAD_FRACTIONS,
    VELOCITY_POWER_CHECKS,
)
from glamdring_core.judge.feasibility import check_variant
from glamdring_core.pipeline.context import Context, Variant, group_dir, robot_for
from glamdring_core.pipeline.synthesis import group_jobs, run_group_jobs, stage_bounds, stage_variants
from glamdring_core.robot.design import LinkBounds
from glamdring_core.spec.fingerprint import check_run_dir
from glamdring_core.spec.loader import Spec
from glamdring_core.training.group_job import GroupJob
from glamdring_core.training.policy_files import load_policy
from glamdring_core.training.ppo import set_torch_threads
from glamdring_core.training.remote import INIT_FILES


@attrs.frozen
class ZeroShotJob:
    """Zero-shot evaluation of every variant of one training sub-run at ``eval_fraction`` × nominal mass. It carries
    everything the evaluation reads — the variants, the link bounds and the bytes of each group's policy — so it
    runs on a worker that does not see the run directory (a Ray cluster without a shared filesystem)."""

    spec: Spec
    run_dir: str
    backend: str
    train_fraction: float
    eval_fraction: float
    path: str
    variants: tuple[Variant, ...] = ()
    bounds: LinkBounds | None = None
    policies: dict[int, dict[str, bytes]] = attrs.field(factory=dict)
    """Group → file name → content of its ``policy.safetensors`` and ``policy.json``."""


def verdict_row(ctx: Context, v: Variant, m: VariantMetrics) -> dict[str, Any]:
    """One variant's evaluation with its verdicts: ``velocity_power_ok`` (upright, in the band, every actuator
    ≤ P_max) and ``envelope_ok`` (also some catalogue motor per joint type covers it: :func:`check_variant`)."""
    t = ctx.spec.task
    f = check_variant(m, t.v_min, t.v_max, t.p_max, ctx.catalog, ctx.margin)
    checks = sorted({r.check for r in f.reasons})
    return {"index": v.index, "group": v.group, "l_upper": v.l_upper, "l_lower": v.l_lower, "velocity": m.velocity,
            "upright": m.upright, "cot": m.cot, "max_actuator_power": m.max_actuator_power, "total_mass": m.total_mass,
            "power_by_joint_type": m.power_by_joint_type(), "reasons": checks,
            "velocity_power_ok": not (set(checks) & VELOCITY_POWER_CHECKS), "envelope_ok": f.feasible,
            "actuators": dict(f.assignment.actuators), "phases": list(m.phases)}


def trained_rows(ctx: Context, variants: Sequence[Variant]) -> list[dict[str, Any]]:
    """:func:`verdict_row` of every variant from its group's training evaluation (``evaluation.json``)."""
    rows = []
    for g in sorted({v.group for v in variants}):
        members = [v for v in variants if v.group == g]
        evals = read_json(group_dir(ctx, g) / "evaluation.json", schemas.EVALUATION)
        rows += [verdict_row(ctx, v, VariantMetrics.from_dict(m)) for v, m in zip(members, evals, strict=True)]
    return rows


def _zero_shot(job: ZeroShotJob) -> dict[str, Any]:
    """Worker entry point (module level: picklable): rebuild every variant with the evaluation payload, keeping its
    PD gains and nominal motors, and roll out its group's trained policy. Writes nothing: the driver writes the
    returned table to ``job.path``."""


    spec = job.spec
    cfg = spec.training_config
    set_torch_threads(cfg.torch_threads)
    ctx = Context(spec, Path(job.run_dir), load_catalog(spec.catalog.name), job.backend, "local", 1, False)
    bounds = job.bounds
    assert bounds is not None, "a zero-shot job carries its link bounds"
    payload = job.eval_fraction * spec.body.nominal_mass
    rows = []
    with tempfile.TemporaryDirectory(prefix="glamdring-zeroshot-") as tmp:
        for g in sorted({v.group for v in job.variants}):
            members = [v for v in job.variants if v.group == g]
            here = Path(tmp) / f"g{g:02d}"
            for name, data in job.policies[g].items():
                write_bytes(here / name, data)
            policy, _ = load_policy(here)
            robots = [robot_for(ctx, v, payload=payload) for v in members]
            metrics = evaluate_variants(robots, policy, ctx.band, eval_seconds=cfg.eval_seconds,
                                        settle_seconds=cfg.settle_seconds, backend=job.backend,
                                        bounds=(tuple(bounds.upper), tuple(bounds.lower)),
                                        seed=spec.search.seed * 1000 + g, physics_dt=cfg.physics_dt,
                                        control_dt=cfg.control_dt, action_mode=cfg.action_mode,
                                        controller=spec.controller.name, init_phases=ctx.initial_phases)
            rows += [verdict_row(ctx, v, m) for v, m in zip(members, metrics, strict=True)]
    return {"train_fraction": job.train_fraction, "eval_fraction": job.eval_fraction, "payload": payload,
            "seed": spec.search.seed, "variants": rows}


def _group_policies(ctx: Context, variants: Sequence[Variant]) -> dict[int, dict[str, bytes]]:
    """The bytes of each group's trained policy files (what a zero-shot job ships to its worker)."""

    return {g: {name: (group_dir(ctx, g) / name).read_bytes() for name in INIT_FILES}
            for g in sorted({v.group for v in variants})}


def _zero_shot_path(run_dir: Path, fraction: float) -> Path:
    return run_dir / "zeroshot" / f"eval_{pct(fraction):03d}pct.json"


def run_payload(opts: ExperimentOptions, spec_name: str = PAYLOAD_SPEC,
                train_fractions: Sequence[float] = TRAIN_PAYLOAD_FRACTIONS,
                eval_fractions: Sequence[float] = EVAL_PAYLOAD_FRACTIONS) -> ExperimentResult:
    """The paper's Figure "Payload robustness": train at each training payload, evaluate every variant zero-shot at
    each evaluation payload, and count/average the variants passing velocity+power and also the motor envelopes.
    Every group trains from scratch on the paper's K Latin-hypercube variants with the nominal motors, as the
    paper's test does (no prior: the prior was pretrained over payloads, which is what the test measures)."""
    out = opts.out
    claim_dir(out, "payload")
    runs: list[tuple[float, int, Context, list[Variant], LinkBounds]] = []
    train_jobs: list[GroupJob] = []
    for f in train_fractions:
        for seed in opts.seed_list:
            spec = experiment_spec(spec_name, opts.preset, seed, payload_fraction=f, k=opts.k, init="scratch")
            ctx = Context.create(spec, out / f"train{pct(f):03d}pct" / f"s{seed}", opts.backend, opts.executor,
                                 opts.workers, opts.progress)
            check_run_dir(ctx.out, ctx.spec, ctx.backend)
            bounds = stage_bounds(ctx)  # the synthesis stages up to training, batched over every run
            variants = stage_variants(ctx, bounds)
            runs.append((f, seed, ctx, variants, bounds))
            train_jobs += group_jobs(ctx, variants, bounds)
    todo = [j for j in train_jobs if not (Path(j.out_dir) / "evaluation.json").exists()]
    if todo:
        opts.say(f"payload: training {len(todo)} group(s) at {len(train_fractions)} training payloads")
        run_group_jobs(executor_for(opts), todo, opts.progress)
    zs_jobs: list[ZeroShotJob] = []
    for f, seed, ctx, variants, bounds in runs:
        own = _zero_shot_path(ctx.out, f)
        if not own.exists():  # the training evaluation *is* the evaluation at the training payload
            write_json(own, {"train_fraction": f, "eval_fraction": f, "payload": ctx.payload, "seed": seed,
                             "variants": trained_rows(ctx, variants)})
        pending = [e for e in eval_fractions if pct(e) != pct(f) and not _zero_shot_path(ctx.out, e).exists()]
        policies = _group_policies(ctx, variants) if pending else {}  # read once per run, shared by its jobs
        for e in pending:
            zs_jobs.append(ZeroShotJob(ctx.spec, str(ctx.out), opts.backend, f, e, str(_zero_shot_path(ctx.out, e)),
                                       tuple(variants), bounds, policies))
    if zs_jobs:
        opts.say(f"payload: {len(zs_jobs)} zero-shot evaluation(s)")
        map_landing(opts, _zero_shot, zs_jobs, lambda i, data: write_json(Path(zs_jobs[i].path), data))
    rows: list[dict[str, Any]] = []
    for f, seed, ctx, _, _ in runs:
        for e in eval_fractions:
            data = read_json(_zero_shot_path(ctx.out, e))
            for r in data["variants"]:
                rows.append({"train_fraction": f, "train_payload": f * ctx.spec.body.nominal_mass, "seed": seed,
                             "eval_fraction": e, "eval_payload": data["payload"], **r})
    nominal = experiment_spec(spec_name, opts.preset, 0).body.nominal_mass
    summary = [_payload_cell(rows, f, e, nominal) for f in train_fractions for e in eval_fractions]
    return _write_payload(opts, train_fractions, eval_fractions, rows, summary)


def _payload_cell(rows: Sequence[Mapping[str, Any]], f: float, e: float, nominal: float) -> dict[str, Any]:
    sel = [r for r in rows if pct(r["train_fraction"]) == pct(f) and pct(r["eval_fraction"]) == pct(e)]
    vp = [r["velocity"] for r in sel if r["velocity_power_ok"]]
    env = [r["velocity"] for r in sel if r["envelope_ok"]]
    every = [r["velocity"] for r in sel]
    return {"train_fraction": f, "eval_fraction": e, "train_payload": f * nominal, "eval_payload": e * nominal,
            "n": len(sel), "v_all": mean_std(every)[0] if every else None, "n_velocity_power": len(vp), "n_envelope": len(env),
            "v_velocity_power": mean_std(vp)[0] if vp else None, "v_velocity_power_std": mean_std(vp)[1] if vp else None,
            "v_envelope": mean_std(env)[0] if env else None, "v_envelope_std": mean_std(env)[1] if env else None}


def _write_payload(opts: ExperimentOptions, train_fractions: Sequence[float], eval_fractions: Sequence[float],
                   rows: list[dict[str, Any]], summary: list[dict[str, Any]]) -> ExperimentResult:
    out = opts.out
    cell = {(pct(c["train_fraction"]), pct(c["eval_fraction"])): c for c in summary}

    def v(x: float | None) -> str:
        return f"{x:.3f}" if x is not None else "—"

    head = "| eval payload | kg | " + " | ".join(
        f"train {pct(f)} %: v̄ vel+power | n | train {pct(f)} %: v̄ +envelope | n" for f in train_fractions) + " |"
    lines = ["# Payload robustness with and without actuator-envelope filtering", "", header("payload", opts), head,
             "|" + "---|" * (2 + 4 * len(train_fractions))]
    for e in eval_fractions:
        parts = []
        for f in train_fractions:
            c = cell[(pct(f), pct(e))]
            parts += [v(c["v_velocity_power"]), f"{c['n_velocity_power']}/{c['n']}", v(c["v_envelope"]),
                      f"{c['n_envelope']}/{c['n']}"]
        kg = cell[(pct(train_fractions[0]), pct(e))]["eval_payload"]
        lines.append(f"| {pct(e)} % | {kg:.2f} | " + " | ".join(parts) + " |")
    lines.append("")
    lines.append("v̄: mean forward velocity (m/s) over the variants (pooled over seeds) that pass velocity+power "
                 "(upright, in the velocity band, every actuator ≤ P_max), and over those that also fit a catalogue "
                 "motor's torque–speed envelope with the margin; n: how many of all variants. Robots are rebuilt "
                 "with the evaluation payload, keeping their trained group policy, PD gains and nominal motors.")
    if 0 in {pct(f) for f in train_fractions} and 115 in {pct(e) for e in eval_fractions}:
        c = cell[(0, 115)]
        lines.append(f"\nPaper: {PAPER_PAYLOAD_115[0]}/{PAPER_PAYLOAD_115[1]} zero-payload-trained variants stay "
                     f"actuator-feasible at 115 %; ours: {c['n_envelope']}/{c['n']} (velocity+power: "
                     f"{c['n_velocity_power']}/{c['n']}).")
    write_text(out / "table.md", "\n".join(lines) + "\n")
    fields = ["train_fraction", "train_payload", "seed", "eval_fraction", "eval_payload", "index", "group", "l_upper",
              "l_lower", "velocity", "upright", "cot", "max_actuator_power", "total_mass", "velocity_power_ok",
              "envelope_ok", "reasons", "actuators"]
    write_csv(out / "payload.csv", rows, fields)
    data = {"experiment": "payload", "options": options_dict(opts), "train_fractions": list(train_fractions),
            "eval_fractions": list(eval_fractions), "summary": summary, "variants": rows,
            "paper": {"zero_payload_actuator_feasible_at_115": list(PAPER_PAYLOAD_115)}}
    write_json(out / "payload.json", data)
    _plot_payload(out / "payload.png", train_fractions, eval_fractions, cell)
    n0 = cell.get((0, 115))
    text = (f"payload: {n0['n_envelope']}/{n0['n']} zero-payload variants actuator-feasible at 115 % (paper 3/32); "
            if n0 else "payload: ") + f"table {out / 'table.md'}"
    files = {"table": out / "table.md", "csv": out / "payload.csv", "json": out / "payload.json", "plot": out / "payload.png"}
    return ExperimentResult("payload", out, files, text, data)


def _plot_payload(path: Path, train_fractions: Sequence[float], eval_fractions: Sequence[float],
                  cell: Mapping[tuple[int, int], Mapping[str, Any]]) -> Path:
    """Two panels on one velocity scale: mean velocity of the variants passing velocity + power (left) and of those
    whose motors also cover the envelope (right), against the evaluation payload; one line per training payload;
    numbers = passing variants / all."""
    fig, axes = subplots(1, 2, figsize=(7.0, 2.9), constrained_layout=True, sharey=True)
    x = [100 * e for e in eval_fractions]
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
    for f, col in zip(train_fractions, colors, strict=False):
        cs = [cell[(pct(f), pct(e))] for e in eval_fractions]
        for ax, vkey, nkey in ((axes[0], "v_velocity_power", "n_velocity_power"), (axes[1], "v_envelope", "n_envelope")):
            ys = [np.nan if c[vkey] is None else c[vkey] for c in cs]
            ax.plot(x, ys, "-o", color=col, ms=3, lw=1.2, label=f"trained at {pct(f)} %" if ax is axes[0] else None)
            for xi, c, y in zip(x, cs, ys, strict=True):
                if np.isfinite(y) and nkey in c:
                    ax.annotate(f"{c[nkey]}/{c['n']}", (xi, y), fontsize=5, textcoords="offset points", xytext=(2, 3))
    for ax, title in ((axes[0], "velocity + power checks"), (axes[1], "… and motor envelopes (feasible)")):
        ax.set_title(title, fontsize=8)
        ax.set_xlabel("evaluation payload (% of nominal mass)", fontsize=8)
        ax.set_xticks(x, [f"{v:g}" for v in x], fontsize=7)
        ax.tick_params(axis="y", labelsize=7)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean velocity of passing variants (m/s)", fontsize=8)
    axes[0].set_ylim(bottom=0)
    fig.legend(loc="outside lower center", ncol=len(train_fractions), fontsize=7, frameon=False)
    finish(fig, path, dpi=200)
    return path
