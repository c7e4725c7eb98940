"""``report.md``: a synthesis result a person can read top to bottom (rendered from ``result.json`` alone, so
``glamdring report DIR`` can regenerate it)."""

from __future__ import annotations

from typing import Any

from glamdring_core.base.layout import joint_type_abbrev, joint_type_label
from glamdring_core.bundle.record import RunResult
from glamdring_core.robot.family import default_layout


def fmt(x: Any, spec: str = ".3f") -> str:
    """``x`` formatted with ``spec``, ``—`` for None."""
    return "—" if x is None else format(x, spec)


_f = fmt


def motors_text(actuators: dict[str, Any] | None) -> str:
    """The motor names of a joint type → motor table, ``/``-separated in its order (``—`` where none is assigned)."""
    return " / ".join(str(name or "—") for name in (actuators or {}).values()) or "—"


def result_joint_types(result: RunResult) -> tuple[str, ...]:
    """The run's joint types, in the order its motor tables list them (the first non-empty one of the design, the
    variant rows, the finalists and the refinement log); the default robot family's without any."""
    tables = [result.design.actuators if result.design is not None else None]
    tables += [r.get("actuators") for rows in (result.variants, result.finalists or [], result.refinement or [])
               for r in rows]
    return next((tuple(t) for t in tables if isinstance(t, dict) and t), default_layout().joint_types)


def joint_types_text(joint_types: Any, abbreviated: bool = False) -> str:
    """Joint types in words (:func:`~glamdring_core.base.layout.joint_type_label`) or abbreviated
    (:func:`~glamdring_core.base.layout.joint_type_abbrev`), ``/``-separated."""
    return " / ".join(joint_type_abbrev(j) if abbreviated else joint_type_label(j) for j in joint_types)


POLICY_HOW = {"group": "zero-shot (group policy kept)", "refined": "after warm-start fine-tuning",
              "init": "zero-shot (init policy kept)"}
"""How a refined design's policy came about (``policy_source``), in words."""


def refinement_how(entry: dict[str, Any]) -> str:
    """A refinement entry's policy path in words."""
    return POLICY_HOW.get(entry.get("policy_source") or ("refined" if entry.get("fine_tuned") else "group"), "")


def as_built(result: RunResult) -> dict[int, dict[str, Any]]:
    """Per variant index, its evaluation *as built* — rebuilt with its assigned motors (their masses and envelopes)
    in Refine or as a design-search finalist: ``velocity``, ``cot``, ``max_actuator_power``, ``feasible``,
    ``actuators``, ``policy_source``. Variants that were never rebuilt are absent. A finalist's record wins over a
    refinement entry (it is the one the choice compared); of several refinement entries the last feasible one."""
    out: dict[int, dict[str, Any]] = {}
    for r in result.refinement or []:
        i = r.get("variant")
        if not isinstance(i, int) or (i in out and out[i]["feasible"] and not r.get("feasible")):
            continue
        m = r.get("metrics") or {}
        out[i] = {"velocity": m.get("velocity"), "cot": m.get("cot"), "max_actuator_power": m.get("max_actuator_power"),
                  "feasible": bool(r.get("feasible")), "actuators": r.get("actuators"),
                  "policy_source": r.get("policy_source") or ("refined" if r.get("fine_tuned") else "group")}
    for f in result.finalists or []:
        out[f["variant"]] = {"velocity": f.get("velocity"), "cot": f.get("cot"),
                             "max_actuator_power": f.get("max_actuator_power"), "feasible": bool(f.get("feasible")),
                             "actuators": f.get("actuators"), "policy_source": f.get("policy_source")}
    return out


def replica_text(finalist: dict[str, Any]) -> str:
    """A finalist's replicas as ``min / median / max (feasible of n)`` of their CoT, "—" without replicas."""
    sp = finalist.get("replica_spread") or {}
    if not sp.get("n") or sp.get("cot_median") is None:
        return "—"
    return (f"{sp['cot_min']:.3f} / {sp['cot_median']:.3f} / {sp['cot_max']:.3f} "
            f"({sp['feasible']} of {sp['n']} feasible)")


