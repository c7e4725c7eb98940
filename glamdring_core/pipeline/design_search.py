"""Design search (``[search] screen = N > 0``, ours): screen bodies × motors with the init policy, train what will be
built, revisit the motors, refine the finalists as built.

    screen: N bodies (:func:`glamdring_core.pipeline.screen.screen_points`) built with the nominal motors, evaluated zero-shot
        with the init policy; every catalogue motor set priced on each gait (:mod:`glamdring_core.judge.motor_sets`)
    → as-built check: the 4·K best bodies rebuilt with their chosen set (PD re-tuned) and evaluated again; their sets
        re-priced on the rebuilt gait (the first pass is an estimate: its error is recorded)
    → candidates: the K // replicas best as built, each at least :data:`SPREAD` of the box from every better one,
        grouped by total leg length (similar bodies share a policy), built and trained with their chosen motors,
        each body ``[search] replicas`` times in groups of its own (:mod:`glamdring_core.pipeline.replicas`)
    → motor revisit: after training each candidate's set is re-chosen on its trained gait; a changed set is rebuilt
        and evaluated zero-shot, until the choice stops changing or :data:`MAX_REVISITS` rounds
    → finalists: the ``[search] finalists`` bodies with the best median over their replicas as built, each body's
        best replica fine-tuned as built (Refine); of the group policy, the fine-tuned policy and the init policy on
        the finalist as built, the feasible one the objective scores best is kept; the finalist whose body's median
        (the refined score in place of its replica's) is best is the design.

Every stage caches its output in the run directory (``screen.json``, ``screen_rebuilt.json``, ``revisit.json``,
``refine/…``), so a rerun resumes.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import attrs
import numpy as np

from glamdring_core.actuators.assignment import Assignment
from glamdring_core.actuators.model import Actuator
from glamdring_core.base import schemas
from glamdring_core.base.atomic_io import read_json, write_json
from glamdring_core.base.pareto import pareto_mask
from glamdring_core.evaluation.rollouts import VariantMetrics
from glamdring_core.extend import registry as plugins
from glamdring_core.judge.feasibility import Feasibility, Reason, check_with_actuators, summarise
from glamdring_core.judge.motor_sets import Limits, MotorSetEstimate, best_motor_set, non_dominated, price_motor_sets
from glamdring_core.judge.ranking import rank as rank_items
from glamdring_core.judge.ranking import score_with_actuators
from glamdring_core.pipeline.context import (
    evaluate_policy,
    refine,
    refine_entry,
    robot_for,
    trained_policy_dir,
    tuned_variant,
    zero_shot,
)
from glamdring_core.pipeline.replicas import bodies_of, has_replicas, rank_bodies, replica_count, replica_scores
from glamdring_core.pipeline.screen import evaluate_robots, screen_points
from glamdring_core.robot.design import LinkBounds, Morphology, nominal_actuators
from glamdring_core.training.group_training import train_group
from glamdring_core.verify.engines import EngineGate, choose

if TYPE_CHECKING:  # type-only: synthesis imports this module at run time
    from glamdring_core.pipeline.context import Context, Refined, Variant
    from glamdring_core.training.group_job import GroupJob

SCREEN_FILE = "screen.json"
REBUILT_FILE = "screen_rebuilt.json"
REVISIT_FILE = "revisit.json"
REBUILD_FACTOR = 4
"""Bodies rebuilt with their chosen motors per trained variant: the first-pass score is an estimate, so a few times
K are checked as built before K are taken."""
SPREAD = 0.25
"""Minimum distance between two candidates, as a fraction of 1/√K of the unit box: keeps the K groups' bodies
apart without pushing candidates into poor regions (1/√K is the spacing of K evenly spread points)."""
MAX_REVISITS = 3
"""Rounds of re-choosing a trained candidate's motors and re-evaluating it; a set that still changes after this is
judged as last built."""


@attrs.frozen
class Screened:
    """One screened body: link lengths (m), its zero-shot gait, and its best motor set with the objective's score."""

    index: int
    l_upper: float
    l_lower: float
    metrics: VariantMetrics
    built: dict[str, str]
    """Motors the gait was evaluated with."""
    best: MotorSetEstimate | None
    score: float | None
    front: tuple[MotorSetEstimate, ...]
    """The feasible sets no other set of this body beats on CoT, cost and payload margin at once."""


