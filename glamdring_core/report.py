"""``report.md``: a synthesis result a person can read top to bottom (rendered from ``result.json`` alone, so
``glamdring report DIR`` can regenerate it)."""

from __future__ import annotations

from typing import Any

from glamdring_core.result_record import RunResult


def _f(x: Any, fmt: str = ".3f") -> str:
    return "—" if x is None else format(x, fmt)


def render_report(result: RunResult, media: tuple[str, ...] = ()) -> str:
    """Markdown report of a synthesis result; ``media`` names gait videos next to it (``gait.gif`` is embedded,
    an ``.mp4`` linked)."""
    spec = result.spec
    t = spec["task"]
    lines = ["# glamdring synthesis report", ""]
    lines += [f"**Status: {result.status.upper()}** — {result.summary}", ""]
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
                  f"| hip-roll motor | {d.actuators['hip_roll']} |",
                  f"| hip-pitch motor | {d.actuators['hip_pitch']} |",
                  f"| knee motor | {d.actuators['knee']} |",
                  f"| motor cost (12 units) | ${d.actuator_cost_usd:.0f} |",
                  f"| total mass | {m.total_mass:.2f} kg |", "",
                  "## Performance (after refinement, in simulation)", "",
                  "| metric | value |", "|---|---|",
                  f"| mean forward velocity | {m.velocity:.3f} m/s |",
                  f"| cost of transport, electrical (with copper loss; feasibility uses it) | {_f(m.cot)} |",
                  f"| cost of transport, mechanical (Σ max(τ·q̇, 0), the paper's) | {_f(m.cot_mechanical)} |",
                  f"| max per-actuator power | {m.max_actuator_power:.1f} W (budget {t['p_max']} W) |",
                  f"| total power | {m.total_power:.1f} W |",
                  f"| payload margin | {_f(m.payload_margin, '.1f')} kg |",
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
                  "| finalist | l_u (m) | l_l (m) | motors (hr / hp / k) | policy | v̄ (m/s) | CoT | CoT mech | max P (W) "
                  "| payload margin (kg) | cost (USD) | feasible |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for f in result.finalists or []:
            a = f["actuators"]
            lines.append(f"| {f['variant']} | {f['link_lengths']['upper']:.3f} | {f['link_lengths']['lower']:.3f} | "
                         f"{a['hip_roll']} / {a['hip_pitch']} / {a['knee']} | {f['policy_source']} | {f['velocity']:.3f} "
                         f"| {_f(f['cot'])} | {_f(f['cot_mechanical'])} | {f['max_actuator_power']:.1f} | "
                         f"{_f(f['payload_margin'], '.1f')} | {f['cost_usd']:.0f} | {'✔' if f['feasible'] else '✘'} |")
        lines += ["", "![Pareto front: CoT vs velocity and motor cost](pareto.png)", ""]
    if result.refinement:
        lines += ["## Refinement", ""]
        for r in result.refinement:
            verdict = "feasible" if r["feasible"] else "infeasible: " + "; ".join(x["message"] for x in r["reasons"])
            how = {"group": "zero-shot (group policy kept)", "refined": "after warm-start fine-tuning",
                   "init": "zero-shot (init policy kept)"}.get(
                r.get("policy_source") or ("refined" if r.get("fine_tuned") else "group"), "")
            lines.append(f"- variant {r['variant']} (rank {r['rank'] + 1}) with {r['actuators']}, {how}: v̄ = "
                         f"{r['metrics']['velocity']:.3f} m/s, max power {r['metrics']['max_actuator_power']:.1f} W → {verdict}")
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
    lines += ["## Variants", "",
              "| # | group | l_u (m) | l_l (m) | v̄ (m/s) | upright | max P (W) | CoT | motors (hr / hp / k) | feasible | reasons |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for v in result.variants:
        mm = v["metrics"]
        a = v["actuators"]
        lines.append(f"| {v['index']} | {v['group']} | {v['link_lengths']['upper']:.3f} | {v['link_lengths']['lower']:.3f} | "
                     f"{mm['velocity']:.3f} | {'yes' if mm['upright'] else 'no'} | {mm['max_actuator_power']:.1f} | {_f(mm['cot'])} | "
                     f"{a['hip_roll'] or '—'} / {a['hip_pitch'] or '—'} / {a['knee'] or '—'} | {'✔' if v['feasible'] else '✘'} | "
                     f"{'; '.join(v['reasons'])} |")
    lines += ["", "## Plots", "", "![variants](variants.png)", "", "![envelopes](envelopes.png)", ""]
    if result.feasible:
        lines += ["![gait](gait.png)", ""]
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
