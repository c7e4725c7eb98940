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

import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import attrs

from glamdring_core import plugins, schemas
from glamdring_core.actuators import Actuator, Catalog, load_catalog
from glamdring_core.env import EnvConfig
from glamdring_core.errors import BundleError
from glamdring_core.evaluation import VariantMetrics
from glamdring_core.feasibility import Feasibility, check_variant, check_with_actuators, summarise
from glamdring_core.kinematics import JOINT_TYPES
from glamdring_core.morphology import (
    DEFAULT_RULES,
    Body,
    EmptyDesignSpaceError,
    LinkBounds,
    Morphology,
    compute_link_bounds,
    stance_pose,
)
from glamdring_core.pd import tune_pd
from glamdring_core.prior import InitChoice, Prior, resolve_init
from glamdring_core.provenance import provenance
from glamdring_core.ranking import assigned_actuators, better_or_equal, rank_feasible, score_with_actuators
from glamdring_core.ranking import rank as rank_items
from glamdring_core.result_record import RunResult
from glamdring_core.reward import Band, RewardConfig
from glamdring_core.robot_model import RobotDescription, build_robot, nominal_actuators
from glamdring_core.rundir import check_run_dir, read_json, write_json, write_text
from glamdring_core.spec import Spec
from glamdring_core.training import GroupJob, evaluate_job, train_group

# ------------------------------------------------------------------------------------------------------------------
# data
# ------------------------------------------------------------------------------------------------------------------


@attrs.frozen
class Variant:
    """One sampled morphology with its PD gains and stance pose (Algorithm 1 lines 3–4)."""

    index: int
    l_upper: float
    l_lower: float
    group: int
    kp: dict[str, float]
    kd: dict[str, float]
    stance: dict[str, float]
    actuators: dict[str, str] | None = None
    """Joint type → the catalogue motor this variant is built and trained with; None = the nominal (strongest)
    motor everywhere, as the paper trains every variant."""

    def to_dict(self) -> dict[str, Any]:
        d = attrs.asdict(self)
        if self.actuators is None:
            del d["actuators"]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Variant:
        return cls(**{k: d[k] for k in ("index", "l_upper", "l_lower", "group", "kp", "kd", "stance")},
                   actuators=d.get("actuators"))


@attrs.frozen
class Context:
    """What every stage needs: the spec, run options, catalogue, body and the run directory."""

    spec: Spec
    out: Path
    catalog: Catalog
    backend: str
    executor: str
    workers: int | None
    progress: bool
    init: InitChoice | None = None
    """Where the group policies start (a prior or scratch, :func:`glamdring_core.prior.resolve_init`); None =
    scratch."""

    @property
    def prior(self) -> Prior | None:
        """The prior the group trainings fine-tune from, if any."""
        return None if self.init is None else self.init.prior

    def observation_bounds(self, bounds: LinkBounds) -> tuple[tuple[float, float], tuple[float, float]]:
        """The link box the policies' link-length observation is normalised over: the prior's when starting from
        one (so the prior sees the bodies as it was trained), else the spec's admissible box."""
        if self.prior is not None:
            return self.prior.observation_bounds
        return ((float(bounds.upper[0]), float(bounds.upper[1])), (float(bounds.lower[0]), float(bounds.lower[1])))

    @property
    def body(self) -> Body:
        b = self.spec.body
        return Body(length=b.length, width=b.width, height=b.height, mass=b.mass)

    @property
    def payload(self) -> float:
        return self.spec.task.payload_mass

    @property
    def band(self) -> Band:
        t = self.spec.task
        return Band(t.v_min, t.v_max, t.p_max)

    @property
    def margin(self) -> float:
        return self.spec.catalog.margin

    @classmethod
    def create(cls, spec: Spec, out: Path, backend: str = "mujoco", executor: str = "local", workers: int | None = 1,
               progress: bool = False) -> Context:
        """A context for ``spec`` in run directory ``out`` (created), with the spec's catalogue loaded."""
        out.mkdir(parents=True, exist_ok=True)
        return cls(spec, out, load_catalog(spec.catalog.name), backend, executor, workers, progress)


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
    bounds = compute_link_bounds(ctx.body, ctx.catalog, ctx.payload)
    write_json(path, bounds.to_dict())
    return bounds