def limits(ctx: Context) -> Limits:
    t = ctx.spec.task
    return Limits(t.v_min, t.v_max, t.p_max, ctx.margin, t.max_cost_usd)


def _acts(ctx: Context, names: Mapping[str, str]) -> dict[str, Actuator]:
    return {j: ctx.catalog.get(names[j]) for j in ctx.family.joint_types}


def price(ctx: Context, index: int, l_upper: float, l_lower: float, m: VariantMetrics,
          built: Mapping[str, str]) -> Screened:
    """Every motor set priced on ``m`` (evaluated with ``built``); the objective's best and this body's front."""
    t = ctx.spec.task
    sets = price_motor_sets(m, _acts(ctx, built), ctx.catalog, limits(ctx))
    pick = best_motor_set(t.objective, sets, m.upright, t.v_min <= m.velocity <= t.v_max)
    return Screened(index, l_upper, l_lower, m, dict(built), None if pick is None else pick[0],
                    None if pick is None else pick[1], tuple(non_dominated(sets)))


def _options(ctx: Context, bounds: LinkBounds) -> dict[str, Any]:
    cfg = ctx.spec.training_config
    return {"eval_seconds": cfg.eval_seconds, "settle_seconds": cfg.settle_seconds, "backend": ctx.backend,
            "bounds": ctx.observation_bounds(bounds), "seed": ctx.spec.search.seed * 1000, "physics_dt": cfg.physics_dt,
            "control_dt": cfg.control_dt, "action_mode": cfg.action_mode, "controller": ctx.spec.controller.name,
            "init_phases": ctx.initial_phases, "terrain": ctx.spec.task.ground,
            "excursion_seconds": ctx.spec.catalog.excursion_seconds}


def init_policy_dir(ctx: Context) -> str | None:
    """The init policy's directory (the prior's), or None from scratch (the screen then holds the CPG's initial
    parameters: the zero-increment gait)."""
    return None if ctx.prior is None else str(ctx.prior.directory)


def stage_screen(ctx: Context, bounds: LinkBounds, say: Callable[[str], None]) -> tuple[list[Screened], float]:
    """The screen (cached in ``screen.json``): N bodies, nominal motors, zero-shot; returns them priced and the
    evaluation's wall time (s; 0 when read from the cache)."""

    path = ctx.out / SCREEN_FILE
    nominal = nominal_actuators(ctx.family.joint_types, ctx.spec.catalog.name)
    names = {j: nominal[j].name for j in ctx.family.joint_types}
    wall = 0.0
    if path.exists():
        rows = read_json(path, schemas.SCREEN)
    else:
        t0 = time.time()
        morphs = screen_points(bounds, ctx.spec.screen, ctx.spec.search.seed, ctx.family.rules)
        robots = [robot_for(ctx, tuned_variant(ctx, i, m, 0, nominal, ctx.payload)) for i, m in enumerate(morphs)]
        say(f"screen: {len(robots)} bodies zero-shot with "
            f"{'the init policy' if init_policy_dir(ctx) else 'the CPG initial parameters (scratch)'}")
        metrics = evaluate_robots(robots, init_policy_dir(ctx), ctx.band, _options(ctx, bounds), ctx.workers)
        rows = [{"upper": m.l_upper, "lower": m.l_lower, "actuators": names, "metrics": x.to_dict()}
                for m, x in zip(morphs, metrics, strict=True)]
        write_json(path, rows)
        wall = time.time() - t0
    return [price(ctx, i, r["upper"], r["lower"], VariantMetrics.from_dict(r["metrics"]), r["actuators"])
            for i, r in enumerate(rows)], wall


def _sign(ctx: Context) -> float:
    return -1.0 if plugins.registry("objective").get(ctx.spec.task.objective).direction == "max" else 1.0