VARIANTS_NOTE = ("Training-time columns: each variant evaluated after its group's training, with the motors it trained "
                 "with (the paper's pipeline: the catalogue's strongest everywhere; a design search: its chosen set). "
                 "*Assigned motors*: the set the variant was given afterwards. *As built*: the variant rebuilt with "
                 "those motors (their masses and envelopes) and evaluated again in Refine — the numbers the selection "
                 "compares, so a variant can win on its as-built CoT while its training-time CoT looks worse; "
                 "“—” where a variant was never rebuilt.")
"""What the variant table's two sets of columns mean (``report.md`` and ``report.html``)."""


def render_report(result: RunResult, media: tuple[str, ...] = ()) -> str:
    """Markdown report of a synthesis result; ``media`` names gait videos next to it (``gait.gif`` is embedded,
    an ``.mp4`` linked)."""
    spec = result.spec
    t = spec["task"]
    jt_abbrev = joint_types_text(result_joint_types(result), abbreviated=True)
    lines = ["# glamdring synthesis report", ""]
    lines += [f"**Status: {result.status.upper()}** — {result.summary}", "",
              "The same report as one self-contained page (figures and the gait video embedded): "
              "[report.html](report.html).", ""]
    lines += ["## Specification", "",
              f"- velocity band: [{t['v_min']}, {t['v_max']}] m/s; payload {t['payload_mass']:.2f} kg; "
              f"power budget {t['p_max']} W per actuator; objective **{result.objective}**",
              f"- catalogue `{spec['catalog']['name']}`, envelope margin {spec['catalog']['margin']:.0%}; "
              f"K = {spec['search']['K']} variants in groups of {spec['search']['group_size']}, seed {spec['search']['seed']}",
              f"- training preset `{spec['training']['preset']}` ({spec['training']['total_timesteps']:,} PPO steps per group); "
              f"backend `{result.backend}`; wall time {result.wall_seconds / 60:.1f} min",
              f"- initial policy: **{(result.init or {}).get('mode', 'scratch')}** — "
              f"{(result.init or {}).get('note', 'trained from scratch')}",
              ("- admissible link box: upper [{:.3f}, {:.3f}] m, lower [{:.3f}, {:.3f}] m".format(
                  *result.bounds["upper"], *result.bounds["lower"]) if result.bounds
               else "- admissible link box: empty"), ""]
    d, m, g = result.design, result.metrics, result.gait
    if d is not None and m is not None and g is not None:
        lines += ["## Design", "",
                  "| | value |", "|---|---|",
                  f"| upper leg (thigh) | {d.link_lengths['upper']:.3f} m |",
                  f"| lower leg (shank) | {d.link_lengths['lower']:.3f} m |",
                  *(f"| {joint_type_label(j, '-')} motor | {name} |" for j, name in d.actuators.items()),
                  f"| motor cost (12 units) | ${d.actuator_cost_usd:.0f} |",
                  f"| total mass | {m.total_mass:.2f} kg |", "",
                  "## Performance (after refinement, in simulation)", "",
                  "| metric | value |", "|---|---|",
                  f"| mean forward velocity | {m.velocity:.3f} m/s |",
                  f"| cost of transport, electrical (with copper loss; feasibility uses it) | {_f(m.cot)} |",
                  f"| cost of transport, mechanical (Σ max(τ·q̇, 0), the paper's) | {_f(m.cot_mechanical)} |",
                  f"| max per-actuator power | {m.max_actuator_power:.1f} W (budget {t['p_max']} W) |",
                  f"| total power | {m.total_power:.1f} W |",
                  f"| payload margin (quasi-static estimate) | {_f(m.payload_margin, '.1f')} kg |",
                  *_verification_rows(result, m),
                  f"| gait | nearest **{g.nearest}**, distance {g.distance:.3f} "
                  f"(relative phases {[round(p, 3) for p in g.relative_phases]}) |",
                  "", "CPG parameters (time-averaged): " + ", ".join(
                      f"{k} = {[round(x, 3) for x in v] if isinstance(v, list) else round(v, 3)}"
                      for k, v in d.cpg.items() if k != "phi"), ""]
    else:
        lines += ["## Why infeasible", ""] + [f"- {r}" for r in result.reasons] + [""]
    if result.screen is not None:
        sc, err = result.screen, result.screen.get("estimate_error") or {}
        lines += ["## Design search", "",
                  f"**Why this design:** {result.choice or 'no finalist stayed feasible'}.", "",
                  f"- screen: {sc['n']} bodies zero-shot with the init policy, {sc['meeting_spec']} meet the spec with "
                  f"some motor set ({sc['wall_seconds']:.0f} s); every feasible body × motor set in `front.json`",
                  f"- as-built check: {sc['rebuilt']} bodies rebuilt with their chosen motors; first-pass CoT estimate "
                  f"error median {_f(err.get('cot_median_abs_rel'), '.1%')}, max {_f(err.get('cot_max_abs_rel'), '.1%')}"
                  f" ({err.get('fell_as_built', 0)} fell as built)", "",
                  f"| finalist | l_u (m) | l_l (m) | motors ({jt_abbrev}) | policy | v̄ (m/s) | CoT | CoT mech | max P (W) "
                  "| payload margin (kg) | cost (USD) | feasible | replicas' CoT (min / median / max) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for f in result.finalists or []:
            a = f["actuators"]
            lines.append(f"| {f['variant']} | {f['link_lengths']['upper']:.3f} | {f['link_lengths']['lower']:.3f} | "
                         f"{motors_text(a)} | {f['policy_source']} | {f['velocity']:.3f} "
                         f"| {_f(f['cot'])} | {_f(f['cot_mechanical'])} | {f['max_actuator_power']:.1f} | "
                         f"{_f(f['payload_margin'], '.1f')} | {f['cost_usd']:.0f} | {'✔' if f['feasible'] else '✘'} | "
                         f"{replica_text(f)} |")
        lines += ["", "![Pareto front: CoT vs velocity and motor cost](pareto.png)", ""]
    if result.refinement:
        lines += ["## Refinement", ""]
        for r in result.refinement:
            verdict = "feasible" if r["feasible"] else "infeasible: " + "; ".join(x["message"] for x in r["reasons"])
            lines.append(f"- variant {r['variant']} (rank {r['rank'] + 1}) with motors {motors_text(r['actuators'])} "
                         f"({joint_types_text(r['actuators'])}), {refinement_how(r)}: v̄ = {r['metrics']['velocity']:.3f} m/s, "
                         f"CoT {_f(r['metrics'].get('cot'))}, max power {r['metrics']['max_actuator_power']:.1f} W "
                         f"→ {verdict}")
        lines.append("")
    if result.training:
        lines += ["## Training", "",
                  "Each group's diagnostics averaged over the last 20 % of PPO updates (training episodes, with "
                  "exploration noise), and the checkpoint kept by selection (feasible variants, upright variants, "
                  "objective; see docs/synthesis.md).", "",
                  "| group | steps | wall (s) | falls | episode (s) | v (m/s) | P per actuator (W) | selected at "
                  "| feasible / upright at selection |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for tg in result.training:
            score = tg.get("selected_score") or [None, None, None]
            sel = "last" if tg.get("selected_timesteps") is None else f"{tg['selected_timesteps']:,}"
            fs = "—" if score[0] is None else f"{score[0]} / {score[1]}"
            lines.append(f"| {tg['group']} | {tg['timesteps']:,} | {tg['wall_seconds']:.0f} | "
                         f"{_f(tg['fall_fraction_last20'], '.2f')} | {_f(tg['episode_seconds_last20'], '.1f')} | "
                         f"{_f(tg['velocity_last20'], '.2f')} | {_f(tg['power_last20'], '.1f')} | {sel} | {fs} |")
        lines += ["", "![training](training.png)", ""]
    built = as_built(result)
    lines += ["## Variants", "", VARIANTS_NOTE, "",
              f"| # | group | l_u (m) | l_l (m) | v̄ (m/s) | upright | max P (W) | CoT | assigned motors ({jt_abbrev}) "
              "| feasible | as built: v̄ (m/s) | as built: CoT | as built: max P (W) | as built: feasible | reasons |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for v in result.variants:
        mm = v["metrics"]
        b = built.get(v["index"])
        motors = motors_text(v["actuators"])
        if b is not None and b.get("actuators") and motors_text(b["actuators"]) != motors:
            motors += f" (built: {motors_text(b['actuators'])})"
        cols = (["—"] * 4 if b is None else
                [_f(b["velocity"]), _f(b["cot"]), _f(b["max_actuator_power"], ".1f"), "✔" if b["feasible"] else "✘"])
        lines.append(f"| {v['index']} | {v['group']} | {v['link_lengths']['upper']:.3f} | {v['link_lengths']['lower']:.3f} | "
                     f"{mm['velocity']:.3f} | {'yes' if mm['upright'] else 'no'} | {mm['max_actuator_power']:.1f} | {_f(mm['cot'])} | "
                     f"{motors} | {'✔' if v['feasible'] else '✘'} | {' | '.join(cols)} | {'; '.join(v['reasons'])} |")
    lines += ["", "## Plots", "", "![variants](variants.png)", "", "![envelopes](envelopes.png)", ""]
    if result.feasible:
        lines += ["![gait](gait.png)", ""]
    if result.robustness:
        lines += ["![randomised episodes](robustness.png)", ""]
    if media:
        lines += ["## Gait video", ""]
        lines += [f"![gait video]({m})" if m.endswith(".gif") else f"[{m}]({m}) — the design walking "
                  "(`glamdring render`)" for m in media] + [""]
    if result.provenance:
        pv = result.provenance
        versions = ", ".join(f"{k} {v}" for k, v in (pv.get("versions") or {}).items() if v)
        lines += ["## Provenance", "", f"- command: `{pv.get('command')}`", f"- revision: {pv.get('revision') or '—'}",
                  f"- versions: {versions}",
                  f"- Python {pv.get('python')} on {pv.get('platform')}, {pv.get('cpu_count')} CPUs", ""]
    return "\n".join(lines)


def _verification_rows(result: RunResult, m: Any) -> list[str]:
    """Report rows of the chosen design's verification (docs/robustness.md): simulated payload margin, randomised
    success rate and spread, and the hottest motor's RMS torque against its rating."""
    rows = []
    if m.payload_margin_sim is not None:
        search = result.payload_margin_search or {}
        fails = ", ".join(search.get("failed_checks") or []) or "—"
        rows.append(f"| payload margin (simulated) | {m.payload_margin_sim:.2f} kg "
                    f"({'still meets the spec at the search bound' if search.get('censored') else 'then: ' + fails}) |")
    rob = result.robustness
    if rob:
        rows.append(f"| randomised episodes (friction, masses, motors, gains, latency, noise, pushes) | "
                    f"success {rob['success_rate']:.2f} of {rob['episodes']}, v̄ p10 {rob['velocity_p10']:.3f} m/s, "
                    f"peak power p90 {rob['power_p90']:.1f} W, {rob['falls']} falls |")
    gate = result.robustness_gate
    if gate:
        tried = ", ".join(f"variant {c['variant']} {c['success_rate']:.2f}" for c in gate["checked"])
        rows.append(f"| robust feasibility (task.robustness) | required {gate['required']:.2f} of {gate['episodes']} "
                    f"episodes; checked: {tried or '—'} |")
    engines = result.engines or {}
    for e in engines.get("required", []):
        r = engines.get(e)
        if e == result.backend or not isinstance(r, dict):
            continue
        cot = "n/a" if r.get("cot") is None else f"{r['cot']:.3f}"
        why = "" if r["feasible"] else " — " + "; ".join(r.get("reasons") or [])
        rows.append(f"| the same policy in {e} (task.engines) | v̄ {r['velocity']:.3f} m/s "
                    f"({r['velocity_gap']:.0%} from {result.backend}), CoT {cot}, "
                    f"{'feasible' if r['feasible'] else 'infeasible'}{why}; "
                    f"{'holds in every engine' if engines.get('agree') else 'no finalist holds in every engine'} |")
    heat = result.thermal or []
    if heat:
        w = max(heat, key=lambda r: r["tau_rms"] / r["rated_torque"])
        rows.append(f"| hottest motor (continuous duty) | {w['actuator']} on {w['joint']}: RMS torque {w['tau_rms']:.1f} "
                    f"of {w['rated_torque']:.1f} N·m rated, steady winding {w['steady_winding']:.0f} °C |")
    return rows
