"""The result bundle of a synthesis: ``result.json``, robot files, policy files, plots, ``report.md`` and ``report.html``.

``result.json`` keys (docs/synthesis.md § result bundle): ``status`` (``feasible``|``infeasible``), ``spec`` (resolved),
``design`` {``link_lengths`` {``upper``, ``lower``}, ``actuators`` {joint type → motor}, ``cpg``},
``metrics`` {``velocity``, ``cot``, ``max_actuator_power``, ``payload_margin``, ``total_mass``}, ``gait``
{``phases``, ``nearest``, ``distance``}, ``variants`` (one entry per sampled variant), plus ``summary``, ``reasons``,
``refinement``, ``bounds``, ``backend``, ``wall_seconds``. ``design``/``metrics``/``gait`` are ``null`` when infeasible.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from glamdring_core.actuators.assignment import motor_cost
from glamdring_core.base.atomic_io import clean_json, read_json, write_bytes, write_json, write_text
from glamdring_core.base.errors import BundleError
from glamdring_core.base.inputs import read_limited
from glamdring_core.base.provenance import provenance
from glamdring_core.base.schemas import TRAINING_LOG
from glamdring_core.bundle.manifest import write_bundle_manifest
from glamdring_core.bundle.policy_meta import MAX_WEIGHTS_BYTES, POLICY_META, POLICY_WEIGHTS
from glamdring_core.bundle.record import RunResult
from glamdring_core.env.gaits import classify
from glamdring_core.env.observation import ANG_VEL_SCALE, OBS_CLIP, QD_SCALE, observation_dim, observation_layout
from glamdring_core.evaluation.rollouts import evaluate_with_trace
from glamdring_core.extend import registry as plugins
from glamdring_core.judge.feasibility import Feasibility, payload_margin
from glamdring_core.judge.ranking import objective_metrics, score_with_actuators
from glamdring_core.pipeline.design_search import front_entries
from glamdring_core.pipeline.replicas import bodies_of, replica_records, replica_scores
from glamdring_core.report import plots
from glamdring_core.report.front_plot import plot_pareto
from glamdring_core.report.html import write_html
from glamdring_core.report.markdown import render_report
from glamdring_core.robot.design import LinkBounds
from glamdring_core.sim.backend import SimConfig
from glamdring_core.sim.terrain import mjcf_with_terrain
from glamdring_core.spec.pipeline import paper_departures
from glamdring_core.training.group_job import job_evaluation_options
from glamdring_core.training.log import plot_groups
from glamdring_core.training.log import summarise as summarise_training
from glamdring_core.training.onnx_export import export_actor
from glamdring_core.training.policy_files import load_policy, write_sb3_zip

if TYPE_CHECKING:  # type-only: synthesis imports this module at run time
    from glamdring_core.evaluation.rollouts import VariantMetrics
    from glamdring_core.pipeline.context import Context, Refined, Variant

BUNDLE_FILES = ("result.json", "robot.xml", "robot.urdf", "policy.zip", "policy.safetensors", "policy.json",
                "policy.onnx", "envelopes.png", "variants.png", "gait.png", "training.png", "report.md",
                "report.html")


def group_training_logs(out: Path) -> dict[int, dict[str, Any]]:
    """Each group's ``training.json`` of a run directory, by group index (groups without one are left out)."""

    logs = {}
    for path in sorted((Path(out) / "groups").glob("g*/training.json")):
        try:
            logs[int(path.parent.name[1:])] = read_json(path, TRAINING_LOG)
        except (ValueError, BundleError):
            continue
    return logs


def _gait(phases: list[float]) -> dict[str, Any]:

    match = classify(phases)
    return {"phases": [float(p) for p in phases], "nearest": match.gait, "distance": float(match.distance),
            "relative_phases": [float(p) for p in match.relative_phases]}