def ranked(ctx: Context, bodies: Sequence[Screened]) -> list[Screened]:
    """Bodies with a feasible motor set, best score first (ties: cost, then screen order)."""
    s = _sign(ctx)
    ok = [b for b in bodies if b.score is not None and b.best is not None]
    return sorted(ok, key=lambda b: (s * float(b.score or 0.0), b.best.cost_usd if b.best else 0.0, b.index))


def stage_rebuild(ctx: Context, bounds: LinkBounds, bodies: list[Screened],
                  say: Callable[[str], None]) -> tuple[list[Screened], list[dict[str, Any]]]:
    """The as-built check (cached in ``screen_rebuilt.json``): the best REBUILD_FACTOR·K bodies rebuilt with their
    chosen set and evaluated again, re-priced on that gait. Returns them and, per body, the first-pass estimate
    against the rebuilt evaluation of the same set."""

    path = ctx.out / REBUILT_FILE
    top = ranked(ctx, bodies)[:REBUILD_FACTOR * ctx.spec.k]
    if path.exists():
        rows = read_json(path, schemas.SCREEN)
    else:
        robots = []
        for b in top:
            assert b.best is not None
            acts = _acts(ctx, b.best.actuators)
            robots.append(robot_for(ctx, tuned_variant(ctx, b.index, Morphology(b.l_upper, b.l_lower), 0, acts,
                                                       ctx.payload, record_motors=True)))
        say(f"as-built check: the best {len(robots)} screened bodies rebuilt with their chosen motors")
        metrics = evaluate_robots(robots, init_policy_dir(ctx), ctx.band, _options(ctx, bounds), ctx.workers)
        rows = [{"upper": b.l_upper, "lower": b.l_lower, "index": b.index, "actuators": dict(b.best.actuators),
                 "metrics": x.to_dict()} for b, x in zip(top, metrics, strict=True) if b.best is not None]
        write_json(path, rows)
    rebuilt, errors = [], []
    by_index = {b.index: b for b in bodies}
    for r in rows:
        m = VariantMetrics.from_dict(r["metrics"])
        first = by_index[int(r["index"])]
        rebuilt.append(price(ctx, int(r["index"]), r["upper"], r["lower"], m, r["actuators"]))
        if first.best is not None:
            errors.append({"index": int(r["index"]), "actuators": dict(r["actuators"]),
                           "estimated_cot": first.best.cot, "rebuilt_cot": m.cot,
                           "estimated_velocity": first.best.velocity, "rebuilt_velocity": m.velocity,
                           "rebuilt_upright": m.upright})
    return rebuilt, errors


def replicas(ctx: Context) -> int:
    """Trainings per candidate body (:func:`glamdring_core.pipeline.replicas.replica_count` of the spec's)."""
    return replica_count(ctx.spec.search.replicas, ctx.spec.k)


def pick_candidates(ctx: Context, rebuilt: list[Screened], bodies: list[Screened], bounds: LinkBounds) -> list[Screened]:
    """The K // replicas candidate bodies: best as built first, each ≥ SPREAD/√K (unit box) from every candidate
    taken before it; filled with the next best (as built, then first pass, then any screened body) when too few are
    that far apart."""
    k = ctx.spec.k // replicas(ctx)
    lo, span = bounds.lo, np.maximum(bounds.hi - bounds.lo, 1e-9)
    d_min = SPREAD / np.sqrt(k)

    def unit(b: Screened) -> np.ndarray:
        return (np.array([b.l_upper, b.l_lower]) - lo) / span

    order = ranked(ctx, rebuilt) + [b for b in ranked(ctx, bodies) if b.index not in {r.index for r in rebuilt}]
    rest = [b for b in bodies if b.index not in {o.index for o in order}]
    chosen: list[Screened] = []
    for b in order:
        if len(chosen) == k:
            break
        if all(np.linalg.norm(unit(b) - unit(c)) >= d_min for c in chosen):
            chosen.append(b)
    for b in order + rest:
        if len(chosen) == k:
            break
        if b.index not in {c.index for c in chosen}:
            chosen.append(b)
    return chosen


