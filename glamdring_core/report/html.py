"""``report.html``: the bundle's report as ONE self-contained page — figures as base64 ``data:`` URIs, the gait video
(``gait.mp4``/``gait.gif`` when ``glamdring render`` wrote one) embedded too, inline CSS, no script, no external
fetch — so it opens offline from a mail attachment or a copied folder.

Rendered from ``result.json`` and the bundle's own files by :func:`render_html` (an f-string template; every value
from the bundle goes through :func:`html.escape`). A video above :data:`MAX_EMBED_BYTES` is linked relatively
instead, with a note.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from glamdring_core.base.atomic_io import write_text
from glamdring_core.base.layout import joint_type_label
from glamdring_core.bundle.record import RunResult
from glamdring_core.report.markdown import (
    VARIANTS_NOTE,
    as_built,
    joint_types_text,
    motors_text,
    refinement_how,
    replica_text,
    result_joint_types,
)
from glamdring_core.report.markdown import fmt as _f

REPORT_HTML = "report.html"
MAX_EMBED_BYTES = 20 * 1024 * 1024
"""A video larger than this (20 MiB) is linked (``gait.mp4`` next to the page) rather than embedded."""
MAX_IMAGE_BYTES = 32 * 1024 * 1024
"""A figure larger than this is left out (a bundle's PNGs are ≈ 0.1–0.5 MB)."""
VIDEOS = (("gait.mp4", "video/mp4"), ("gait.webm", "video/webm"))

CSS = """
body{font:15px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;color:#1d232a;margin:0;background:#f4f5f7}
main{max-width:1180px;margin:0 auto;padding:24px 28px 60px;background:#fff}
h1{font-size:26px;margin:0 0 4px}h2{font-size:20px;margin:34px 0 10px;border-bottom:1px solid #dde1e6;padding-bottom:4px}
.verdict{padding:14px 18px;border-radius:6px;margin:14px 0;font-size:16px}
.verdict b{font-size:20px;letter-spacing:.04em;margin-right:8px}
.ok{background:#e6f4ea;border-left:6px solid #1e8e3e}.bad{background:#fce8e6;border-left:6px solid #c5221f}
table{border-collapse:collapse;margin:8px 0 12px;font-size:13.5px}
th,td{border:1px solid #d5d9de;padding:4px 8px;text-align:left;vertical-align:top}
th{background:#f1f3f5}td.n{text-align:right;font-variant-numeric:tabular-nums}
tr.sel td{background:#fff7d6}th.built,td.built{background:#eef4fb}tr.sel td.built{background:#f3efcf}
.wide{overflow-x:auto}figure{margin:12px 0}figure img,video{max-width:100%;border:1px solid #e0e3e7}
figcaption{font-size:13px;color:#555}.note{color:#555;font-size:13.5px}.kv td:first-child{color:#444}
code{background:#f1f3f5;padding:1px 4px;border-radius:3px}nav a{margin-right:12px}
"""


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _data_uri(path: Path, mime: str, limit: int) -> str | None:
    """``data:`` URI of a plain file no larger than ``limit`` bytes (None otherwise)."""
    if not path.is_file() or path.is_symlink() or path.stat().st_size > limit:
        return None
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _table(header: Sequence[str], rows: Iterable[Sequence[Any]], classes: Sequence[str] = (),
           row_classes: Sequence[str] = ()) -> str:
    """An HTML table; cells are escaped; ``classes`` per column (``n`` right-aligns numbers)."""
    cls = list(classes) + [""] * (len(header) - len(classes))

    def cell(tag: str, x: Any, c: str) -> str:
        return f"<{tag}{f' class={chr(34)}{c}{chr(34)}' if c else ''}>{_e(x)}</{tag}>"

    head = "".join(cell("th", h, " ".join(t for t in c.split() if t != "n")) for h, c in zip(header, cls, strict=True))
    body = []
    for i, r in enumerate(rows):
        rc = row_classes[i] if i < len(row_classes) else ""
        body.append(f"<tr{f' class={chr(34)}{rc}{chr(34)}' if rc else ''}>"
                    + "".join(cell("td", x, c) for x, c in zip(r, cls, strict=True)) + "</tr>")
    return f'<div class="wide"><table><thead><tr>{head}</tr></thead><tbody>{"".join(body)}</tbody></table></div>'


def _kv(rows: Iterable[tuple[str, Any]]) -> str:
    return '<table class="kv"><tbody>' + "".join(f"<tr><td>{_e(k)}</td><td>{_e(v)}</td></tr>" for k, v in rows) + \
        "</tbody></table>"


def _figure(directory: Path, name: str, caption: str) -> str:
    uri = _data_uri(directory / name, "image/png", MAX_IMAGE_BYTES)
    if uri is None:
        return f'<p class="note">{_e(name)} is not in this bundle.</p>'
    return f'<figure><img src="{uri}" alt="{_e(name)}"><figcaption>{_e(caption)}</figcaption></figure>'


def video_html(directory: Path, limit: int = MAX_EMBED_BYTES) -> str:
    """The gait video: ``gait.mp4`` embedded as a ``data:`` URI (linked relatively above ``limit`` bytes),
    else ``gait.gif`` as an image, else a note saying how to make one."""
    for name, mime in VIDEOS:
        p = directory / name
        if not p.is_file() or p.is_symlink():
            continue
        uri = _data_uri(p, mime, limit)
        if uri is None:
            mb = p.stat().st_size / 2**20
            return (f'<video controls preload="metadata" src="{_e(name)}"></video><p class="note">{_e(name)} '
                    f"({mb:.0f} MB) is larger than {limit / 2**20:.0f} MB, so it is linked, not embedded: keep it next "
                    "to this page.</p>")
        return (f'<video controls preload="metadata" src="{uri}"></video>'
                f'<p class="note">{_e(name)}: the design walking under its policy (<code>glamdring render</code>).</p>')
    gif = _data_uri(directory / "gait.gif", "image/gif", limit)
    if gif is not None:
        return f'<figure><img src="{gif}" alt="gait.gif"><figcaption>the design walking (gait.gif)</figcaption></figure>'
    return ('<p class="note">No gait video in this bundle: <code>glamdring render DIR</code> writes '
            "<code>DIR/gait.mp4</code> and rewrites this page with it embedded.</p>")


def _verdict(result: RunResult) -> str:
    ok = result.feasible
    why = [f"<p>{_e(result.choice)}.</p>"] if result.choice else []
    if not ok:
        why.append("<ul>" + "".join(f"<li>{_e(r)}</li>" for r in result.reasons) + "</ul>")
    return (f'<div class="verdict {"ok" if ok else "bad"}"><b>{"FEASIBLE" if ok else "INFEASIBLE"}</b>'
            f'{_e(result.summary)}{"".join(why)}</div>')


def _spec(result: RunResult) -> str:
    spec, t = result.spec, result.spec["task"]
    b = result.bounds
    init = result.init or {}
    return _kv([
        ("velocity band", f"[{t['v_min']}, {t['v_max']}] m/s"), ("payload", f"{t['payload_mass']:.2f} kg"),
        ("power budget", f"{t['p_max']} W per actuator"), ("objective", result.objective),
        ("catalogue", f"{spec['catalog']['name']}, envelope margin {spec['catalog']['margin']:.0%}"),
        ("search", f"K = {spec['search']['K']} variants in groups of {spec['search']['group_size']}, "
                   f"seed {spec['search']['seed']}, screen {spec['search'].get('screen', 0)}"),
        ("training", f"preset {spec['training']['preset']}, {spec['training']['total_timesteps']:,} PPO steps per group"),
        ("initial policy", f"{init.get('mode', 'scratch')}: {init.get('note', 'trained from scratch')}"),
        ("admissible link box", "empty" if not b else
         "upper [{:.3f}, {:.3f}] m, lower [{:.3f}, {:.3f}] m".format(*b["upper"], *b["lower"])),
        ("backend, wall time", f"{result.backend}, {result.wall_seconds / 60:.1f} min"),
    ])


def _design(result: RunResult) -> str:
    d, m, g, t = result.design, result.metrics, result.gait, result.spec["task"]
    if d is None or m is None or g is None:
        return ""
    design = _kv([("upper leg (thigh)", f"{d.link_lengths['upper']:.3f} m"),
                  ("lower leg (shank)", f"{d.link_lengths['lower']:.3f} m"),
                  *((f"{joint_type_label(j, '-')} motor", name) for j, name in d.actuators.items()),
                  ("motor cost (12 units)", f"${d.actuator_cost_usd:.0f}"),
                  ("total mass", f"{m.total_mass:.2f} kg"), ("variant", d.variant),
                  ("policy", refinement_how({"policy_source": d.policy_source}) or d.policy_source or "—")])
    metrics = _kv([("mean forward velocity", f"{m.velocity:.3f} m/s"),
                   ("cost of transport, electrical (feasibility uses it)", _f(m.cot)),
                   ("cost of transport, mechanical (the paper's)", _f(m.cot_mechanical)),
                   ("max per-actuator power", f"{m.max_actuator_power:.1f} W (budget {t['p_max']} W)"),
                   ("total power", f"{m.total_power:.1f} W"), ("payload margin", f"{_f(m.payload_margin, '.1f')} kg"),
                   ("gait", f"nearest {g.nearest}, distance {g.distance:.3f} (relative phases "
                            f"{[round(p, 3) for p in g.relative_phases]})")])
    cpg = ", ".join(f"{k} = {[round(x, 3) for x in v] if isinstance(v, list) else round(v, 3)}"
                    for k, v in d.cpg.items() if k != "phi")
    return ('<h2 id="design">Design and its motors</h2>' + design +
            '<h2 id="metrics">Performance (after refinement, in simulation, as built)</h2>' + metrics +
            f'<p class="note">CPG parameters (time-averaged): {_e(cpg)}</p>')


def _search(result: RunResult, directory: Path) -> str:
    if result.screen is None:
        return ""
    sc, err = result.screen, result.screen.get("estimate_error") or {}
    chosen = None if result.design is None else result.design.variant
    abbrev = joint_types_text(result_joint_types(result), abbreviated=True)
    rows, rc = [], []
    for f in result.finalists or []:
        rows.append([f["variant"], f"{f['link_lengths']['upper']:.3f}", f"{f['link_lengths']['lower']:.3f}",
                     motors_text(f["actuators"]), f["policy_source"], _f(f["velocity"]), _f(f["cot"]),
                     _f(f["cot_mechanical"]), _f(f["max_actuator_power"], ".1f"), _f(f["payload_margin"], ".1f"),
                     f"{f['cost_usd']:.0f}", "✔" if f["feasible"] else "✘", replica_text(f)])
        rc.append("sel" if f["variant"] == chosen else "")
    return ('<h2 id="search">Design search</h2>'
            f"<p><b>Why this design:</b> {_e(result.choice or 'no finalist stayed feasible')}.</p>"
            f"<p>Screen: {sc['n']} bodies zero-shot with the init policy, {sc['meeting_spec']} meet the spec with some "
            f"motor set ({sc['wall_seconds']:.0f} s). As-built check: {sc['rebuilt']} bodies rebuilt with their chosen "
            f"motors; first-pass CoT estimate error median {_e(_f(err.get('cot_median_abs_rel'), '.1%'))}, max "
            f"{_e(_f(err.get('cot_max_abs_rel'), '.1%'))} ({err.get('fell_as_built', 0)} fell as built).</p>"
            "<p>Finalists, as built:</p>"
            + _table(["finalist", "l_u (m)", "l_l (m)", f"motors ({abbrev})", "policy", "v̄ (m/s)", "CoT", "CoT mech",
                      "max P (W)", "payload margin (kg)", "cost (USD)", "feasible",
                      "replicas' CoT (min / median / max)"], rows,
                     ["n", "n", "n", "", "", "n", "n", "n", "n", "n", "n", "", ""], rc)
            + _figure(directory, "pareto.png", "pareto.png — CoT against velocity and motor cost: every screened body "
                      "× motor set meeting the spec (front.json), the Pareto front ringed, finalists as built, the "
                      "chosen design starred."))


def _refinement(result: RunResult) -> str:
    if not result.refinement:
        return ""
    items = []
    for r in result.refinement:
        verdict = "feasible" if r["feasible"] else "infeasible: " + "; ".join(x["message"] for x in r["reasons"])
        m = r["metrics"]
        items.append(f"<li>variant {r['variant']} (rank {r['rank'] + 1}) with motors {_e(motors_text(r['actuators']))}"
                     f" ({_e(joint_types_text(r['actuators']))}), {_e(refinement_how(r))}: v̄ = {m['velocity']:.3f} m/s, "
                     f"CoT {_e(_f(m.get('cot')))}, max power {m['max_actuator_power']:.1f} W → {_e(verdict)}</li>")
    return '<h2 id="refinement">Refinement</h2><ul>' + "".join(items) + "</ul>"


def _variants(result: RunResult) -> str:
    built = as_built(result)
    chosen = None if result.design is None else result.design.variant
    abbrev = joint_types_text(result_joint_types(result), abbreviated=True)
    rows, rc = [], []
    for v in result.variants:
        mm, b = v["metrics"], built.get(v["index"])
        motors = motors_text(v["actuators"])
        if b is not None and b.get("actuators") and motors_text(b["actuators"]) != motors:
            motors += f" (built: {motors_text(b['actuators'])})"
        cols = (["—"] * 4 if b is None else
                [_f(b["velocity"]), _f(b["cot"]), _f(b["max_actuator_power"], ".1f"), "✔" if b["feasible"] else "✘"])
        rows.append([v["index"], v["group"], f"{v['link_lengths']['upper']:.3f}", f"{v['link_lengths']['lower']:.3f}",
                     f"{mm['velocity']:.3f}", "yes" if mm["upright"] else "no", f"{mm['max_actuator_power']:.1f}",
                     _f(mm["cot"]), motors, "✔" if v["feasible"] else "✘", *cols, "; ".join(v["reasons"])])
        rc.append("sel" if v["index"] == chosen else "")
    header = ["#", "group", "l_u (m)", "l_l (m)", "v̄ (m/s)", "upright", "max P (W)", "CoT", f"assigned motors ({abbrev})",
              "feasible", "as built: v̄ (m/s)", "as built: CoT", "as built: max P (W)", "as built: feasible", "reasons"]
    classes = ["n", "n", "n", "n", "n", "", "n", "n", "", "", "n built", "n built", "n built", "built", ""]
    note = VARIANTS_NOTE.replace("*", "")
    return (f'<h2 id="variants">Variants</h2><p class="note">{_e(note)} The selected design\'s row is highlighted.</p>'
            + _table(header, rows, classes, rc))


def _training(result: RunResult, directory: Path) -> str:
    if not result.training and not (directory / "training.png").is_file():
        return ""
    rows = []
    for tg in result.training:
        score = tg.get("selected_score") or [None, None, None]
        rows.append([tg["group"], f"{tg['timesteps']:,}", f"{tg['wall_seconds']:.0f}",
                     _f(tg["fall_fraction_last20"], ".2f"), _f(tg["episode_seconds_last20"], ".1f"),
                     _f(tg["velocity_last20"], ".2f"), _f(tg["power_last20"], ".1f"),
                     "last" if tg.get("selected_timesteps") is None else f"{tg['selected_timesteps']:,}",
                     "—" if score[0] is None else f"{score[0]} / {score[1]}"])
    return ('<h2 id="training">Learning curves</h2><p class="note">Each group\'s diagnostics averaged over the last '
            "20 % of PPO updates (training episodes, with exploration noise; “—” where no training episode finished), "
            "and the checkpoint kept by selection.</p>"
            + _table(["group", "steps", "wall (s)", "falls", "episode (s)", "v (m/s)", "P per actuator (W)",
                      "selected at", "feasible / upright at selection"], rows, ["n"] * 7)
            + _figure(directory, "training.png", "training.png — every group's learning curves (dashed: the selected "
                      "checkpoint)."))


def _provenance(result: RunResult) -> str:
    pv = result.provenance
    if not pv:
        return ""
    versions = ", ".join(f"{k} {v}" for k, v in (pv.get("versions") or {}).items() if v)
    return ('<h2 id="provenance">Provenance</h2>' + _kv([
        ("command", pv.get("command")), ("revision", pv.get("revision") or "—"), ("versions", versions),
        ("machine", f"Python {pv.get('python')} on {pv.get('platform')}, {pv.get('cpu_count')} CPUs"),
        ("wall time", f"{result.wall_seconds:.0f} s")]))


def render_html(result: RunResult, directory: str | Path, video_limit: int = MAX_EMBED_BYTES) -> str:
    """The self-contained ``report.html`` of the bundle in ``directory`` (its figures and video embedded)."""
    d = Path(directory)
    feasible = result.design is not None
    sections = [
        _verdict(result),
        _design(result),
        '<h2 id="video">The gait</h2>' + video_html(d, video_limit)
        + (_figure(d, "gait.png", "gait.png — each leg's phase cos θ_i(t) and the measured foot contacts.")
           if feasible else '<p class="note">No design was selected, so there is no gait.</p>'),
        (_figure(d, "robustness.png", "robustness.png — the design's randomised episodes (docs/robustness.md): "
                 "velocity against peak actuator power inside the band and the budget, and the outcome by the pushes "
                 "each episode received.") if result.robustness else ""),
        _search(result, d),
        _variants(result),
        _figure(d, "variants.png", "variants.png — mean velocity per variant against the band, max per-actuator power "
                "against P_max (training-time evaluations)."),
        '<h2 id="envelopes">Operating points and motor envelopes</h2>'
        + _figure(d, "envelopes.png", "envelopes.png — per joint type, each variant's operating points (|q̇|, max|τ|) "
                  "over the torque–speed envelope of its own assigned motor (same colour), solid; dashed: shrunk by "
                  "the margin."),
        _refinement(result),
        _training(result, d),
        '<h2 id="spec">Specification</h2>' + _spec(result),
        _provenance(result),
    ]
    nav = " ".join(f'<a href="#{k}">{v}</a>' for k, v in (
        ("design", "design"), ("video", "gait"), ("search", "design search"), ("variants", "variants"),
        ("envelopes", "envelopes"), ("training", "training"), ("spec", "spec"), ("provenance", "provenance"))
        if k not in ("design", "search") or (k == "design" and feasible) or (k == "search" and result.screen))
    title = f"glamdring report — {'FEASIBLE' if feasible else 'INFEASIBLE'}"
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1"><title>{_e(title)}</title>'
            f"<style>{CSS}</style></head><body><main><h1>glamdring synthesis report</h1><nav>{nav}</nav>"
            + "".join(sections) +
            '<p class="note" style="margin-top:40px">Written by glamdring from result.json and the bundle\'s '
            "figures (<code>glamdring report DIR</code> rewrites it); self-contained, readable offline.</p>"
            "</main></body></html>\n")


def write_html(result: RunResult, directory: str | Path) -> Path:
    """Write ``report.html`` into the bundle ``directory`` (atomically; never through a link) and return its path."""

    path = Path(directory) / REPORT_HTML
    write_text(path, render_html(result, directory))
    return path