def build_result(ctx: Context, bounds: LinkBounds, variants: Sequence[Variant], metrics: Sequence[VariantMetrics],
                 verdicts: Sequence[Feasibility], ranked: list[int], refine_log: list[dict[str, Any]],
                 chosen: Refined | None, summary: str, wall: float, search: dict[str, Any] | None = None,
                 verification: dict[str, Any] | None = None, gate: Any = None, engines: Any = None) -> RunResult:
    """Assemble ``result.json`` from the stage outputs (``chosen``: the refined design, None when infeasible;
    ``search``: the design search's stages, None for the paper's pipeline; ``verification``: the chosen design's
    simulated payload margin and randomised evaluation, :func:`glamdring_core.verify.verification.verify_design`;
    ``gate``: the robust-feasibility verdicts, :class:`glamdring_core.verify.verification.RobustnessGate`;
    ``engines``: the verdicts in the other engines, :class:`glamdring_core.verify.engines.EngineGate`)."""

    objective_name = ctx.spec.task.objective
    t = ctx.spec.task
    rows = []
    for v, m, f in zip(variants, metrics, verdicts, strict=True):
        om = objective_metrics(m, f, ctx.catalog, ctx.margin, t.v_min, t.v_max)
        rows.append({
            "index": v.index, "group": v.group, "link_lengths": {"upper": v.l_upper, "lower": v.l_lower},
            "pd": {"kp": v.kp, "kd": v.kd}, "stance": v.stance,
            "metrics": {"velocity": m.velocity, "upright": m.upright, "first_fall_time": m.first_fall_time,
                        "cot": m.cot, "cot_mechanical": m.cot_mechanical, "mechanical_power": m.mechanical_power,
                        "max_actuator_power": m.max_actuator_power, "total_power": m.total_power,
                        "power_by_joint_type": m.power_by_joint_type(), "total_mass": m.total_mass,
                        "payload_margin": om["payload_margin"]},
            "envelope_points": m.operating_points, "gait": _gait(m.phases),
            "feasible": f.feasible, "reasons": [r.message for r in f.reasons], "actuators": dict(f.assignment.actuators),
            "rank": ranked.index(v.index) if v.index in ranked else None,
        })
    result: dict[str, Any] = {
        "status": "feasible" if chosen else "infeasible",
        "spec": ctx.spec.to_dict(),
        "objective": objective_name,
        "backend": ctx.backend,
        "bounds": bounds.to_dict(),
        "summary": summary,
        "design": None, "metrics": None, "gait": None,
        "refinement": refine_log,
        "variants": rows,
        "training": [{"group": g, **summarise_training(log)} for g, log in group_training_logs(ctx.out).items()],
        "wall_seconds": wall,
        "provenance": provenance(wall),
        "init": None if ctx.init is None else ctx.init.to_dict(),
    }
    if search is not None:
        result.update(search_record(ctx, variants, search, chosen))
    gate_record = None if gate is None else gate.record()
    if gate_record is not None:
        result["robustness_gate"] = gate_record
    if ctx.spec.search.paper:
        result["pipeline"] = {"mode": "paper", "departures": paper_departures(ctx.spec, ctx.backend)}
    engines_record = None if engines is None else engines.record(chosen)
    if engines_record is not None:
        result["engines"] = engines_record
    if chosen:
        idx, m, acts = chosen.variant, chosen.metrics, chosen.actuators
        v = variants[idx]
        robot = chosen.job.robots[0]
        result["design"] = {
            "variant": idx,
            "link_lengths": {"upper": v.l_upper, "lower": v.l_lower},
            "actuators": {j: acts[j].name for j in ctx.family.joint_types},
            "actuator_cost_usd": motor_cost(acts, ctx.family.layout),
            "pd": {"kp": dict(robot.kp), "kd": dict(robot.kd)},
            "stance": {**{jt: robot.stance[i] for i, jt in enumerate(robot.layout.leg_joints)},
                       "height": robot.stance_height, "trunk_height": robot.standing_height},
            "cpg": m.cpg,
            "policy_source": chosen.policy_source,
        }
        result["metrics"] = {
            "velocity": m.velocity, "cot": m.cot, "cot_mechanical": m.cot_mechanical,
            "mechanical_power": m.mechanical_power, "max_actuator_power": m.max_actuator_power,
            "payload_margin": payload_margin(m, acts, ctx.margin), "total_mass": m.total_mass,
            "total_power": m.total_power, "upright": m.upright, "power_by_joint_type": m.power_by_joint_type(),
        }
        if verification is not None:
            result["metrics"]["payload_margin_sim"] = verification["payload_margin_sim"]
            result["payload_margin_search"] = verification["payload_margin_search"]
            result["robustness"] = verification["robustness"]
            result["thermal"] = verification["thermal"]
        result["gait"] = _gait(m.phases)
        result["reasons"] = []
    else:
        reasons = [summary]
        for r in (r for r in refine_log if r["reasons"]):
            reasons.append(f"variant {r['variant']} failed after refinement: " + "; ".join(x["message"] for x in r["reasons"]))
        if gate is not None:
            reasons.extend(gate.reasons())
        if not ranked:
            reasons.append("no sampled variant passed every check (see variants[].reasons)")
        result["reasons"] = reasons
    return RunResult.from_dict(clean_json(result), str(ctx.out / "result.json"))