def candidate_variants(ctx: Context, chosen: list[Screened]) -> list[Variant]:
    """The candidates as variants built with their chosen motors (nominal where none is feasible), PD re-tuned,
    grouped by total leg length in groups of ``group_size``; with replicas, replica r of body i is variant
    r·len(chosen) + i, and each replica of the candidates trains in groups of its own (the same bodies together,
    another seed), so no two replicas of a body ever share a training."""

    g = ctx.spec.search.group_size
    nominal = nominal_actuators(ctx.family.joint_types, ctx.spec.catalog.name)
    by_length = sorted(chosen, key=lambda b: (b.l_upper + b.l_lower, b.index))
    r_count, n = replicas(ctx), len(by_length)
    groups_per_replica = -(-n // g)
    out = []
    for r in range(r_count):
        for i, b in enumerate(by_length):
            acts = _acts(ctx, b.best.actuators) if b.best is not None else nominal
            v = tuned_variant(ctx, r * n + i, Morphology(b.l_upper, b.l_lower), r * groups_per_replica + i // g,
                              acts, ctx.payload, record_motors=True)
            out.append(attrs.evolve(v, body=i) if r_count > 1 else v)
    return out


@attrs.frozen
class AsBuilt:
    """A trained candidate after the motor revisit: its motors, the gait evaluated with them, the verdict."""

    variant: int
    actuators: dict[str, str]
    metrics: VariantMetrics
    feasible: bool
    reasons: tuple[Reason, ...]
    score: float | None
    rounds: int
    converged: bool


def revisit(ctx: Context, variants: list[Variant], metrics: list[VariantMetrics],
            bounds: LinkBounds, say: Callable[[str], None]) -> list[AsBuilt]:
    """Re-choose each trained candidate's motors on its trained gait; rebuild and re-evaluate a changed set
    (:func:`glamdring_core.pipeline.context.zero_shot`) until it stops changing (cached in ``revisit.json``). A set
    chosen on the estimate that the gait fails as built, where the set it was built with passes, is not taken: the
    candidate keeps the motors it passes with."""

    t = ctx.spec.task
    out: list[AsBuilt] = []
    for v, m in zip(variants, metrics, strict=True):
        assert v.actuators is not None
        built = dict(v.actuators)
        rounds, converged = 0, False
        while True:
            s = price(ctx, v.index, v.l_upper, v.l_lower, m, built)
            if s.best is None or s.best.actuators == built or rounds >= MAX_REVISITS:
                converged = s.best is None or s.best.actuators == built
                break
            rounds += 1
            say(f"variant {v.index}: motors {built} → {s.best.actuators} on its trained gait; re-evaluating as built")
            new = dict(s.best.actuators)
            _, m_new = zero_shot(ctx, v.index, v, _acts(ctx, new), bounds)
            ok_now, _ = check_with_actuators(m, _acts(ctx, built), t.v_min, t.v_max, t.p_max, ctx.margin)
            ok_new, why = check_with_actuators(m_new, _acts(ctx, new), t.v_min, t.v_max, t.p_max, ctx.margin)
            if ok_now and not ok_new:  # the estimate chose a set the gait fails on as built: keep the one it passes
                say(f"variant {v.index}: fails as built with {new} ({why[0].message}); keeping {built}")
                break
            built, m = new, m_new
        acts = _acts(ctx, built)
        ok, reasons = check_with_actuators(m, acts, t.v_min, t.v_max, t.p_max, ctx.margin)
        cost = 4 * sum(a.cost for a in acts.values())
        if t.max_cost_usd is not None and cost > t.max_cost_usd:
            reasons.append(Reason("cost", f"motor cost {cost:.0f} USD > max_cost_usd = {t.max_cost_usd:g} USD",
                                  value=cost, limit=t.max_cost_usd))
            ok = False
        score = score_with_actuators(t.objective, m, acts, ctx.margin, t.v_min, t.v_max) if ok else None
        out.append(AsBuilt(v.index, built, m, ok and score is not None, tuple(reasons), score, rounds, converged))
    write_json(ctx.out / REVISIT_FILE, [{**attrs.asdict(a, recurse=False), "metrics": a.metrics.to_dict(),
                                         "reasons": [r.to_dict() for r in a.reasons]} for a in out])
    return out


def finalist_order(ctx: Context, as_built: list[AsBuilt], variants: Sequence[Variant] | None = None) -> list[int]:
    """Feasible candidates as built, best first (ties: variant order). With replicas (``variants`` given), one per
    body: each body's best feasible replica, the bodies ranked on the median of their replicas' scores
    (:func:`glamdring_core.pipeline.replicas.rank_bodies`)."""
    s = _sign(ctx)
    if variants is not None and has_replicas(variants):
        best = [b.best(s) for b in rank_bodies(bodies_of(variants, replica_scores(variants, as_built, ())), s)]
        return [v for v in best if v is not None]
    ok = [a for a in as_built if a.feasible and a.score is not None]
    return [a.variant for a in sorted(ok, key=lambda a: (s * float(a.score or 0.0), a.variant))]


def front_entries(bodies: Sequence[Screened], rebuilt: Sequence[Screened]) -> list[dict[str, Any]]:
    """``front.json``: every screened body × each motor set of its own front (as re-priced on the rebuilt gait for
    the bodies checked as built), with the global Pareto front over (CoT ↓, velocity ↑, cost ↓) flagged."""

    as_built = {b.index: b for b in rebuilt}
    rows: list[dict[str, Any]] = []
    for b in bodies:
        src = as_built.get(b.index, b)
        for e in src.front:
            rows.append({"screen_index": b.index, "upper": b.l_upper, "lower": b.l_lower,
                         "actuators": dict(e.actuators), "velocity": e.velocity, "cot": e.cot,
                         "cot_mechanical": e.cot_mechanical, "max_actuator_power": e.max_actuator_power,
                         "payload_margin": e.payload_margin, "total_mass": e.total_mass, "cost_usd": e.cost_usd,
                         "feasible": e.feasible, "estimated": e.estimated,
                         "source": "as_built" if b.index in as_built else "screen"})
    if rows:
        vals = np.array([[np.inf if r["cot"] is None else r["cot"], -r["velocity"], r["cost_usd"]] for r in rows])
        for r, on in zip(rows, pareto_mask(vals), strict=True):
            r["pareto"] = bool(on)
    return rows


def refine_training(args: tuple[GroupJob, str]) -> None:
    """Worker entry point (picklable): Refine's warm-start fine-tuning of one candidate and its evaluation."""

    job, source = args
    out = Path(job.out_dir)
    train_group(job, warm_start=Path(source), timesteps=job.cfg.refine_timesteps)
    write_json(out / "evaluation.json", evaluate_policy(job, out).to_dict())


def train_refines_in_parallel(ctx: Context, indices: list[int], variants: list[Variant],
                               motors: Mapping[int, Mapping[str, str]], bounds: LinkBounds) -> None:
    """Run the fine-tunings of several finalists at once on the local executor's workers (:func:`refine` then finds
    them done); with another executor, or one finalist, :func:`refine` trains each in turn."""

    if ctx.executor != "local":
        return
    jobs = []
    for idx in indices:
        acts = {j: ctx.catalog.get(n) for j, n in motors[idx].items()}
        job, _ = zero_shot(ctx, idx, variants[idx], acts, bounds)
        if not (Path(job.out_dir) / "evaluation.json").exists():
            jobs.append((job, str(trained_policy_dir(ctx, variants[idx]))))
    if len(jobs) > 1:
        plugins.registry("executor").get(ctx.executor)(ctx.workers).map(refine_training, jobs)


def objective_assignment(ctx: Context, variants: list[Variant], metrics: list[VariantMetrics],
                          verdicts: list[Feasibility]) -> list[Feasibility]:
    """Each feasible verdict's motors replaced by the set the objective scores best on the variant's gait
    (:mod:`glamdring_core.judge.motor_sets`; an estimate, checked as built by the as-built re-ranking and Refine); a
    variant no set fits (e.g. over ``max_cost_usd``) becomes infeasible."""

    out = []
    for v, m, f in zip(variants, metrics, verdicts, strict=True):
        if not f.feasible:
            out.append(f)
            continue
        built = v.actuators or {j: a.name for j, a in nominal_actuators(ctx.family.joint_types, ctx.spec.catalog.name).items()}
        s = price(ctx, v.index, v.l_upper, v.l_lower, m, built)
        if s.best is None:
            out.append(Feasibility(False, (Reason("motors", "no catalogue motor set meets every check"),),
                                   f.assignment))
        else:
            out.append(Feasibility(True, (), Assignment(dict(s.best.actuators), [], dict(f.assignment.ratios))))
    write_json(ctx.out / "feasibility.json", [f.to_dict() for f in out])
    return out


def search_refine(ctx: Context, variants: list[Variant], metrics: list[VariantMetrics], bounds: LinkBounds,
                   say: Callable[[str], None], search: dict[str, Any], gate: Any = None,
                   engines: EngineGate | None = None) -> tuple:
    """Design search after training: motor revisit, then Refine of the ``finalists`` best as built; the best
    feasible finalist (that the robustness ``gate`` accepts, :class:`~glamdring_core.verify.verification.RobustnessGate`,
    and that holds in every engine of ``[task] engines``, :class:`~glamdring_core.verify.engines.EngineGate`, else
    the best in the run's engine) is the design. Returns (chosen, order, verdicts, as-built metrics, refine log,
    summary)."""

    t = ctx.spec.task
    as_built = revisit(ctx, variants, metrics, bounds, say)
    verdicts = [Feasibility(a.feasible, tuple(a.reasons), Assignment(dict(a.actuators), [])) for a in as_built]
    write_json(ctx.out / "feasibility.json", [v.to_dict() for v in verdicts])
    summary = summarise(verdicts)
    say(summary)
    order = finalist_order(ctx, as_built, variants)
    train_refines_in_parallel(ctx, order[:ctx.spec.search.finalists], variants,
                               {a.variant: a.actuators for a in as_built}, bounds)
    refine_log: list[dict[str, Any]] = []
    done: list[Refined] = []
    for rank, idx in enumerate(order):
        if sum(r.feasible for r in done) >= ctx.spec.search.finalists:
            break
        acts = {j: ctx.catalog.get(n) for j, n in as_built[idx].actuators.items()}
        say(f"finalist {rank + 1}: variant {idx} with {', '.join(f'{j}={acts[j].name}' for j in ctx.family.joint_types)}")
        rf = refine(ctx, idx, variants[idx], acts, bounds, with_init=True)
        done.append(rf)
        refine_log.append(refine_entry(rf, rank, ctx.family.joint_types))
        write_json(ctx.out / "refine.json", refine_log)
    feasible = [r for r in done if r.feasible]
    scored = [(k, score_with_actuators(t.objective, r.metrics, dict(r.actuators), ctx.margin, t.v_min, t.v_max))
              for k, r in enumerate(feasible)]
    if has_replicas(variants):
        best_first = replica_ranked(ctx, variants, as_built, feasible, scored)
    else:
        ranked = rank_items(plugins.registry("objective").get(t.objective), scored)  # stable: earlier first on a tie
        best_first = [feasible[k] for k in ranked] + [feasible[k] for k, s in scored if s is None]
    chosen = choose(best_first, gate, engines)
    search["finalists"] = done
    search["as_built"] = as_built
    return chosen, order, verdicts, [a.metrics for a in as_built], refine_log, summary


def replica_ranked(ctx: Context, variants: Sequence[Variant], as_built: Sequence[AsBuilt], feasible: list[Refined],
                   scored: list[tuple[int, float | None]]) -> list[Refined]:
    """The feasible refined finalists best first by their body's median over its replicas (the refined replica's
    score in place of its as-built one), fewer failing replicas first."""
    s = _sign(ctx)
    scores = replica_scores(variants, as_built, [(feasible[k], sc) for k, sc in scored])
    order = {b.body: rank for rank, b in enumerate(rank_bodies(bodies_of(variants, scores), s))}
    keyed = [(order.get(variants[rf.variant].body_key, len(order)), k) for k, rf in enumerate(feasible)]
    return [feasible[k] for _, k in sorted(keyed)]