def robot_for(ctx: Context, v: Variant, actuators: Mapping[str, Any] | None = None, payload: float | None = None) -> RobotDescription:
    """The robot description of a variant: with ``actuators``, else the motors it was built with, else the nominal
    ones (before assignment)."""
    from glamdring_core.pd import PDGains

    if actuators is not None:
        acts = actuators
    elif v.actuators is not None:
        acts = {j: ctx.catalog.get(n) for j, n in v.actuators.items()}
    else:
        acts = nominal_actuators(ctx.spec.catalog.name)
    st = v.stance
    return build_robot(Morphology(v.l_upper, v.l_lower), ctx.body, acts, ctx.payload if payload is None else payload,
                       pd=PDGains(kp=dict(v.kp), kd=dict(v.kd)),
                       stance=(st["hip_roll"], st["hip_pitch"], st["knee"], st["height"]))


def tuned_variant(ctx: Context, index: int, morph: Morphology, group: int, actuators: Mapping[str, Any],
                  payload: float, record_motors: bool = False) -> Variant:
    """TunePD (Algorithm 1 line 4) for one morphology: PD gains and stance pose (``record_motors``: the variant is
    built with ``actuators``, not the nominal motors)."""
    pose = stance_pose(morph)
    gains = tune_pd(morph, payload, ctx.body, {j: float(actuators[j].mass) for j in JOINT_TYPES})
    return Variant(index, float(morph.l_upper), float(morph.l_lower), group, dict(gains.kp), dict(gains.kd), pose.to_dict(),
                   {j: actuators[j].name for j in JOINT_TYPES} if record_motors else None)


