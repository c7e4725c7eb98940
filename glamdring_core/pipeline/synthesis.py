"""The synthesis pipeline, exactly Algorithm 1:

    LinkBounds → Latin-hypercube K variants → TunePD → partition into groups of g_s → one PPO run per group →
    post-training rollouts (operating envelope) → feasibility → objective → actuator assignment → Refine → result

Every stage is a plain function over attrs objects and writes its output into the run directory as soon as it
exists (``bounds.json``, ``variants.json``, ``groups/gNN/``, ``evaluations.json``, ``feasibility.json``,
``refine/vNNN-<motors>/``, ``result.json``). A rerun with the same ``--out`` reuses every finished stage and group; a group
that was interrupted restarts from scratch, which (training being deterministic for a seed) reproduces an
uninterrupted run exactly.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import attrs

from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.base import schemas
from glamdring_core.base.atomic_io import read_json, write_json, write_text
from glamdring_core.base.errors import BundleError
from glamdring_core.base.provenance import provenance
from glamdring_core.bundle.record import RunResult
from glamdring_core.env.vec_env import EnvConfig
from glamdring_core.evaluation.rollouts import VariantMetrics
from glamdring_core.extend import registry as plugins
from glamdring_core.judge.feasibility import Feasibility, check_variant, check_with_actuators, summarise
from glamdring_core.judge.ranking import assigned_actuators, rank_feasible, score_with_actuators
from glamdring_core.judge.ranking import rank as rank_items
from glamdring_core.pipeline import bundle_writer as results
from glamdring_core.pipeline import design_search as ds
from glamdring_core.pipeline.bundle_writer import summary_text
from glamdring_core.pipeline.context import (
    Context,
    Refined,
    Variant,
    group_dir,
    refine,
    refine_entry,
    robot_for,
    training_reward,
    tuned_variant,
    variant_policy_dir,
    zero_shot,
)
from glamdring_core.pipeline.design_search import objective_assignment
from glamdring_core.report.markdown import render_report
from glamdring_core.robot.design import EmptyDesignSpaceError, LinkBounds, Morphology, nominal_actuators
from glamdring_core.spec.fingerprint import check_run_dir
from glamdring_core.spec.loader import Spec
from glamdring_core.training.group_job import GroupJob, evaluate_each, evaluate_job
from glamdring_core.training.group_training import train_group
from glamdring_core.training.policy_files import load_policy
from glamdring_core.training.prior import resolve_init
from glamdring_core.training.remote import run_shipped
from glamdring_core.verify.engines import EngineGate
from glamdring_core.verify.verification import RobustnessGate, verify_design

# ------------------------------------------------------------------------------------------------------------------
# data
# ------------------------------------------------------------------------------------------------------------------


@attrs.frozen
class Outcome:
    """What ``glamdring run`` reports: feasible or not, a one-paragraph summary, the result path and the result."""

    feasible: bool
    summary: str
    result_path: Path
    result: RunResult


# ------------------------------------------------------------------------------------------------------------------
# stages
# ------------------------------------------------------------------------------------------------------------------


def stage_bounds(ctx: Context) -> LinkBounds:
    """Algorithm 1 line 2: the admissible link-length box."""
    path = ctx.out / "bounds.json"
    if path.exists():
        d = read_json(path, schemas.BOUNDS)
        if d["upper"][0] > d["upper"][1] or d["lower"][0] > d["lower"][1]:
            raise BundleError(f"{path}: each [lo, hi] must have lo ≤ hi; delete it to recompute the bounds")
        return LinkBounds(tuple(d["upper"]), tuple(d["lower"]))
    bounds = ctx.family.link_bounds(ctx.body, ctx.catalog, ctx.payload)
    write_json(path, bounds.to_dict())
    return bounds


def stage_variants(ctx: Context, bounds: LinkBounds, proposed: list[Variant] | None = None) -> list[Variant]:
    """Algorithm 1 lines 3–5: K Latin-hypercube variants, PD-tuned, partitioned into groups of g_s — or the design
    search's ``proposed`` candidates (:mod:`glamdring_core.pipeline.design_search`); cached in ``variants.json``."""
    path = ctx.out / "variants.json"
    if path.exists():
        cached = [Variant.from_dict(d) for d in read_json(path, schemas.VARIANTS)]
        g = ctx.spec.search.group_size
        expected = ([(v.index, v.group, v.body) for v in proposed] if proposed is not None
                    else [(i, i // g, None) for i in range(ctx.spec.k)])
        if [(v.index, v.group, v.body) for v in cached] != expected:
            raise BundleError(f"{path}: holds {len(cached)} variants, not the spec's K = {ctx.spec.k} in groups of "
                              f"{g} (indices 0…K−1 in order, replicas as [search] replicas sets them); delete it "
                              "to resample")
        return cached
    if proposed is not None:
        write_json(path, [v.to_dict() for v in proposed])
        return proposed
    sampler = plugins.registry("sampler").get(ctx.spec.search.sampler)
    morphs = sampler(bounds, ctx.spec.k, ctx.spec.search.seed, ctx.family.rules)
    acts = nominal_actuators(ctx.family.joint_types, ctx.spec.catalog.name)
    g = ctx.spec.search.group_size
    variants = [tuned_variant(ctx, i, Morphology(m.l_upper, m.l_lower), i // g, acts, ctx.payload)
                for i, m in enumerate(morphs)]
    write_json(path, [v.to_dict() for v in variants])
    return variants


def stage_candidates(ctx: Context, bounds: LinkBounds,
                     say: Callable[[str], None]) -> tuple[list[Variant], dict[str, Any] | None]:
    """The variants to train: the design search's candidates when ``[search] screen`` > 0 (with its stages'
    outputs, :mod:`glamdring_core.pipeline.design_search`), else the paper's K Latin-hypercube variants (and None)."""
    if ctx.spec.screen <= 0:
        return stage_variants(ctx, bounds), None

    bodies, screen_wall = ds.stage_screen(ctx, bounds, say)
    rebuilt, errors = ds.stage_rebuild(ctx, bounds, bodies, say)
    picked = ds.pick_candidates(ctx, rebuilt, bodies, bounds)
    variants = stage_variants(ctx, bounds, ds.candidate_variants(ctx, picked))
    say(f"screen: {sum(b.score is not None for b in bodies)}/{len(bodies)} bodies meet the spec with some motor "
        f"set; {len(variants)} candidates trained with their chosen motors")
    return variants, {"bodies": bodies, "rebuilt": rebuilt, "errors": errors, "wall": screen_wall}


def group_job(ctx: Context, group: int, variants: list[Variant], bounds: LinkBounds) -> GroupJob:
    members = [v for v in variants if v.group == group]
    return GroupJob(
        group=group, robots=tuple(robot_for(ctx, v) for v in members), band=ctx.band, cfg=ctx.spec.training_config,
        reward=training_reward(ctx), out_dir=str(group_dir(ctx, group)), seed=ctx.spec.search.seed * 1000 + group,
        backend=ctx.backend, bounds=ctx.observation_bounds(bounds), progress=ctx.progress,
        catalog=ctx.spec.catalog.name, margin=ctx.margin, objective=ctx.spec.task.objective,
        thermal=ctx.spec.search.thermal_check,
        excursion_seconds=ctx.spec.catalog.excursion_seconds,
        env=EnvConfig(controller=ctx.spec.controller.name, init_phases=ctx.initial_phases),
        init_dir=None if ctx.prior is None else str(ctx.prior.directory), terrain=ctx.spec.task.ground,
        variant_ids=tuple(v.index for v in members) if keeps_variant_checkpoints(ctx) else (),
    )


def keeps_variant_checkpoints(ctx: Context) -> bool:
    """Whether each trained variant is judged with its own best checkpoint: the design search with
    ``[search] checkpoint = "variant"`` (the paper's pipeline judges every variant with its group's)."""
    return ctx.spec.screen > 0 and ctx.spec.search.checkpoint == "variant"


def train_and_evaluate(job: GroupJob) -> list[dict[str, Any]]:
    """Worker entry point (module level: picklable): train one group, then evaluate each of its variants."""
    out = Path(job.out_dir)
    eval_path = out / "evaluation.json"
    if eval_path.exists():
        cached = read_json(eval_path, schemas.EVALUATION)
        if len(cached) != len(job.robots):
            raise BundleError(f"{eval_path}: {len(cached)} evaluations for the group's {len(job.robots)} variants; "
                              "delete it to re-evaluate the group")
        return cached
    train_group(job)

    if job.variant_ids:
        metrics = [evaluate_each(attrs.evolve(job, robots=(robot,)), load_policy(variant_policy_dir(out, vid))[0])[0]
                   for robot, vid in zip(job.robots, job.variant_ids, strict=True)]
    else:
        metrics = evaluate_job(job, load_policy(out)[0])
    data = [m.to_dict() for m in metrics]
    write_json(eval_path, data)
    return data


def group_jobs(ctx: Context, variants: list[Variant], bounds: LinkBounds) -> list[GroupJob]:
    """One training job per group of ``variants``, in group order."""
    return [group_job(ctx, g, variants, bounds) for g in sorted({v.group for v in variants})]


def run_group_jobs(executor: Any, jobs: Sequence[GroupJob], progress: bool) -> list[Any]:
    """:func:`train_and_evaluate` of every job (each writes ``out_dir``), in job order, through ``executor``. An
    executor whose tasks may run on other machines (``ships_results``, e.g. Ray) trains each job in a private
    directory on its worker and ships the files back into ``out_dir``, each as it finishes
    (:func:`glamdring_core.training.remote.run_shipped`); the others write ``out_dir`` themselves."""
    if getattr(executor, "ships_results", False):

        return run_shipped(executor, train_and_evaluate, jobs, progress)
    return executor.map(train_and_evaluate, list(jobs))


def stage_train_and_evaluate(ctx: Context, variants: list[Variant], bounds: LinkBounds) -> list[VariantMetrics]:
    """Algorithm 1 lines 5–16: one PPO run per group (through the executor), then post-training rollouts.

    An executor whose tasks may run on other machines (``ships_results``, e.g. Ray) trains each group in a private
    directory on its worker and ships the files back; they are written into ``groups/gNN/`` here
    (:mod:`glamdring_core.training.remote`)."""
    groups = sorted({v.group for v in variants})
    jobs = group_jobs(ctx, variants, bounds)
    executor = plugins.registry("executor").get(ctx.executor)(ctx.workers)
    results = run_group_jobs(executor, jobs, ctx.progress)
    by_group = dict(zip(groups, results, strict=True))
    metrics: list[VariantMetrics] = []
    counters = {g: 0 for g in groups}
    for v in variants:
        metrics.append(VariantMetrics.from_dict(by_group[v.group][counters[v.group]]))
        counters[v.group] += 1
    return metrics


def stage_feasibility(ctx: Context, metrics: list[VariantMetrics]) -> list[Feasibility]:
    """Algorithm 1 line 17: velocity band ∧ upright ∧ per-actuator power ∧ envelope coverage, per variant."""
    t = ctx.spec.task
    verdicts = [check_variant(m, t.v_min, t.v_max, t.p_max, ctx.catalog, ctx.margin, thermal=ctx.spec.search.thermal_check)
                for m in metrics]
    write_json(ctx.out / "feasibility.json", [v.to_dict() for v in verdicts])
    return verdicts


def stage_rank(ctx: Context, metrics: list[VariantMetrics], verdicts: list[Feasibility]) -> list[int]:
    """Algorithm 1 lines 18–19: feasible variants ranked best first by the spec's objective plugin."""
    t = ctx.spec.task
    return rank_feasible(t.objective, metrics, verdicts, ctx.catalog, ctx.margin, t.v_min, t.v_max)


def stage_reselect(ctx: Context, ranked: list[int], variants: list[Variant], verdicts: list[Feasibility],
                   bounds: LinkBounds) -> list[int]:
    """As-built re-ranking (``[search] reselect``, ours): every ranked candidate rebuilt with its assigned motors and
    evaluated zero-shot (:func:`zero_shot`); those feasible as built, best first by the objective on those metrics,
    then the others in their training-time order."""
    t = ctx.spec.task
    scored: list[tuple[int, float | None]] = []
    rest: list[int] = []
    for rank, idx in enumerate(ranked):
        acts = assigned_actuators(verdicts[idx], ctx.catalog)
        _, m0 = zero_shot(ctx, rank, variants[idx], acts, bounds)
        ok, _ = check_with_actuators(m0, acts, t.v_min, t.v_max, t.p_max, ctx.margin)
        s = score_with_actuators(t.objective, m0, acts, ctx.margin, t.v_min, t.v_max) if ok else None
        if s is None:
            rest.append(idx)
        else:
            scored.append((idx, s))
    return rank_items(plugins.registry("objective").get(t.objective), scored) + rest


# ------------------------------------------------------------------------------------------------------------------
# the whole pipeline
# ------------------------------------------------------------------------------------------------------------------


NUMBA_CACHE = Path(".cache") / "numba"
"""Where in a run directory the local worker processes cache the env's compiled kernels (:func:`numba_cache`)."""


@contextlib.contextmanager
def numba_cache(out: Path, enabled: bool = True) -> Iterator[None]:
    """While a run lasts, the worker processes it spawns cache the env's compiled kernels in ``out/.cache/numba``
    (``NUMBA_CACHE_DIR``, :mod:`glamdring_core.env.fused_step`): each later worker loads them instead of compiling
    for 5–10 s. Off (``enabled`` False) for executors whose workers run on other machines, where the path would
    lie outside any run directory; the previous value is restored afterwards."""
    if not enabled:
        yield
        return
    before = os.environ.get("NUMBA_CACHE_DIR")
    os.environ["NUMBA_CACHE_DIR"] = str((Path(out) / NUMBA_CACHE).resolve())
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("NUMBA_CACHE_DIR", None)
        else:
            os.environ["NUMBA_CACHE_DIR"] = before


def synthesize(spec: Spec, out: Path, *, backend: str = "mujoco", executor: str = "local", workers: int | None = None,
               progress: bool = True, log: Callable[[str], None] | None = None) -> Outcome:
    """Run Algorithm 1 for ``spec`` into ``out`` (resuming finished stages) and write the result bundle."""

    out.mkdir(parents=True, exist_ok=True)
    with numba_cache(out, enabled=executor == "local"):
        return _synthesize(spec, out, backend, executor, workers, progress, log)


def _synthesize(spec: Spec, out: Path, backend: str, executor: str, workers: int | None, progress: bool,
                log: Callable[[str], None] | None) -> Outcome:
    say = log or (lambda s: None)
    ctx = Context(spec, out, load_catalog(spec.catalog.name), backend, executor, workers, progress)
    check_run_dir(ctx.out, ctx.spec, ctx.backend)
    t0 = time.time()
    try:
        bounds = stage_bounds(ctx)
    except EmptyDesignSpaceError as exc:  # no admissible geometry at all: an infeasible answer, not bad input
        return _infeasible_without_variants(ctx, str(exc), time.time() - t0)
    say(f"link bounds: upper {bounds.upper[0]:.3f}–{bounds.upper[1]:.3f} m, lower {bounds.lower[0]:.3f}–{bounds.lower[1]:.3f} m")
    if spec.task.ground is not None:
        say(f"ground: {spec.task.ground.summary()}")
    init = resolve_init(spec, bounds)
    ctx = attrs.evolve(ctx, init=init)
    say(f"init: {init.note}")
    if spec.search.paper:
        say(f"pipeline: the paper's (Algorithm 1: K = {spec.k} Latin-hypercube bodies, bounded increments from "
            "scratch, cheapest covering motors, the paper's order, no thermal check, one engine); what still "
            "differs: result.json pipeline.departures")
    motor_note = getattr(ctx.family, "motor_note", None)  # a family that does not model its motors' masses says so
    if motor_note:
        say(motor_note)
    variants, search = stage_candidates(ctx, bounds, say)
    n_groups = len({v.group for v in variants})
    say(f"{len(variants)} variants in {n_groups} groups of {spec.search.group_size}; training "
        f"{spec.training_config.total_timesteps:,} steps per group ({spec.training.preset} preset)")
    metrics = stage_train_and_evaluate(ctx, variants, bounds)
    write_json(out / "evaluations.json", [m.to_dict() for m in metrics])

    gate = RobustnessGate(ctx, spec.task.robustness, spec.training_config.verify_episodes, say)
    engines = EngineGate(ctx, () if spec.search.paper else spec.task.engines, say)  # the paper uses one engine
    if search is not None:

        chosen, ranked, verdicts, metrics, refine_log, summary = ds.search_refine(ctx, variants, metrics, bounds, say,
                                                                                  search, gate, engines)
    else:
        chosen, ranked, verdicts, refine_log, summary = _paper_refine(ctx, variants, metrics, bounds, say, gate,
                                                                      engines)
    verification = None
    if chosen is not None:

        verification = verify_design(ctx, chosen, spec.training_config.verify_episodes, say)
    result = results.build_result(ctx, bounds, variants, metrics, verdicts, ranked, refine_log, chosen, summary,
                                  time.time() - t0, search, verification, gate, engines)
    path = results.write_bundle(ctx, result, chosen, search)
    return Outcome(result.feasible, results.summary_text(result), path, result)


def _paper_refine(ctx: Context, variants: list[Variant], metrics: list[VariantMetrics], bounds: LinkBounds,
                  say: Callable[[str], None],
                  gate: Any = None,
                  engines: EngineGate | None = None) -> tuple[Refined | None, list[int], list[Feasibility], list, str]:
    """Algorithm 1 lines 17–22: feasibility against the catalogue, ranking, (as-built re-ranking,) and Refine in
    rank order until one candidate stays feasible (and, with ``[task] robustness``, passes the ``gate``:
    :class:`~glamdring_core.verify.verification.RobustnessGate`) and holds in every engine of ``[task] engines``
    (:class:`~glamdring_core.verify.engines.EngineGate`); when no candidate holds in every engine, the first that
    holds in the run's engine."""
    spec = ctx.spec
    verdicts = stage_feasibility(ctx, metrics)
    if spec.search.assignment == "objective":

        verdicts = objective_assignment(ctx, variants, metrics, verdicts)
    summary = summarise(verdicts)
    say(summary)
    ranked = stage_rank(ctx, metrics, verdicts)
    if spec.search.reselect and len(ranked) > 1:
        before = list(ranked)
        ranked = stage_reselect(ctx, ranked, variants, verdicts, bounds)
        if ranked != before:
            say(f"as-built order (assigned motors, zero-shot): {ranked} (training-time order {before})")
    refine_log: list[dict[str, Any]] = []
    fallback: Refined | None = None
    for rank, idx in enumerate(ranked):
        names = verdicts[idx].assignment.names()
        acts = assigned_actuators(verdicts[idx], ctx.catalog)
        say(f"refining variant {idx} (rank {rank + 1}/{len(ranked)}) with {', '.join(f'{j}={names[j]}' for j in ctx.family.joint_types)}")
        rf = refine(ctx, rank, variants[idx], acts, bounds)
        refine_log.append(refine_entry(rf, rank, ctx.family.joint_types))
        write_json(ctx.out / "refine.json", refine_log)
        if rf.feasible and (gate is None or gate.accepts(rf)):
            if engines is None or engines.accepts(rf):
                return rf, ranked, verdicts, refine_log, summary
            fallback = fallback or rf
            say(f"variant {idx} does not hold in every engine of task.engines; trying the next")
            continue
        if rf.feasible:
            say(f"variant {idx} is not robust enough; trying the next")
            continue
        say(f"variant {idx} is no longer feasible after refinement: {'; '.join(r.message for r in rf.reasons)}; "
            "trying the next")
    return fallback, ranked, verdicts, refine_log, summary


def _infeasible_without_variants(ctx: Context, why: str, wall: float) -> Outcome:
    """Result bundle for a spec whose admissible link box is empty (nothing to sample or train)."""

    result = RunResult(status="infeasible", spec=ctx.spec.to_dict(), objective=ctx.spec.task.objective,
                       backend=ctx.backend, bounds=None, summary="0 variants: the admissible link box is empty",
                       design=None, metrics=None, gait=None, refinement=[], variants=[], training=[], reasons=[why],
                       wall_seconds=wall, provenance=provenance(wall))
    write_text(ctx.out / "report.md", render_report(result))
    write_json(ctx.out / "result.json", result.to_dict())
    return Outcome(False, summary_text(result), ctx.out / "result.json", result)
