"""The building blocks shared by the synthesis stages: a run's :class:`Context`, a trained :class:`Variant` and the
robot it becomes, and one candidate's as-built evaluation and Refine (:func:`zero_shot`, :func:`refine`).

:mod:`glamdring_core.pipeline.synthesis` (the paper's pipeline) and :mod:`glamdring_core.pipeline.design_search` both build on these, so
neither imports the other's internals.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import attrs

from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.actuators.model import Actuator, Catalog
from glamdring_core.base import schemas
from glamdring_core.base.atomic_io import read_json, write_json
from glamdring_core.base.errors import BundleError
from glamdring_core.bundle.policy_meta import POLICY_META, POLICY_WEIGHTS
from glamdring_core.env.reward import Band, RewardConfig
from glamdring_core.env.vec_env import EnvConfig
from glamdring_core.evaluation.rollouts import VariantMetrics
from glamdring_core.judge.feasibility import check_with_actuators
from glamdring_core.judge.ranking import better_or_equal, score_with_actuators
from glamdring_core.robot.description import RobotDescription
from glamdring_core.robot.design import Body, LinkBounds, Morphology, PDGains, nominal_actuators
from glamdring_core.robot.family import family_for
from glamdring_core.spec.loader import Spec
from glamdring_core.training.group_job import GroupJob, evaluate_job, variant_dir
from glamdring_core.training.group_training import train_group
from glamdring_core.training.policy_files import load_policy
from glamdring_core.training.prior import InitChoice, Prior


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
    body: int | None = None
    """Design search with ``[search] replicas`` > 1: the index of the variant that is this body's first replica
    (its own index on that one); every replica of a body has the same link lengths and motors and another training.
    None: the variant is its own body (the paper's pipeline, one replica)."""

    @property
    def body_key(self) -> int:
        """The body this variant trains: :attr:`body`, or its own index when it is its own body."""
        return self.index if self.body is None else self.body

    def to_dict(self) -> dict[str, Any]:
        d = attrs.asdict(self)
        for optional in ("actuators", "body"):
            if d[optional] is None:
                del d[optional]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Variant:
        return cls(**{k: d[k] for k in ("index", "l_upper", "l_lower", "group", "kp", "kd", "stance")},
                   actuators=d.get("actuators"), body=d.get("body"))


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
    """Where the group policies start (a prior or scratch, :func:`glamdring_core.training.prior.resolve_init`); None =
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
        return self.spec.body.to_body()

    @property
    def family(self) -> Any:
        """The spec's robot family (:class:`~glamdring_core.robot.family.RobotFamily`, ``[robot] family``)."""

        return family_for(self.spec.robot, self.spec.source)

    @property
    def payload(self) -> float:
        return self.spec.task.payload_mass

    @property
    def band(self) -> Band:
        t = self.spec.task
        return Band(t.v_min, t.v_max, t.p_max)

    @property
    def initial_phases(self) -> tuple[float, ...] | None:
        """The controller's start pattern (``[controller] init_gait``, relative phases in cycles), or None for the
        controller's own (trot)."""
        return self.spec.controller.initial_phases(self.spec.search.seed)

    @property
    def margin(self) -> float:
        return self.spec.catalog.margin

    @classmethod
    def create(cls, spec: Spec, out: Path, backend: str = "mujoco", executor: str = "local", workers: int | None = 1,
               progress: bool = False) -> Context:
        """A context for ``spec`` in run directory ``out`` (created), with the spec's catalogue loaded."""
        out.mkdir(parents=True, exist_ok=True)
        return cls(spec, out, load_catalog(spec.catalog.name), backend, executor, workers, progress)


def robot_for(ctx: Context, v: Variant, actuators: Mapping[str, Any] | None = None, payload: float | None = None) -> RobotDescription:
    """The robot description of a variant: with ``actuators``, else the motors it was built with, else the nominal
    ones (before assignment)."""

    if actuators is not None:
        acts = actuators
    elif v.actuators is not None:
        acts = {j: ctx.catalog.get(n) for j, n in v.actuators.items()}
    else:
        acts = nominal_actuators(ctx.family.joint_types, ctx.spec.catalog.name)
    st, family = v.stance, ctx.family
    return family.build(Morphology(v.l_upper, v.l_lower), ctx.body, acts, ctx.payload if payload is None else payload,
                        PDGains(kp=dict(v.kp), kd=dict(v.kd)), (*family.layout.leg_values(st), st["height"]))


def tuned_variant(ctx: Context, index: int, morph: Morphology, group: int, actuators: Mapping[str, Any],
                  payload: float, record_motors: bool = False) -> Variant:
    """TunePD (Algorithm 1 line 4) for one morphology: PD gains and stance pose (``record_motors``: the variant is
    built with ``actuators``, not the nominal motors)."""
    pose = ctx.family.stance(morph)
    gains = ctx.family.tune_pd(morph, payload, ctx.body, {j: float(actuators[j].mass) for j in ctx.family.joint_types})
    return Variant(index, float(morph.l_upper), float(morph.l_lower), group, dict(gains.kp), dict(gains.kd), pose.to_dict(),
                   {j: actuators[j].name for j in ctx.family.joint_types} if record_motors else None)


def variant_policy_dir(group_out: str | Path, variant: int) -> Path:
    """The policy that drives ``variant`` of the group trained in ``group_out``: its own best checkpoint when the
    training kept one (``GroupJob.variant_ids``), else the group's."""

    own = variant_dir(group_out, variant)
    return own if (own / POLICY_WEIGHTS).exists() and (own / POLICY_META).exists() else Path(group_out)


def trained_policy_dir(ctx: Context, variant: Variant) -> Path:
    """:func:`variant_policy_dir` of ``variant`` in its group's directory."""
    return variant_policy_dir(group_dir(ctx, variant.group), variant.index)


def group_dir(ctx: Context, group: int) -> Path:
    return ctx.out / "groups" / f"g{group:02d}"


def training_reward(ctx: Context) -> RewardConfig:
    """The reward the variants of ``ctx`` train with: ``w_power_cot`` as the power weight in a design search for
    the ``cot`` objective with ``[search] reward = "objective"``, else the defaults (the paper's pipeline)."""
    cfg = RewardConfig()
    if ctx.spec.screen > 0 and ctx.spec.search.reward == "objective" and ctx.spec.task.objective == "cot":
        return attrs.evolve(cfg, w_power=cfg.w_power_cot)
    return cfg


def refine_schedule(ctx: Context) -> str:
    """``"continue"`` or ``"restart"``: the spec's ``refine_schedule``, with ``"auto"`` resolved (continue in a
    design search, whose candidates trained on the motors they are refined on; restart in the paper's pipeline)."""
    chosen = ctx.spec.training_config.refine_schedule
    if chosen == "auto":
        return "continue" if ctx.spec.screen > 0 else "restart"
    return chosen


def _refine_job(ctx: Context, candidate: int, variant: Variant, actuators: dict[str, Any], bounds: LinkBounds) -> GroupJob:
    cfg = attrs.evolve(ctx.spec.training_config, refine_schedule=refine_schedule(ctx))
    refined = tuned_variant(ctx, variant.index, Morphology(variant.l_upper, variant.l_lower), variant.group, actuators,
                            ctx.payload)
    robot = robot_for(ctx, refined, actuators=actuators)
    return GroupJob(group=variant.group, robots=(robot,), band=ctx.band,
                    cfg=attrs.evolve(cfg, n_envs=min(cfg.n_envs, 16), batch_size=min(cfg.batch_size, min(cfg.n_envs, 16) * cfg.n_steps)),
                    reward=attrs.evolve(training_reward(ctx), ramp_fraction=1e-9), out_dir=str(refine_dir(ctx, variant.index, actuators)),
                    seed=ctx.spec.search.seed * 1000 + 500 + candidate, backend=ctx.backend,
                    bounds=ctx.observation_bounds(bounds), progress=ctx.progress,
                    catalog=ctx.spec.catalog.name, margin=ctx.margin, objective=ctx.spec.task.objective,
                    thermal=ctx.spec.search.thermal_check,
                    excursion_seconds=ctx.spec.catalog.excursion_seconds,
                    env=EnvConfig(controller=ctx.spec.controller.name, init_phases=ctx.initial_phases),
                    terrain=ctx.spec.task.ground)


def refine_key(variant: int, actuators: Mapping[str, Actuator], joint_types: Sequence[str]) -> dict[str, Any]:
    """What a refine directory holds: the variant index and the motor name per joint type."""
    return {"variant": int(variant), "actuators": {j: actuators[j].name for j in joint_types}}


def refine_dir(ctx: Context, variant: int, actuators: Mapping[str, Actuator]) -> Path:
    """``refine/vNNN-<digest of the motor names>``: keyed by variant *and* motors, so a resumed run whose
    assignment changed never reuses another motor set's refinement."""

    key = refine_key(variant, actuators, ctx.family.joint_types)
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


def evaluate_policy(job: GroupJob, policy_dir: Path) -> VariantMetrics:
    """The job's deterministic evaluation of its (first) robot under the policy in ``policy_dir``."""

    policy, _ = load_policy(policy_dir)
    return evaluate_job(job, policy)[0]


def zero_shot(ctx: Context, rank: int, variant: Variant, actuators: dict[str, Any],
              bounds: LinkBounds) -> tuple[GroupJob, VariantMetrics]:
    """The candidate rebuilt with ``actuators`` (masses, envelopes, re-tuned PD) and its group policy evaluated on it
    unchanged; the evaluation is cached as the candidate's ``zero_shot_evaluation.json``."""
    job = _refine_job(ctx, rank, variant, actuators, bounds)
    out = Path(job.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _check_candidate(out, refine_key(variant.index, actuators, ctx.family.joint_types))
    zs_path = out / "zero_shot_evaluation.json"
    if not zs_path.exists():
        write_json(zs_path, evaluate_policy(job, trained_policy_dir(ctx, variant)).to_dict())
    return job, VariantMetrics.from_dict(read_json(zs_path, schemas.METRICS))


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
    out, source = Path(job.out_dir), trained_policy_dir(ctx, variant)
    eval_path = out / "evaluation.json"
    if not eval_path.exists():
        train_group(job, warm_start=source, timesteps=job.cfg.refine_timesteps)
        write_json(eval_path, evaluate_policy(job, out).to_dict())
    options: list[tuple[str, VariantMetrics, Path]] = [
        ("group", m0, source), ("refined", VariantMetrics.from_dict(read_json(eval_path, schemas.METRICS)), out)]
    if with_init and ctx.prior is not None:
        init_path = out / "init_evaluation.json"
        if not init_path.exists():
            write_json(init_path, evaluate_policy(job, ctx.prior.directory).to_dict())
        options.append(("init", VariantMetrics.from_dict(read_json(init_path, schemas.METRICS)), ctx.prior.directory))

    def score(metrics: VariantMetrics) -> float | None:
        return score_with_actuators(t.objective, metrics, actuators, ctx.margin, t.v_min, t.v_max)

    best: tuple[str, VariantMetrics, Path, list] | None = None
    for name, m, where in options:
        ok, r = check_with_actuators(m, actuators, t.v_min, t.v_max, t.p_max, ctx.margin,
                                     thermal=ctx.spec.search.thermal_check)
        if ok and (best is None or not better_or_equal(t.objective, score(best[1]), score(m))):
            best = (name, m, where, r)
    if best is None:  # nothing feasible: report the fine-tuned evaluation and why it fails
        _, m, where = options[1]
        _, r = check_with_actuators(m, actuators, t.v_min, t.v_max, t.p_max, ctx.margin,
                                     thermal=ctx.spec.search.thermal_check)
        return Refined(variant.index, actuators, job, m, where, True, False, tuple(r), m0, "refined")
    name, m, where, r = best
    return Refined(variant.index, actuators, job, m, where, name == "refined", True, tuple(r), m0, name)


def refine_entry(rf: Refined, rank: int, joint_types: Sequence[str]) -> dict[str, Any]:
    return {"variant": rf.variant, "rank": rank, "actuators": {j: rf.actuators[j].name for j in joint_types},
            "feasible": rf.feasible, "fine_tuned": rf.fine_tuned, "policy_source": rf.policy_source,
            "reasons": [r.to_dict() for r in rf.reasons], "metrics": rf.metrics.to_dict(),
            "zero_shot_metrics": rf.zero_shot.to_dict()}