def stage_variants(ctx: Context, bounds: LinkBounds, proposed: list[Variant] | None = None) -> list[Variant]:
    """Algorithm 1 lines 3–5: K Latin-hypercube variants, PD-tuned, partitioned into groups of g_s — or the design
    search's ``proposed`` candidates (:mod:`glamdring_core.design_search`); cached in ``variants.json``."""
    path = ctx.out / "variants.json"
    if path.exists():
        cached = [Variant.from_dict(d) for d in read_json(path, schemas.VARIANTS)]
        g = ctx.spec.search.group_size
        if [(v.index, v.group) for v in cached] != [(i, i // g) for i in range(ctx.spec.k)]:
            raise BundleError(f"{path}: holds {len(cached)} variants, not the spec's K = {ctx.spec.k} in groups of "
                              f"{g} (indices 0…K−1 in order); delete it to resample")
        return cached
    if proposed is not None:
        write_json(path, [v.to_dict() for v in proposed])
        return proposed
    sampler = plugins.registry("sampler").get(ctx.spec.search.sampler)
    morphs = sampler(bounds, ctx.spec.k, ctx.spec.search.seed, DEFAULT_RULES)
    acts = nominal_actuators(ctx.spec.catalog.name)
    g = ctx.spec.search.group_size
    variants = [tuned_variant(ctx, i, Morphology(m.l_upper, m.l_lower), i // g, acts, ctx.payload)
                for i, m in enumerate(morphs)]
    write_json(path, [v.to_dict() for v in variants])
    return variants


def group_dir(ctx: Context, group: int) -> Path:
    return ctx.out / "groups" / f"g{group:02d}"


def group_job(ctx: Context, group: int, variants: list[Variant], bounds: LinkBounds) -> GroupJob:
    members = [v for v in variants if v.group == group]
    return GroupJob(
        group=group, robots=tuple(robot_for(ctx, v) for v in members), band=ctx.band, cfg=ctx.spec.training_config,
        reward=RewardConfig(), out_dir=str(group_dir(ctx, group)), seed=ctx.spec.search.seed * 1000 + group,
        backend=ctx.backend, bounds=ctx.observation_bounds(bounds), progress=ctx.progress,
        catalog=ctx.spec.catalog.name, margin=ctx.margin, objective=ctx.spec.task.objective,
        env=EnvConfig(controller=ctx.spec.controller.name),
        init_dir=None if ctx.prior is None else str(ctx.prior.directory),
    )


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
    from glamdring_core.training import load_policy

    policy, _ = load_policy(out)
    metrics = evaluate_job(job, policy)
    data = [m.to_dict() for m in metrics]
    write_json(eval_path, data)
    return data


def group_jobs(ctx: Context, variants: list[Variant], bounds: LinkBounds) -> list[GroupJob]:
    """One training job per group of ``variants``, in group order."""
    return [group_job(ctx, g, variants, bounds) for g in sorted({v.group for v in variants})]


def stage_train_and_evaluate(ctx: Context, variants: list[Variant], bounds: LinkBounds) -> list[VariantMetrics]:
    """Algorithm 1 lines 5–16: one PPO run per group (through the executor), then post-training rollouts.

    An executor whose tasks may run on other machines (``ships_results``, e.g. Ray) trains each group in a private
    directory on its worker and ships the files back; they are written into ``groups/gNN/`` here
    (:mod:`glamdring_core.remote`)."""
    groups = sorted({v.group for v in variants})
    jobs = group_jobs(ctx, variants, bounds)
    executor = plugins.registry("executor").get(ctx.executor)(ctx.workers)
    if getattr(executor, "ships_results", False):
        from glamdring_core.remote import run_shipped

        results = run_shipped(executor, train_and_evaluate, jobs, ctx.progress)
    else:
        results = executor.map(train_and_evaluate, jobs)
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
    verdicts = [check_variant(m, t.v_min, t.v_max, t.p_max, ctx.catalog, ctx.margin) for m in metrics]
    write_json(ctx.out / "feasibility.json", [v.to_dict() for v in verdicts])
    return verdicts


def stage_rank(ctx: Context, metrics: list[VariantMetrics], verdicts: list[Feasibility]) -> list[int]:
    """Algorithm 1 lines 18–19: feasible variants ranked best first by the spec's objective plugin."""
    t = ctx.spec.task
    return rank_feasible(t.objective, metrics, verdicts, ctx.catalog, ctx.margin, t.v_min, t.v_max)


def _refine_job(ctx: Context, candidate: int, variant: Variant, actuators: dict[str, Any], bounds: LinkBounds) -> GroupJob:
    cfg = ctx.spec.training_config
    refined = tuned_variant(ctx, variant.index, Morphology(variant.l_upper, variant.l_lower), variant.group, actuators,
                            ctx.payload)
    robot = robot_for(ctx, refined, actuators=actuators)
    return GroupJob(group=variant.group, robots=(robot,), band=ctx.band,
                    cfg=attrs.evolve(cfg, n_envs=min(cfg.n_envs, 16), batch_size=min(cfg.batch_size, min(cfg.n_envs, 16) * cfg.n_steps)),
                    reward=attrs.evolve(RewardConfig(), ramp_fraction=1e-9), out_dir=str(refine_dir(ctx, variant.index, actuators)),
                    seed=ctx.spec.search.seed * 1000 + 500 + candidate, backend=ctx.backend,
                    bounds=ctx.observation_bounds(bounds), progress=ctx.progress,
                    catalog=ctx.spec.catalog.name, margin=ctx.margin, objective=ctx.spec.task.objective,
                    env=EnvConfig(controller=ctx.spec.controller.name))


def refine_key(variant: int, actuators: Mapping[str, Actuator]) -> dict[str, Any]:
    """What a refine directory holds: the variant index and the motor name per joint type."""
    return {"variant": int(variant), "actuators": {j: actuators[j].name for j in JOINT_TYPES}}


def refine_dir(ctx: Context, variant: int, actuators: Mapping[str, Actuator]) -> Path:
    """``refine/vNNN-<digest of the motor names>``: keyed by variant *and* motors, so a resumed run whose
    assignment changed never reuses another motor set's refinement."""
    import hashlib
    import json

    key = refine_key(variant, actuators)
    digest = hashlib.sha256(json.dumps(key["actuators"], sort_keys=True).encode()).hexdigest()[:10]
    return ctx.out / "refine" / f"v{variant:03d}-{digest}"


def _check_candidate(out: Path, key: dict[str, Any]) -> None:
    """Record (or, on resume, verify) ``candidate.json``: the variant and motors of a refine directory."""
    path = out / "candidate.json"
    if path.exists():
        held = read_json(path, schemas.CANDIDATE)
        if held != key:
            raise BundleError(f"{path}: holds variant {held['variant']} with {held['actuators']}, not variant "
                              f"{key['variant']} with {key['actuators']}; delete {out} to refine again")
    else:
        write_json(path, key)


@attrs.frozen
class Refined:
    """Outcome of refining one candidate: the variant and its assigned motors, its job, final metrics, where its
    policy lies, and the verdict."""

    variant: int
    """Index of the refined variant."""
    actuators: Mapping[str, Actuator]
    """Joint type → the assigned catalogue motor."""
    job: GroupJob
    metrics: VariantMetrics
    policy_dir: Path
    fine_tuned: bool
    feasible: bool
    reasons: tuple
    zero_shot: VariantMetrics
    policy_source: str = "refined"
    """Whose policy drives the design: ``group`` (the group policy zero-shot as built), ``refined`` (fine-tuned as
    built) or ``init`` (the init policy, design search only)."""


def _evaluate_job(job: GroupJob, policy_dir: Path) -> VariantMetrics:
    from glamdring_core.training import load_policy

    policy, _ = load_policy(policy_dir)
    return evaluate_job(job, policy)[0]


def zero_shot(ctx: Context, rank: int, variant: Variant, actuators: dict[str, Any],
              bounds: LinkBounds) -> tuple[GroupJob, VariantMetrics]:
    """The candidate rebuilt with ``actuators`` (masses, envelopes, re-tuned PD) and its group policy evaluated on it
    unchanged; the evaluation is cached as the candidate's ``zero_shot_evaluation.json``."""
    job = _refine_job(ctx, rank, variant, actuators, bounds)
    out = Path(job.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _check_candidate(out, refine_key(variant.index, actuators))
    zs_path = out / "zero_shot_evaluation.json"
    if not zs_path.exists():
        write_json(zs_path, _evaluate_job(job, group_dir(ctx, variant.group)).to_dict())
    return job, VariantMetrics.from_dict(read_json(zs_path, schemas.METRICS))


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


def refine(ctx: Context, rank: int, variant: Variant, actuators: dict[str, Any], bounds: LinkBounds,
           with_init: bool = False) -> Refined:
    """Algorithm 1 line 22: rebuild with the chosen actuators' masses and envelopes, re-tune PD, warm-start, re-select.

    The group policy is re-evaluated zero-shot on the rebuilt robot and warm-start fine-tuned on it
    (``refine_timesteps``) and re-evaluated, as the paper's Refine does; of the two (and, ``with_init``, the init
    policy evaluated on the rebuilt robot: the design search's third source), the one that passes every check
    against the assigned motors with the best objective score is kept, earlier sources winning ties (the zero-shot
    policy first). Every evaluation is written to the candidate's directory.
    """
    t = ctx.spec.task
    job, m0 = zero_shot(ctx, rank, variant, actuators, bounds)
    out, source = Path(job.out_dir), group_dir(ctx, variant.group)
    eval_path = out / "evaluation.json"
    if not eval_path.exists():
        train_group(job, warm_start=source, timesteps=job.cfg.refine_timesteps)
        write_json(eval_path, _evaluate_job(job, out).to_dict())
    options: list[tuple[str, VariantMetrics, Path]] = [
        ("group", m0, source), ("refined", VariantMetrics.from_dict(read_json(eval_path, schemas.METRICS)), out)]
    if with_init and ctx.prior is not None:
        init_path = out / "init_evaluation.json"
        if not init_path.exists():
            write_json(init_path, _evaluate_job(job, ctx.prior.directory).to_dict())
        options.append(("init", VariantMetrics.from_dict(read_json(init_path, schemas.METRICS)), ctx.prior.directory))

    def score(metrics: VariantMetrics) -> float | None:
        return score_with_actuators(t.objective, metrics, actuators, ctx.margin, t.v_min, t.v_max)

    best: tuple[str, VariantMetrics, Path, list] | None = None
    for name, m, where in options:
        ok, r = check_with_actuators(m, actuators, t.v_min, t.v_max, t.p_max, ctx.margin)
        if ok and (best is None or not better_or_equal(t.objective, score(best[1]), score(m))):
            best = (name, m, where, r)
    if best is None:  # nothing feasible: report the fine-tuned evaluation and why it fails
        _, m, where = options[1]
        _, r = check_with_actuators(m, actuators, t.v_min, t.v_max, t.p_max, ctx.margin)
        return Refined(variant.index, actuators, job, m, where, True, False, tuple(r), m0, "refined")
    name, m, where, r = best
    return Refined(variant.index, actuators, job, m, where, name == "refined", True, tuple(r), m0, name)


# ------------------------------------------------------------------------------------------------------------------
# the whole pipeline
# ------------------------------------------------------------------------------------------------------------------


def synthesize(spec: Spec, out: Path, *, backend: str = "mujoco", executor: str = "local", workers: int | None = None,
               progress: bool = True, log: Callable[[str], None] | None = None) -> Outcome:
    """Run Algorithm 1 for ``spec`` into ``out`` (resuming finished stages) and write the result bundle."""
    from glamdring_core import results

    say = log or (lambda s: None)
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(spec, out, load_catalog(spec.catalog.name), backend, executor, workers, progress)
    check_run_dir(ctx.out, ctx.spec, ctx.backend)
    t0 = time.time()
    try:
        bounds = stage_bounds(ctx)
    except EmptyDesignSpaceError as exc:  # no admissible geometry at all: an infeasible answer, not bad input
        return _infeasible_without_variants(ctx, str(exc), time.time() - t0)
    say(f"link bounds: upper {bounds.upper[0]:.3f}–{bounds.upper[1]:.3f} m, lower {bounds.lower[0]:.3f}–{bounds.lower[1]:.3f} m")
    init = resolve_init(spec, bounds)
    ctx = attrs.evolve(ctx, init=init)
    say(f"init: {init.note}")
    search: dict[str, Any] | None = None
    if spec.screen > 0:
        from glamdring_core import design_search as ds

        bodies, screen_wall = ds.stage_screen(ctx, bounds, say)
        rebuilt, errors = ds.stage_rebuild(ctx, bounds, bodies, say)
        picked = ds.pick_candidates(ctx, rebuilt, bodies, bounds)
        variants = stage_variants(ctx, bounds, ds.candidate_variants(ctx, picked))
        search = {"bodies": bodies, "rebuilt": rebuilt, "errors": errors, "wall": screen_wall}
        say(f"screen: {sum(b.score is not None for b in bodies)}/{len(bodies)} bodies meet the spec with some motor "
            f"set; {len(variants)} candidates trained with their chosen motors")
    else:
        variants = stage_variants(ctx, bounds)
    n_groups = len({v.group for v in variants})
    say(f"{len(variants)} variants in {n_groups} groups of {spec.search.group_size}; training "
        f"{spec.training_config.total_timesteps:,} steps per group ({spec.training.preset} preset)")
    metrics = stage_train_and_evaluate(ctx, variants, bounds)
    write_json(out / "evaluations.json", [m.to_dict() for m in metrics])
    if search is not None:
        chosen, ranked, verdicts, metrics, refine_log, summary = ds.search_refine(ctx, variants, metrics, bounds, say,
                                                                                  search)
    else:
        chosen, ranked, verdicts, refine_log, summary = _paper_refine(ctx, variants, metrics, bounds, say)
    result = results.build_result(ctx, bounds, variants, metrics, verdicts, ranked, refine_log, chosen, summary,
                                  time.time() - t0, search)
    path = results.write_bundle(ctx, result, chosen, search)
    return Outcome(result.feasible, results.summary_text(result), path, result)


def refine_entry(rf: Refined, rank: int) -> dict[str, Any]:
    return {"variant": rf.variant, "rank": rank, "actuators": {j: rf.actuators[j].name for j in JOINT_TYPES},
            "feasible": rf.feasible, "fine_tuned": rf.fine_tuned, "policy_source": rf.policy_source,
            "reasons": [r.to_dict() for r in rf.reasons], "metrics": rf.metrics.to_dict(),
            "zero_shot_metrics": rf.zero_shot.to_dict()}


def _paper_refine(ctx: Context, variants: list[Variant], metrics: list[VariantMetrics], bounds: LinkBounds,
                  say: Callable[[str], None]) -> tuple[Refined | None, list[int], list[Feasibility], list, str]:
    """Algorithm 1 lines 17–22: feasibility against the catalogue, ranking, (as-built re-ranking,) and Refine in
    rank order until one candidate stays feasible."""
    spec = ctx.spec
    verdicts = stage_feasibility(ctx, metrics)
    if spec.search.assignment == "objective":
        from glamdring_core.design_search import objective_assignment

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
    for rank, idx in enumerate(ranked):
        names = verdicts[idx].assignment.names()
        acts = assigned_actuators(verdicts[idx], ctx.catalog)
        say(f"refining variant {idx} (rank {rank + 1}/{len(ranked)}) with {', '.join(f'{j}={names[j]}' for j in JOINT_TYPES)}")
        rf = refine(ctx, rank, variants[idx], acts, bounds)
        refine_log.append(refine_entry(rf, rank))
        write_json(ctx.out / "refine.json", refine_log)
        if rf.feasible:
            return rf, ranked, verdicts, refine_log, summary
        say(f"variant {idx} is no longer feasible after refinement: {'; '.join(r.message for r in rf.reasons)}; "
            "trying the next")
    return None, ranked, verdicts, refine_log, summary


def _infeasible_without_variants(ctx: Context, why: str, wall: float) -> Outcome:
    """Result bundle for a spec whose admissible link box is empty (nothing to sample or train)."""
    from glamdring_core.report import render_report
    from glamdring_core.results import summary_text

    result = RunResult(status="infeasible", spec=ctx.spec.to_dict(), objective=ctx.spec.task.objective,
                       backend=ctx.backend, bounds=None, summary="0 variants: the admissible link box is empty",
                       design=None, metrics=None, gait=None, refinement=[], variants=[], training=[], reasons=[why],
                       wall_seconds=wall, provenance=provenance(wall))
    write_text(ctx.out / "report.md", render_report(result))
    write_json(ctx.out / "result.json", result.to_dict())
    return Outcome(False, summary_text(result), ctx.out / "result.json", result)