def search_record(ctx: Context, variants: Sequence[Variant], search: dict[str, Any],
                  chosen: Refined | None) -> dict[str, Any]:
    """``screen``, ``finalists`` and ``choice`` of ``result.json`` (design search)."""

    t = ctx.spec.task
    errors = [abs(e["estimated_cot"] / e["rebuilt_cot"] - 1.0) for e in search["errors"]
              if e["estimated_cot"] and e["rebuilt_cot"] and e["rebuilt_upright"]]
    screen = {"n": len(search["bodies"]), "meeting_spec": sum(b.score is not None for b in search["bodies"]),
              "wall_seconds": search["wall"], "rebuilt": len(search["rebuilt"]),
              "estimate_error": {"n": len(errors), "cot_median_abs_rel": float(np.median(errors)) if errors else None,
                                 "cot_max_abs_rel": float(np.max(errors)) if errors else None,
                                 "fell_as_built": sum(not e["rebuilt_upright"] for e in search["errors"])}}
    finalists = []
    refined = search.get("finalists", [])
    scored = [(rf, score_with_actuators(t.objective, rf.metrics, dict(rf.actuators), ctx.margin, t.v_min, t.v_max)
               if rf.feasible else None) for rf in refined]
    as_built = search.get("as_built", [])
    scores = replica_scores(variants, as_built, scored)
    metrics = {a.variant: a.metrics for a in as_built} | {rf.variant: rf.metrics for rf in refined}
    sources = {rf.variant: rf.policy_source for rf in refined}
    score_of = {rf.variant: sc for rf, sc in scored}
    bodies = {b.body: b for b in bodies_of(variants, scores)}
    for rf in refined:
        v, m, acts = variants[rf.variant], rf.metrics, dict(rf.actuators)
        body = bodies.get(v.body_key)
        finalists.append({
            "variant": rf.variant, "link_lengths": {"upper": v.l_upper, "lower": v.l_lower},
            "actuators": {j: acts[j].name for j in ctx.family.joint_types}, "policy_source": rf.policy_source,
            "feasible": rf.feasible, "velocity": m.velocity, "cot": m.cot, "cot_mechanical": m.cot_mechanical,
            "max_actuator_power": m.max_actuator_power, "payload_margin": payload_margin(m, acts, ctx.margin),
            "total_mass": m.total_mass, "cost_usd": float(4 * sum(a.cost for a in acts.values())),
            "score": score_of[rf.variant], "body": v.body_key,
            **(replica_records(body, metrics, sources) if body is not None else {}),
        })
    choice = None
    if chosen is not None:
        mine = next(f for f in finalists if f["variant"] == chosen.variant)
        others = [f for f in finalists if f is not mine and f["score"] is not None]

        sign = -1.0 if plugins.registry("objective").get(t.objective).direction == "max" else 1.0
        others.sort(key=lambda f: sign * f["score"])
        runner = (f"; runner-up variant {others[0]['variant']} at {others[0]['score']:.3f}" if others else "")
        spread = mine.get("replica_spread", {})
        if spread.get("n", 1) > 1 and spread.get("cot_median") is not None:
            choice = (f"variant {chosen.variant}'s body has the best median {t.objective} over its "
                      f"{spread['n']} trainings ({spread['feasible']} feasible, CoT {spread['cot_min']:.3f} / "
                      f"{spread['cot_median']:.3f} / {spread['cot_max']:.3f} min / median / max); its best replica "
                      f"is shipped ({mine['score']:.3f}, policy: {chosen.policy_source}); "
                      f"{sum(f['feasible'] for f in finalists)} feasible finalists, chosen from "
                      f"{screen['meeting_spec']} screened bodies that meet the spec{runner}")
        else:
            choice = (f"variant {chosen.variant} has the best {t.objective} as built ({mine['score']:.3f}, policy: "
                      f"{chosen.policy_source}) of {sum(f['feasible'] for f in finalists)} feasible finalists, "
                      f"chosen from {screen['meeting_spec']} screened bodies that meet the spec{runner}")
    return {"screen": screen, "finalists": finalists, "choice": choice}


def chosen_refinement(result: RunResult) -> dict[str, Any] | None:
    """The selected design's refined operating points (the refinement entry of its variant), None when infeasible."""
    if result.design is None:
        return None
    entries = [r for r in result.refinement if r["variant"] == result.design.variant and r["feasible"]]
    return (entries or result.refinement)[-1]["metrics"]["operating_points"] if result.refinement else None


def engines_text(engines: dict[str, Any] | None, backend: str) -> str:
    """``; in pybullet: v̄ = … m/s, CoT = … (feasible, 4 % from mujoco)`` for each other engine of ``result.json``
    ``engines`` (empty without one), with a warning when an engine disagrees."""
    if not engines or backend not in engines:
        return ""
    parts = []
    for e in engines["required"]:
        r = engines.get(e)
        if e == backend or not isinstance(r, dict):
            continue
        cot = "n/a" if r.get("cot") is None else f"{r['cot']:.3f}"
        parts.append(f"; in {e}: v̄ = {r['velocity']:.3f} m/s, CoT = {cot} "
                     f"({'feasible' if r['feasible'] else 'INFEASIBLE'}, {r['velocity_gap']:.0%} from {backend})")
    if not engines.get("agree", True):
        parts.append(" — no finalist holds in every engine: this design holds in " + backend + " only")
    return "".join(parts)


def summary_text(result: RunResult) -> str:
    """A few lines for the terminal."""
    d, m, g = result.design, result.metrics, result.gait
    if d is None or m is None or g is None:
        return "INFEASIBLE: " + " | ".join(result.reasons)
    a = d.actuators
    cot = f"{m.cot:.3f}" if m.cot is not None else "n/a"
    margin = f"{m.payload_margin:.1f} kg" if m.payload_margin is not None else "n/a"
    if m.payload_margin_sim is not None:
        margin += f" quasi-static, {m.payload_margin_sim:.1f} kg simulated"
    rob = result.robustness
    robust = "" if not rob else f"; randomised: {rob['success_rate']:.2f} of {rob['episodes']} episodes meet the spec"
    robust += engines_text(result.engines, result.backend)
    return (f"FEASIBLE design (variant {d.variant}): l_upper = {d.link_lengths['upper']:.3f} m, "
            f"l_lower = {d.link_lengths['lower']:.3f} m; motors {', '.join(f'{j}={n}' for j, n in a.items())}"
            f"\n  v̄ = {m.velocity:.3f} m/s, CoT = {cot}, max actuator power = "
            f"{m.max_actuator_power:.1f} W, payload margin = {margin}, mass = {m.total_mass:.2f} kg; "
            f"gait ≈ {g.nearest} (distance {g.distance:.3f}){robust}\n  {result.summary}")


def onnx_metadata(meta: dict[str, Any], job: Any) -> dict[str, Any]:
    """What ``policy.onnx`` records about its input and output (``glamdring_*`` metadata keys)."""

    obs_dim, action_dim = int(meta["obs_dim"]), int(meta["action_dim"])
    controller_dim = obs_dim - observation_dim(0, action_dim)
    return {
        "glamdring_observation_layout": observation_layout(controller_dim, action_dim),
        "glamdring_observation_scales": {"joint_velocities": QD_SCALE, "base_angular_velocity": ANG_VEL_SCALE,
                                         "clip": OBS_CLIP, "link_lengths": "2 (l − lo)/(hi − lo) − 1 over bounds"},
        "glamdring_action_bounds": [-1.0, 1.0],
        "glamdring_action_mode": job.cfg.action_mode,
        "glamdring_controller": job.env.controller,
        "glamdring_control_dt": job.cfg.control_dt,
        "glamdring_bounds": {"upper": list(job.bounds[0]), "lower": list(job.bounds[1])} if job.bounds else None,
    }


def write_bundle(ctx: Context, result: RunResult, chosen: Refined | None, search: dict[str, Any] | None = None) -> Path:
    """Write robot files, policy files, plots, ``report.md``, ``report.html`` and finally ``result.json`` into ``ctx.out`` (with a
    design search also ``front.json`` and ``pareto.png``)."""

    out = ctx.out
    if search is not None:

        front = front_entries(search["bodies"], search["rebuilt"])
        write_json(out / "front.json", front)
        plot_pareto(out / "pareto.png", front, result)
    selected = None
    acts_for_plot: dict[str, Any] = {}
    if chosen:
        idx, job, acts, policy_dir = chosen.variant, chosen.job, chosen.actuators, chosen.policy_dir
        selected = idx
        acts_for_plot = dict(acts)
        robot = job.robots[0]

        write_text(out / "robot.xml", mjcf_with_terrain(
            robot.to_mjcf(friction=SimConfig().friction, timestep=job.cfg.physics_dt, standalone=True), job.terrain))
        write_text(out / "robot.urdf", robot.to_urdf())

        src = Path(policy_dir)
        load_policy(src)  # verify the cached weights and metadata before publishing them
        for name in (POLICY_WEIGHTS, POLICY_META):
            write_bytes(out / name, read_limited(src / name, MAX_WEIGHTS_BYTES))
        policy, meta = load_policy(out)
        write_sb3_zip(policy, job.cfg, out / "policy.zip")
        export_actor(policy, out / "policy.onnx", onnx_metadata(meta, job))
        write_json(out / "design_robot.json", {"variant": idx, "actuators": {j: acts[j].name for j in ctx.family.joint_types}})

        _, trace = evaluate_with_trace([robot], policy, job.band, **{**job_evaluation_options(job), "eval_seconds": 3.0})
        g = result.gait
        assert g is not None
        plots.plot_gait(out / "gait.png", trace, legs=ctx.family.layout.legs,
                        title=f"Selected design: nearest gait {g.nearest} (distance {g.distance:.3f})")
    else:
        remove_design_files(out)
        strongest = ctx.catalog.strongest()
        acts_for_plot = {j: strongest for j in ctx.family.joint_types}
    refined = chosen_refinement(result)
    plots.plot_envelopes(out / "envelopes.png", result.variants, acts_for_plot, ctx.margin, selected, refined,
                         catalog=ctx.catalog)
    t = ctx.spec.task
    plots.plot_variants(out / "variants.png", result.variants, t.v_min, t.v_max, t.p_max, selected)
    if result.robustness:
        plots.plot_robustness(out / "robustness.png", result.robustness, t.v_min, t.v_max, t.p_max)
    logs = group_training_logs(out)
    if logs:

        plot_groups(out / "training.png", logs)

    write_text(out / "report.md", render_report(result))
    write_html(result, out)  # one self-contained page: the figures above embedded
    write_json(out / "result.json", result.to_dict())

    write_bundle_manifest(out, ctx.init)  # last: lists every artefact above with its size and SHA-256
    return out / "result.json"


#: Files that describe a selected design; a rerun that ends infeasible removes them, so no stale robot or policy
#: sits beside an infeasible ``result.json``.
DESIGN_FILES = ("robot.xml", "robot.urdf", "policy.zip", "policy.safetensors", "policy.json", "policy.onnx",
                "design_robot.json", "gait.png", "gait.pdf", "gait.svg", "gait.mp4", "gait.gif", "robustness.png")


def remove_design_files(out: Path) -> list[str]:
    """Delete the design files (:data:`DESIGN_FILES`) of ``out``; returns the names removed."""
    removed = []
    for name in DESIGN_FILES:
        p = Path(out) / name
        if p.is_file() or p.is_symlink():
            p.unlink()
            removed.append(name)
    return removed
