"""Reproductions of the paper's experiments (§ Experiments): ``ablation``, ``payload`` and ``gaits``.

Each experiment writes into its output directory ``DIR``: ``table.md`` (the Markdown tables, with the paper's
numbers side by side), ``<name>.csv`` (one row per measured design), ``<name>.json`` (every number, the options and
the paper's numbers) and ``<name>.png``. Every training is a sub-run in its own directory, so a rerun with the same
``DIR`` reuses every finished sub-run and only does what is missing:

* ``ablation``  — ``DIR/<spec>/s<seed>/glamdring`` (a whole synthesis, :func:`synthesize`),
  ``DIR/<spec>/s<seed>/go2_own_motor`` and ``.../go2_glamdring_motor`` (one fixed-geometry CPG training each);
* ``payload``   — ``DIR/train<P>pct/s<seed>`` (a synthesis' training stages at payload P % of nominal mass) and
  ``.../zeroshot/eval_<Q>pct.json`` (the zero-shot evaluation of every variant at Q %);
* ``gaits``     — reads every synthesis, baseline and payload sub-run under ``DIR`` (and ``--include`` folders);
  runs the three ablation syntheses × seeds into ``DIR`` only when it finds none.

Definitions (also in ``docs/experiments.md``): mean ± std over seeds use the population std (``ddof = 0``);
a design "passes velocity+power" when it stays upright, its mean velocity lies in [v_min, v_max] and every actuator's
time-averaged power is ≤ P_max; it is "actuator-feasible" when in addition some catalogue motor per joint type covers
its logged operating points with the spec's margin (:func:`check_variant`), or, for the fixed-motor baselines, when the
fixed motors do (:func:`check_with_actuators`).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from glamdring_core import plugins
from glamdring_core.actuators import load_catalog
from glamdring_core.errors import FieldError, GlamdringError
from glamdring_core.evaluation import VariantMetrics, evaluate_variants
from glamdring_core.feasibility import check_variant, check_with_actuators
from glamdring_core.kinematics import JOINT_TYPES
from glamdring_core.morphology import Morphology
from glamdring_core.reward import RewardConfig
from glamdring_core.spec import Spec, bundled_spec, load_spec, spec_from_dict, spec_to_toml_dict
from glamdring_core.synthesis import (
    Context,
    Outcome,
    Variant,
    _check_run_dir,
    _train_and_evaluate,
    fingerprint,
    group_dir,
    group_job,
    read_json,
    robot_for,
    stage_bounds,
    stage_variants,
    synthesize,
    tuned_variant,
    write_json,
)
from glamdring_core.training import GroupJob

# ------------------------------------------------------------------------------------------------------------------
# constants (each one the paper states, or a documented choice)
# ------------------------------------------------------------------------------------------------------------------

ABLATION_SPECS: tuple[str, ...] = ("default", "payload50", "power40w")
"""The bundled specs of the paper's Table "Ablation": default, +50 % payload (9.83 kg), 40 W per actuator."""
SPEC_LABELS = {"default": "default", "payload50": "+50% payload", "power40w": "40 W"}
METHODS: tuple[str, ...] = ("glamdring", "go2_own_motor", "go2_glamdring_motor")
METHOD_LABELS = {"glamdring": "GLAMDRING (co-design)", "go2_own_motor": "Go2 + own motor",
                 "go2_glamdring_motor": "Go2 + GLAMDRING's motor"}
GO2_LINK_LENGTH = 0.219
"""Thigh = calf length (m) of the fixed-geometry baselines: the paper's scaling of Go2's 0.213 m to our trunk."""
GO2_MOTOR = "GO-M8010-6"
"""Go2's own motor, put on every joint of baseline (b)."""
BASELINE_SEED_OFFSET = 900
"""Training seed of a baseline = spec seed · 1000 + 900 (groups use + 0…K/g_s − 1, Refine + 500 + c): disjoint
from the synthesis' own seeds, and the same for (b) and (c) so the two baselines differ only in their motors."""
TRAIN_PAYLOAD_FRACTIONS: tuple[float, ...] = (0.0, 0.25, 0.5)
"""Training payloads of the payload test, as fractions of ``body.nominal_mass`` (paper: 0, 4.92, 9.83 kg)."""
EVAL_PAYLOAD_FRACTIONS: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0, 1.15)
"""Zero-shot evaluation payloads (paper: 0, 4.92, 9.83, 14.75, 19.67, 22.62 kg)."""
PAYLOAD_SPEC = "default"
"""The spec whose band and power budget the payload test checks (the paper's v_min = 0.3 m/s default)."""
FAIL_MARKS = {"too_slow": "†", "too_fast": "†", "power": "‡", "envelope": "§", "fell": "*"}
"""CoT cell marks: † velocity band and ‡ power are the paper's; § (a motor envelope does not cover the logged
operating points) and * (fell during the evaluation) are ours — the paper's table has no such cells."""
VELOCITY_POWER_CHECKS = frozenset({"fell", "too_slow", "too_fast", "power"})
"""Checks behind "passes velocity+power": upright, velocity band, per-actuator power."""
RANDOM_BASELINE_SAMPLES = 100_000
"""Monte-Carlo samples of the random-phase baseline distance (its standard error is ≈ 3·10⁻⁴ cycles)."""

# The paper's numbers, for the side-by-side columns (Table "Ablation", five seeds each):
# spec → method → (v mean, v std, CoT mean, CoT std, CoT mark); None where the paper prints NA.
PAPER_ABLATION: dict[str, dict[str, tuple[float, float, float | None, float | None, str]]] = {
    "default": {"glamdring": (0.729, 0.044, 0.398, 0.016, ""), "go2_own_motor": (1.751, 0.207, None, None, "‡"),
                "go2_glamdring_motor": (0.290, 0.041, 1.344, 0.032, "")},
    "payload50": {"glamdring": (0.858, 0.027, 0.238, 0.009, ""), "go2_own_motor": (0.693, 0.027, 0.269, 0.036, ""),
                  "go2_glamdring_motor": (0.676, 0.049, 0.289, 0.025, "")},
    "power40w": {"glamdring": (4.32, 2.74, 0.172, 0.079, ""), "go2_own_motor": (0.028, 0.009, None, None, "†"),
                 "go2_glamdring_motor": (0.050, 0.024, None, None, "†")},
}
PAPER_PAYLOAD_115 = (3, 32)
"""The paper's count: 3/32 zero-payload-trained variants stay actuator-feasible at 115 % payload."""
# Table "Best match converged phase patterns": (gait, B|W, l_u, l_l, v̄, distance, φ_0j in rad).
PAPER_GAITS: tuple[tuple[str, str, float, float, float, float, tuple[float, ...]], ...] = (
    ("walk", "B", 0.468, 0.434, 1.116, 0.0504, (0, -3.10, -1.51, 1.88)),
    ("walk", "W", 0.524, 0.537, 0.315, 0.1470, (0, -2.53, -1.51, 0.88)),
    ("trot", "B", 0.373, 0.303, 0.555, 0.0040, (0, -3.14, -3.14, 0.03)),
    ("trot", "W", 0.417, 0.451, 0.686, 0.1789, (0, -2.80, -2.69, 0.97)),
    ("pace", "B", 0.538, 0.448, 0.823, 0.0145, (0, -3.14, 0.09, 3.13)),
    ("pace", "W", 0.531, 0.529, 0.613, 0.1095, (0, -2.73, -0.53, 3.01)),
    ("bound", "B", 0.538, 0.448, 1.186, 0.0026, (0, 0.01, -3.14, 3.13)),
    ("bound", "W", 0.427, 0.506, 0.724, 0.1251, (0, -0.57, -3.14, 2.61)),
)
PAPER_RANDOM_BASELINE = 0.25
"""The paper's quoted random-phase baseline distance (cycles)."""


# ------------------------------------------------------------------------------------------------------------------
# options and results
# ------------------------------------------------------------------------------------------------------------------


@attrs.frozen
class ExperimentOptions:
    """What every experiment takes: the output directory, the budget preset, the number of seeds (0…N−1) and the
    run options of its syntheses."""

    out: Path = attrs.field(converter=Path)
    preset: str = "quick"
    seeds: int = 3
    backend: str = "mujoco"
    executor: str = "local"
    workers: int | None = None
    progress: bool = False
    log: Callable[[str], None] | None = attrs.field(default=None, eq=False, repr=False)

    @property
    def seed_list(self) -> list[int]:
        return list(range(self.seeds))

    def say(self, msg: str) -> None:
        if self.log is not None:
            self.log(msg)


@attrs.frozen
class ExperimentResult:
    """What an experiment wrote: its name, directory, the written files by kind, a one-line summary, the data."""

    name: str
    out: Path
    files: dict[str, Path]
    summary: str
    data: dict[str, Any] = attrs.field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {"experiment": self.name, "out": str(self.out), "files": {k: str(v) for k, v in self.files.items()},
                "summary": self.summary}


def spec_key(name: str) -> str:
    """The sub-run directory name and table label of a spec: a bundled name as is, a file by its stem."""
    return Path(name).stem if name.endswith(".toml") else name


def experiment_spec(name: str, preset: str, seed: int, payload_fraction: float | None = None) -> Spec:
    """A bundled spec (or a spec file ``*.toml``) with the experiment's preset and seed (and, for the payload
    test, a payload fraction of ``body.nominal_mass``)."""
    path = Path(name) if name.endswith(".toml") else bundled_spec(name)
    if not path.exists():
        raise FieldError("<experiment>", "spec", name, "one of " + ", ".join(ABLATION_SPECS) + " or a spec .toml file",
                         "no such spec")
    data = spec_to_toml_dict(load_spec(path))
    data["training"]["preset"] = preset
    data["search"]["seed"] = int(seed)
    if payload_fraction is not None:
        data["task"].pop("payload", None)
        data["task"]["payload_fraction"] = float(payload_fraction)
    return spec_from_dict(data, str(path))


def _pct(fraction: float) -> int:
    return int(round(100 * fraction))


def _executor(opts: ExperimentOptions):
    return plugins.registry("executor").get(opts.executor)(opts.workers)


def _claim_dir(out: Path, name: str) -> None:
    """Mark ``out`` as holding experiment ``name``; refuse a directory that holds another experiment's tables."""
    path = out / "experiment.json"
    if path.exists():
        other = read_json(path).get("experiment")
        if other != name:
            hint = f"; collect its designs with --include {out}" if name == "gaits" else ""
            raise GlamdringError(f"{out}: this directory holds the {other} experiment; write {name} into another "
                                 f"--out{hint}")
    else:
        out.mkdir(parents=True, exist_ok=True)
        write_json(path, {"experiment": name})


def _synthesis(spec: Spec, out: Path, opts: ExperimentOptions) -> Outcome:
    """One synthesis sub-run (resumes whatever ``out`` already holds)."""
    from glamdring_core.api import RunOptions, prepare_run_dir

    prepare_run_dir(spec, RunOptions(backend=opts.backend, executor=opts.executor, workers=opts.workers, out=str(out)))
    opts.say(f"synthesis {out}")
    return synthesize(spec, out, backend=opts.backend, executor=opts.executor, workers=opts.workers,
                      progress=opts.progress, log=opts.log)


def _mean_std(values: Sequence[float]) -> tuple[float, float]:
    a = np.asarray(values, dtype=float)
    return float(a.mean()), float(a.std())


def _pm(values: Sequence[float], digits: int = 3) -> str:
    m, s = _mean_std(values)
    return f"{m:.{digits}f} ± {s:.{digits}f}"


def _marks(checks: Iterable[str]) -> str:
    return "".join(sorted({FAIL_MARKS[c] for c in checks if c in FAIL_MARKS}, key="†‡§*".index))


def _write_csv(path: Path, rows: Sequence[Mapping[str, Any]], fields: Sequence[str]) -> Path:
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(fields), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: _csv_value(r.get(k)) for k in fields})
    return path


def _csv_value(v: Any) -> Any:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    if isinstance(v, (list, tuple)):
        return " ".join(f"{x:.4f}" if isinstance(x, float) else str(x) for x in v)
    if isinstance(v, dict):
        return json.dumps(v, sort_keys=True)
    return v


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _header(name: str, opts: ExperimentOptions) -> str:
    return (f"_glamdring experiment {name}: preset `{opts.preset}`, seeds 0…{opts.seeds - 1}, backend "
            f"`{opts.backend}`; every number is in `{name}.json`/`{name}.csv`._\n")


# ------------------------------------------------------------------------------------------------------------------
# ablation
# ------------------------------------------------------------------------------------------------------------------


def _baseline_fingerprint(spec: Spec, backend: str, motors: Mapping[str, str]) -> str:
    blob = json.dumps({"run": fingerprint(spec, backend), "motors": dict(motors), "l": GO2_LINK_LENGTH}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def baseline_job(spec: Spec, out: Path, actuators: Mapping[str, Any], opts: ExperimentOptions) -> GroupJob:
    """A fixed-geometry baseline (thigh = calf = :data:`GO2_LINK_LENGTH`) with fixed ``actuators``: TunePD, the
    stance pose, and a one-variant training job with the spec's preset budget. Writes ``out/baseline.json``;
    refuses a directory that holds a baseline of another spec, backend or motor set."""
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(spec, out, load_catalog(spec.catalog.name), opts.backend, opts.executor, opts.workers, opts.progress)
    names = {j: actuators[j].name for j in JOINT_TYPES}
    fp = _baseline_fingerprint(spec, opts.backend, names)
    meta_path = out / "baseline.json"
    if meta_path.exists():
        old = read_json(meta_path).get("fingerprint")
        if old != fp:
            raise GlamdringError(f"{out}: this directory holds a baseline of a different spec, backend or motors "
                                 f"(fingerprint {old} ≠ {fp}); use another --out or delete it")
    bounds = stage_bounds(ctx)
    variant = tuned_variant(ctx, 0, Morphology(GO2_LINK_LENGTH, GO2_LINK_LENGTH), 0, actuators, ctx.payload)
    robot = robot_for(ctx, variant, actuators=actuators)
    if not meta_path.exists():
        write_json(meta_path, {"fingerprint": fp, "spec": spec.to_dict(), "backend": opts.backend,
                               "variant": variant.to_dict(), "actuators": names})
    return GroupJob(group=0, robots=(robot,), band=ctx.band, cfg=spec.training_config, reward=RewardConfig(),
                    out_dir=str(out), seed=spec.search.seed * 1000 + BASELINE_SEED_OFFSET, backend=opts.backend,
                    bounds=(tuple(bounds.upper), tuple(bounds.lower)), progress=opts.progress,
                    catalog=spec.catalog.name, margin=spec.catalog.margin, objective=spec.task.objective)


def _codesign_record(spec_name: str, seed: int, outcome: Outcome, run_dir: Path, root: Path) -> dict[str, Any]:
    r = outcome.result
    rec: dict[str, Any] = {"spec": spec_name, "seed": seed, "method": "glamdring", "dir": str(run_dir.relative_to(root))}
    if outcome.feasible:
        m, d = r["metrics"], r["design"]
        rec.update(status="ok", velocity=m["velocity"], cot=m["cot"], max_actuator_power=m["max_actuator_power"],
                   upright=m["upright"], fails=[], l_upper=d["link_lengths"]["upper"], l_lower=d["link_lengths"]["lower"],
                   actuators=dict(d["actuators"]), phases=r["gait"]["phases"])
    else:
        checks: set[str] = set()
        fpath = run_dir / "feasibility.json"
        if fpath.exists():
            checks = {x["check"] for v in read_json(fpath) for x in v["reasons"]}
        rec.update(status="infeasible", velocity=None, cot=None, max_actuator_power=None, upright=None,
                   fails=sorted(checks), l_upper=None, l_lower=None, actuators=None, phases=None)
    return rec


def _baseline_record(spec_name: str, seed: int, method: str, spec: Spec, job: GroupJob, actuators: Mapping[str, Any],
                     root: Path) -> dict[str, Any]:
    out = Path(job.out_dir)
    m = VariantMetrics.from_dict(read_json(out / "evaluation.json")[0])
    t = spec.task
    ok, reasons = check_with_actuators(m, actuators, t.v_min, t.v_max, t.p_max, spec.catalog.margin)
    write_json(out / "verdict.json", {"feasible": ok, "reasons": [r.to_dict() for r in reasons]})
    return {"spec": spec_name, "seed": seed, "method": method, "dir": str(out.relative_to(root)),
            "status": "ok" if ok else "fail", "velocity": m.velocity, "cot": m.cot if ok else None,
            "raw_cot": m.cot, "max_actuator_power": m.max_actuator_power, "upright": m.upright,
            "fails": sorted({r.check for r in reasons}), "l_upper": GO2_LINK_LENGTH, "l_lower": GO2_LINK_LENGTH,
            "actuators": {j: actuators[j].name for j in JOINT_TYPES}, "phases": list(m.phases)}


def _ablation_cell(recs: Sequence[Mapping[str, Any]], n: int) -> dict[str, Any]:
    """Aggregate one (spec, method) over seeds: v over seeds that measured one, CoT over seeds passing every check."""
    measured = [r for r in recs if r["velocity"] is not None]
    ok = [r for r in recs if r["status"] == "ok" and r["cot"] is not None]
    na = [r for r in recs if r["status"] == "n/a"]
    fails = [c for r in recs if r["status"] in ("fail", "infeasible") for c in r["fails"]]
    v = [r["velocity"] for r in measured]
    c = [r["cot"] for r in ok]
    cell: dict[str, Any] = {"n_seeds": n, "n_measured": len(measured), "n_ok": len(ok), "n_na": len(na),
                            "v_mean": _mean_std(v)[0] if v else None, "v_std": _mean_std(v)[1] if v else None,
                            "cot_mean": _mean_std(c)[0] if c else None, "cot_std": _mean_std(c)[1] if c else None,
                            "marks": _marks(fails)}
    if len(na) == n:
        cell["v_text"], cell["cot_text"] = "n/a", "n/a"
        return cell
    if not measured:
        cell["v_text"], cell["cot_text"] = "no feasible design", "no feasible design"
        return cell
    cell["v_text"] = _pm(v) + ("" if len(measured) == n else f" [{len(measured)}/{n}]")
    if len(ok) == len(measured):
        cell["cot_text"] = _pm(c) + ("" if len(ok) == n else f" [{len(ok)}/{n}]")
    elif not ok:
        cell["cot_text"] = "NA" + cell["marks"]
    else:
        cell["cot_text"] = f"{_pm(c)} [{len(ok)}/{n}; others NA{cell['marks']}]"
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
    _claim_dir(out, "ablation")
    for spec_name in specs:
        for seed in opts.seed_list:
            spec = experiment_spec(spec_name, opts.preset, seed)
            name = spec_key(spec_name)
            base = out / name / f"s{seed}"
            outcome = _synthesis(spec, base / "glamdring", opts)
            records.append(_codesign_record(name, seed, outcome, base / "glamdring", out))
            catalog = load_catalog(spec.catalog.name)
            own = {j: catalog.get(GO2_MOTOR) for j in JOINT_TYPES}
            pending.append((name, seed, "go2_own_motor", spec, baseline_job(spec, base / "go2_own_motor", own, opts), own))
            if outcome.feasible:
                chosen = {j: catalog.get(outcome.result["design"]["actuators"][j]) for j in JOINT_TYPES}
                job = baseline_job(spec, base / "go2_glamdring_motor", chosen, opts)
                pending.append((name, seed, "go2_glamdring_motor", spec, job, chosen))
            else:
                records.append({"spec": name, "seed": seed, "method": "go2_glamdring_motor", "status": "n/a",
                                "velocity": None, "cot": None, "fails": [], "dir": None})
    todo = [p[4] for p in pending if not (Path(p[4].out_dir) / "evaluation.json").exists()]
    if todo:
        opts.say(f"training {len(todo)} fixed-geometry baseline(s)")
        _executor(opts).map(_train_and_evaluate, todo)
    for name, seed, method, spec, job, acts in pending:
        records.append(_baseline_record(name, seed, method, spec, job, acts, out))
    specs = [spec_key(s) for s in specs]
    order = {(s, m): i for i, (s, m) in enumerate((s, m) for s in specs for m in METHODS)}
    records.sort(key=lambda r: (order[(r["spec"], r["method"])], r["seed"]))
    cells = {s: {m: _ablation_cell([r for r in records if r["spec"] == s and r["method"] == m], opts.seeds)
                 for m in METHODS} for s in specs}
    return _write_ablation(opts, specs, records, cells)


def _write_ablation(opts: ExperimentOptions, specs: Sequence[str], records: list[dict[str, Any]],
                    cells: dict[str, dict[str, dict[str, Any]]]) -> ExperimentResult:
    out = opts.out
    head = "| Spec | Source | " + " | ".join(f"{METHOD_LABELS[m]} v (m/s) | {METHOD_LABELS[m]} CoT" for m in METHODS) + " |"
    lines = ["# Ablation: co-design vs. fixed Go2 geometry", "", _header("ablation", opts), head,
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
              "| Spec | Seed | Method | v (m/s) | CoT | max P (W) | verdict | motors (hip_roll, hip_pitch, knee) |",
              "|---|---|---|---|---|---|---|---|"]
    for r in records:
        v = f"{r['velocity']:.3f}" if r.get("velocity") is not None else "—"
        cot = r.get("cot") if r.get("cot") is not None else r.get("raw_cot")
        c = f"{cot:.3f}" if cot is not None else "—"
        p = f"{r['max_actuator_power']:.1f}" if r.get("max_actuator_power") is not None else "—"
        verdict = {"ok": "feasible", "n/a": "n/a"}.get(r["status"], "fails " + ", ".join(r["fails"]))
        if r["status"] == "infeasible":
            verdict = "no feasible design" + (f" (variants: {', '.join(r['fails'])})" if r["fails"] else "")
        motors = ", ".join(r["actuators"][j] for j in JOINT_TYPES) if r.get("actuators") else "—"
        lines.append(f"| {SPEC_LABELS.get(r['spec'], r['spec'])} | {r['seed']} | {METHOD_LABELS[r['method']]} | {v} | {c} | "
                     f"{p} | {verdict} | {motors} |")
    (out / "table.md").write_text("\n".join(lines) + "\n")
    fields = ["spec", "seed", "method", "status", "velocity", "cot", "raw_cot", "max_actuator_power", "upright", "fails",
              "l_upper", "l_lower", "actuators", "dir"]
    _write_csv(out / "ablation.csv", records, fields)
    data = {"experiment": "ablation", "options": _options_dict(opts), "specs": list(specs), "records": records,
            "cells": cells, "paper": PAPER_ABLATION, "marks": FAIL_MARKS}
    write_json(out / "ablation.json", data)
    _plot_ablation(out / "ablation.png", specs, cells)
    n_ok = sum(c["n_ok"] for s in specs for c in [cells[s]["glamdring"]])
    summary = f"ablation: co-design feasible in {n_ok}/{len(specs) * opts.seeds} spec×seed runs; table {out / 'table.md'}"
    files = {"table": out / "table.md", "csv": out / "ablation.csv", "json": out / "ablation.json", "plot": out / "ablation.png"}
    return ExperimentResult("ablation", out, files, summary, data)


def _plot_ablation(path: Path, specs: Sequence[str], cells: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    x = np.arange(len(specs))
    w = 0.26
    colors = ("tab:green", "tab:blue", "tab:orange")
    for ax, key, label, pi in ((axes[0], "v", "mean forward velocity v (m/s)", 0), (axes[1], "cot", "CoT", 2)):
        for k, (m, col) in enumerate(zip(METHODS, colors, strict=True)):
            means = [cells[s][m][f"{key}_mean"] for s in specs]
            stds = [cells[s][m][f"{key}_std"] for s in specs]
            xs = x + (k - 1) * w
            ax.bar(xs, [np.nan if v is None else v for v in means], w, yerr=[0 if v is None else v for v in stds],
                   color=col, alpha=0.85, capsize=3, label=f"{METHOD_LABELS[m]} (ours)")
            paper = [PAPER_ABLATION.get(s, {}).get(m, (None,) * 5)[pi] for s in specs]
            ax.scatter(xs, [np.nan if v is None else v for v in paper], marker="D", color="k", s=18, zorder=3,
                       label="paper" if k == 0 else None)
            for xi, mean, s in zip(xs, means, specs, strict=True):
                if mean is None:
                    text = cells[s][m]["cot_text" if key == "cot" else "v_text"]
                    text = "infeasible" if text == "no feasible design" else text
                    ax.text(xi, 0.02, text, rotation=90, ha="center", va="bottom", fontsize=7,
                            transform=ax.get_xaxis_transform())
        ax.set_xticks(x, [SPEC_LABELS.get(s, s) for s in specs])
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, axis="y")
    axes[1].set_yscale("log")
    axes[0].legend(fontsize=8)
    fig.suptitle("Ablation: co-design vs. fixed Go2 geometry (bars: ours, mean ± std over seeds; ◆ paper)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _options_dict(opts: ExperimentOptions) -> dict[str, Any]:
    return {"preset": opts.preset, "seeds": opts.seeds, "backend": opts.backend, "executor": opts.executor,
            "workers": opts.workers}


# ------------------------------------------------------------------------------------------------------------------
# payload robustness
# ------------------------------------------------------------------------------------------------------------------


@attrs.frozen
class ZeroShotJob:
    """Zero-shot evaluation of every variant of one training sub-run at ``eval_fraction`` × nominal mass."""

    spec: Spec
    run_dir: str
    backend: str
    train_fraction: float
    eval_fraction: float
    path: str


def _verdict_row(ctx: Context, v: Variant, m: VariantMetrics) -> dict[str, Any]:
    t = ctx.spec.task
    f = check_variant(m, t.v_min, t.v_max, t.p_max, ctx.catalog, ctx.margin)
    checks = sorted({r.check for r in f.reasons})
    return {"index": v.index, "group": v.group, "l_upper": v.l_upper, "l_lower": v.l_lower, "velocity": m.velocity,
            "upright": m.upright, "cot": m.cot, "max_actuator_power": m.max_actuator_power, "total_mass": m.total_mass,
            "power_by_joint_type": m.power_by_joint_type(), "reasons": checks,
            "velocity_power_ok": not (set(checks) & VELOCITY_POWER_CHECKS), "envelope_ok": f.feasible,
            "actuators": dict(f.assignment.actuators), "phases": list(m.phases)}


def _zero_shot(job: ZeroShotJob) -> dict[str, Any]:
    """Worker entry point (module level: picklable): rebuild every variant with the evaluation payload, keeping its
    PD gains and nominal motors, and roll out its group's trained policy."""
    from glamdring_core.training import load_policy, set_torch_threads

    path = Path(job.path)
    if path.exists():
        return read_json(path)
    spec = job.spec
    cfg = spec.training_config
    set_torch_threads(cfg.torch_threads)
    ctx = Context(spec, Path(job.run_dir), load_catalog(spec.catalog.name), job.backend, "local", 1, False)
    bounds = stage_bounds(ctx)
    variants = stage_variants(ctx, bounds)
    payload = job.eval_fraction * spec.body.nominal_mass
    rows = []
    for g in sorted({v.group for v in variants}):
        members = [v for v in variants if v.group == g]
        policy, _ = load_policy(group_dir(ctx, g))
        robots = [robot_for(ctx, v, payload=payload) for v in members]
        metrics = evaluate_variants(robots, policy, ctx.band, eval_seconds=cfg.eval_seconds,
                                    settle_seconds=cfg.settle_seconds, backend=job.backend,
                                    bounds=(tuple(bounds.upper), tuple(bounds.lower)), seed=spec.search.seed * 1000 + g,
                                    physics_dt=cfg.physics_dt, control_dt=cfg.control_dt,
                                    action_mode=cfg.action_mode)
        rows += [_verdict_row(ctx, v, m) for v, m in zip(members, metrics, strict=True)]
    data = {"train_fraction": job.train_fraction, "eval_fraction": job.eval_fraction, "payload": payload,
            "seed": spec.search.seed, "variants": rows}
    write_json(path, data)
    return data


def _zero_shot_path(run_dir: Path, fraction: float) -> Path:
    return run_dir / "zeroshot" / f"eval_{_pct(fraction):03d}pct.json"


def run_payload(opts: ExperimentOptions, spec_name: str = PAYLOAD_SPEC,
                train_fractions: Sequence[float] = TRAIN_PAYLOAD_FRACTIONS,
                eval_fractions: Sequence[float] = EVAL_PAYLOAD_FRACTIONS) -> ExperimentResult:
    """The paper's Figure "Payload robustness": train at each training payload, evaluate every variant zero-shot at
    each evaluation payload, and count/average the variants passing velocity+power and also the motor envelopes."""
    out = opts.out
    _claim_dir(out, "payload")
    runs: list[tuple[float, int, Context, list[Variant]]] = []
    train_jobs: list[GroupJob] = []
    for f in train_fractions:
        for seed in opts.seed_list:
            spec = experiment_spec(spec_name, opts.preset, seed, payload_fraction=f)
            d = out / f"train{_pct(f):03d}pct" / f"s{seed}"
            d.mkdir(parents=True, exist_ok=True)
            ctx = Context(spec, d, load_catalog(spec.catalog.name), opts.backend, opts.executor, opts.workers, opts.progress)
            _check_run_dir(ctx)
            bounds = stage_bounds(ctx)
            variants = stage_variants(ctx, bounds)
            runs.append((f, seed, ctx, variants))
            train_jobs += [group_job(ctx, g, variants, bounds) for g in sorted({v.group for v in variants})]
    todo = [j for j in train_jobs if not (Path(j.out_dir) / "evaluation.json").exists()]
    if todo:
        opts.say(f"payload: training {len(todo)} group(s) at {len(train_fractions)} training payloads")
        _executor(opts).map(_train_and_evaluate, todo)
    zs_jobs: list[ZeroShotJob] = []
    for f, seed, ctx, variants in runs:
        own = _zero_shot_path(ctx.out, f)
        if not own.exists():  # the training evaluation *is* the evaluation at the training payload
            own_rows = []
            for g in sorted({v.group for v in variants}):
                members = [v for v in variants if v.group == g]
                evals = read_json(group_dir(ctx, g) / "evaluation.json")
                own_rows += [_verdict_row(ctx, v, VariantMetrics.from_dict(m))
                             for v, m in zip(members, evals, strict=True)]
            write_json(own, {"train_fraction": f, "eval_fraction": f, "payload": ctx.payload, "seed": seed,
                             "variants": own_rows})
        for e in eval_fractions:
            p = _zero_shot_path(ctx.out, e)
            if _pct(e) != _pct(f) and not p.exists():
                zs_jobs.append(ZeroShotJob(ctx.spec, str(ctx.out), opts.backend, f, e, str(p)))
    if zs_jobs:
        opts.say(f"payload: {len(zs_jobs)} zero-shot evaluation(s)")
        _executor(opts).map(_zero_shot, zs_jobs)
    rows: list[dict[str, Any]] = []
    for f, seed, ctx, _ in runs:
        for e in eval_fractions:
            data = read_json(_zero_shot_path(ctx.out, e))
            for r in data["variants"]:
                rows.append({"train_fraction": f, "train_payload": f * ctx.spec.body.nominal_mass, "seed": seed,
                             "eval_fraction": e, "eval_payload": data["payload"], **r})
    nominal = experiment_spec(spec_name, opts.preset, 0).body.nominal_mass
    summary = [_payload_cell(rows, f, e, nominal) for f in train_fractions for e in eval_fractions]
    return _write_payload(opts, train_fractions, eval_fractions, rows, summary)


def _payload_cell(rows: Sequence[Mapping[str, Any]], f: float, e: float, nominal: float) -> dict[str, Any]:
    sel = [r for r in rows if _pct(r["train_fraction"]) == _pct(f) and _pct(r["eval_fraction"]) == _pct(e)]
    vp = [r["velocity"] for r in sel if r["velocity_power_ok"]]
    env = [r["velocity"] for r in sel if r["envelope_ok"]]
    every = [r["velocity"] for r in sel]
    return {"train_fraction": f, "eval_fraction": e, "train_payload": f * nominal, "eval_payload": e * nominal,
            "n": len(sel), "v_all": _mean_std(every)[0] if every else None, "n_velocity_power": len(vp), "n_envelope": len(env),
            "v_velocity_power": _mean_std(vp)[0] if vp else None, "v_velocity_power_std": _mean_std(vp)[1] if vp else None,
            "v_envelope": _mean_std(env)[0] if env else None, "v_envelope_std": _mean_std(env)[1] if env else None}


def _write_payload(opts: ExperimentOptions, train_fractions: Sequence[float], eval_fractions: Sequence[float],
                   rows: list[dict[str, Any]], summary: list[dict[str, Any]]) -> ExperimentResult:
    out = opts.out
    cell = {(_pct(c["train_fraction"]), _pct(c["eval_fraction"])): c for c in summary}

    def v(x: float | None) -> str:
        return f"{x:.3f}" if x is not None else "—"

    head = "| eval payload | kg | " + " | ".join(
        f"train {_pct(f)} %: v̄ vel+power | n | train {_pct(f)} %: v̄ +envelope | n" for f in train_fractions) + " |"
    lines = ["# Payload robustness with and without actuator-envelope filtering", "", _header("payload", opts), head,
             "|" + "---|" * (2 + 4 * len(train_fractions))]
    for e in eval_fractions:
        parts = []
        for f in train_fractions:
            c = cell[(_pct(f), _pct(e))]
            parts += [v(c["v_velocity_power"]), f"{c['n_velocity_power']}/{c['n']}", v(c["v_envelope"]),
                      f"{c['n_envelope']}/{c['n']}"]
        kg = cell[(_pct(train_fractions[0]), _pct(e))]["eval_payload"]
        lines.append(f"| {_pct(e)} % | {kg:.2f} | " + " | ".join(parts) + " |")
    lines.append("")
    lines.append("v̄: mean forward velocity (m/s) over the variants (pooled over seeds) that pass velocity+power "
                 "(upright, in the velocity band, every actuator ≤ P_max), and over those that also fit a catalogue "
                 "motor's torque–speed envelope with the margin; n: how many of all variants. Robots are rebuilt "
                 "with the evaluation payload, keeping their trained group policy, PD gains and nominal motors.")
    if 0 in {_pct(f) for f in train_fractions} and 115 in {_pct(e) for e in eval_fractions}:
        c = cell[(0, 115)]
        lines.append(f"\nPaper: {PAPER_PAYLOAD_115[0]}/{PAPER_PAYLOAD_115[1]} zero-payload-trained variants stay "
                     f"actuator-feasible at 115 %; ours: {c['n_envelope']}/{c['n']} (velocity+power: "
                     f"{c['n_velocity_power']}/{c['n']}).")
    (out / "table.md").write_text("\n".join(lines) + "\n")
    fields = ["train_fraction", "train_payload", "seed", "eval_fraction", "eval_payload", "index", "group", "l_upper",
              "l_lower", "velocity", "upright", "cot", "max_actuator_power", "total_mass", "velocity_power_ok",
              "envelope_ok", "reasons", "actuators"]
    _write_csv(out / "payload.csv", rows, fields)
    data = {"experiment": "payload", "options": _options_dict(opts), "train_fractions": list(train_fractions),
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
    plt = _plt()
    fig, left = plt.subplots(figsize=(8, 4.8), constrained_layout=True)
    right = left.twinx()
    x = [100 * e for e in eval_fractions]
    for f, col in zip(train_fractions, ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"), strict=False):
        cs = [cell[(_pct(f), _pct(e))] for e in eval_fractions]
        env = [np.nan if c["v_envelope"] is None else c["v_envelope"] for c in cs]
        vp = [np.nan if c["v_velocity_power"] is None else c["v_velocity_power"] for c in cs]
        left.plot(x, env, "-o", color=col, label=f"trained {_pct(f)} %: + envelope (left)")
        right.plot(x, vp, ":s", color=col, label=f"trained {_pct(f)} %: velocity+power (right)")
        for xi, c, y in zip(x, cs, env, strict=True):
            if np.isfinite(y):
                left.annotate(f"{c['n_envelope']}/{c['n']}", (xi, y), fontsize=7, textcoords="offset points", xytext=(3, 4))
    left.set_xlabel("evaluation payload (% of nominal mass)")
    left.set_ylabel("mean velocity, actuator-feasible (m/s)")
    right.set_ylabel("mean velocity, velocity+power only (m/s)")
    left.set_xticks(x)
    left.grid(alpha=0.3)
    h1, l1 = left.get_legend_handles_labels()
    h2, l2 = right.get_legend_handles_labels()
    left.legend(h1 + h2, l1 + l2, fontsize=7, loc="best")
    fig.suptitle("Payload robustness with and without actuator-envelope filtering")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------------------------------------------
# emergent gaits
# ------------------------------------------------------------------------------------------------------------------


def _gait_fields(phases: Sequence[float]) -> dict[str, Any]:
    from glamdring_core.gaits import classify

    m = classify(list(phases))
    return {"phases": [float(p) for p in phases], "gait": m.gait, "distance": m.distance,
            "relative_phases": list(m.relative_phases), "distances": dict(m.all_distances)}


def collect_designs(roots: Sequence[Path]) -> list[dict[str, Any]]:
    """Every evaluated design under ``roots``: each variant of a synthesis (``result.json``), each fixed-geometry
    baseline (``baseline.json`` + ``evaluation.json``) and each payload-test variant at its training payload, with
    its feasibility verdict and the classification of its time-averaged phase row."""
    designs: list[dict[str, Any]] = []
    seen: set[Path] = set()
    for root in roots:
        root = Path(root)
        if not root.exists():
            continue
        for p in sorted(root.rglob("result.json")):
            if p.resolve() in seen:
                continue
            seen.add(p.resolve())
            r = read_json(p)
            if not isinstance(r, dict) or "variants" not in r or "spec" not in r:
                continue
            selected = (r.get("design") or {}).get("variant")
            label = Path(str(r["spec"].get("source", "spec"))).stem
            for v in r["variants"]:
                designs.append({"source": "synthesis", "run": str(p.parent), "spec": label,
                                "seed": r["spec"]["search"]["seed"], "index": v["index"],
                                "l_upper": v["link_lengths"]["upper"], "l_lower": v["link_lengths"]["lower"],
                                "velocity": v["metrics"]["velocity"], "upright": v["metrics"]["upright"],
                                "feasible": bool(v["feasible"]), "selected": v["index"] == selected,
                                **_gait_fields(v["gait"]["phases"])})
        for p in sorted(root.rglob("baseline.json")):
            d = p.parent
            if p.resolve() in seen or not (d / "evaluation.json").exists() or not (d / "verdict.json").exists():
                continue
            seen.add(p.resolve())
            meta, m = read_json(p), read_json(d / "evaluation.json")[0]
            designs.append({"source": d.name, "run": str(d), "spec": Path(str(meta["spec"].get("source", ""))).stem,
                            "seed": meta["spec"]["search"]["seed"], "index": 0, "l_upper": GO2_LINK_LENGTH,
                            "l_lower": GO2_LINK_LENGTH, "velocity": m["velocity"], "upright": m["upright"],
                            "feasible": bool(read_json(d / "verdict.json")["feasible"]), "selected": False,
                            **_gait_fields(m["phases"])})
        for p in sorted(root.rglob("eval_*pct.json")):
            if p.parent.name != "zeroshot" or p.resolve() in seen:
                continue
            data = read_json(p)
            if _pct(data.get("train_fraction", -1)) != _pct(data.get("eval_fraction", -2)):
                continue
            seen.add(p.resolve())
            for v in data["variants"]:
                designs.append({"source": f"payload train {_pct(data['train_fraction'])} %", "run": str(p.parent.parent),
                                "spec": PAYLOAD_SPEC, "seed": data["seed"], "index": v["index"],
                                "l_upper": v["l_upper"], "l_lower": v["l_lower"], "velocity": v["velocity"],
                                "upright": v["upright"], "feasible": bool(v["envelope_ok"]), "selected": False,
                                **_gait_fields(v["phases"])})
    return designs


def best_worst(designs: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Mapping[str, Any] | None]]:
    """Per canonical gait, the design classified as it with the smallest (B) and the largest (W) distance."""
    from glamdring_core.gaits import GAIT_NAMES

    out: dict[str, dict[str, Mapping[str, Any] | None]] = {}
    for g in GAIT_NAMES:
        sel = [d for d in designs if d["gait"] == g]
        out[g] = {"B": min(sel, key=lambda d: d["distance"]) if sel else None,
                  "W": max(sel, key=lambda d: d["distance"]) if sel else None}
    return out


def run_gaits(opts: ExperimentOptions, include: Sequence[Path] = ()) -> ExperimentResult:
    """The paper's § Gait-like coordination and Table "Best match converged phase patterns"."""
    from glamdring_core.gaits import random_baseline_distance

    out = opts.out
    include = [Path(p) for p in include]
    for p in include:
        if not p.is_dir():
            raise FieldError("<cli>", "--include", str(p), "an existing directory of experiment or synthesis runs",
                             "not a directory")
    _claim_dir(out, "gaits")
    roots = [out, *include]
    designs = collect_designs(roots)
    if not designs:
        opts.say("gaits: no sub-runs found; running the ablation syntheses")
        for name in ABLATION_SPECS:
            for seed in opts.seed_list:
                _synthesis(experiment_spec(name, opts.preset, seed), out / name / f"s{seed}" / "glamdring", opts)
        designs = collect_designs(roots)
    out.mkdir(parents=True, exist_ok=True)
    baseline = random_baseline_distance(RANDOM_BASELINE_SAMPLES, seed=0)
    feasible = [d for d in designs if d["feasible"]]
    bw, bw_all = best_worst(feasible), best_worst(designs)
    return _write_gaits(opts, designs, feasible, bw, bw_all, baseline)


def _gait_row(gait: str, kind: str, source: str, lu: float, ll: float, v: float, dist: float,
              phases: Sequence[float], where: str = "") -> str:
    ph = "[" + ", ".join(f"{p:.2f}" for p in phases) + "]"
    return f"| {gait.capitalize()} {kind} | {source} | ({lu:.3f}, {ll:.3f}) | {v:.3f} | {dist:.4f} | {ph} | {where} |"


def _gait_table(bw: Mapping[str, Mapping[str, Any]], with_paper: bool) -> list[str]:
    lines = ["| Gait | Source | (l_u, l_l) (m) | v̄ (m/s) | Dist. | φ_0j (rad) | run |", "|---|---|---|---|---|---|---|"]
    for g, pair in bw.items():
        for kind in ("B", "W"):
            d = pair[kind]
            if d is None:
                lines.append(f"| {g.capitalize()} {kind} | ours | — | — | — | — | no design classified {g} |")
            else:
                lines.append(_gait_row(g, kind, "ours", d["l_upper"], d["l_lower"], d["velocity"], d["distance"],
                                       d["phases"], f"{d['source']} {d['spec']} s{d['seed']} v{d['index']}"))
        if with_paper:
            for pg, kind, lu, ll, v, dist, ph in PAPER_GAITS:
                if pg == g:
                    lines.append(_gait_row(g, kind, "paper", lu, ll, v, dist, ph))
    return lines


def _write_gaits(opts: ExperimentOptions, designs: list[dict[str, Any]], feasible: list[dict[str, Any]],
                 bw: Mapping[str, Any], bw_all: Mapping[str, Any], baseline: float) -> ExperimentResult:
    from glamdring_core.gaits import GAIT_NAMES

    out = opts.out
    lines = ["# Gait-like coordination: best/worst match per canonical gait", "", _header("gaits", opts),
             f"{len(feasible)} feasible designs of {len(designs)} evaluated (every sampled variant of every synthesis, "
             "the fixed-geometry baselines and the payload-test variants at their training payload found in the run "
             "directories). Distance: Euclidean norm over the four legs of the circular differences of the relative "
             "phases p_j = φ_0j/2π mod 1 to the gait's (cycles); B = best (smallest), W = worst (largest) among the "
             "designs nearest to that gait.", "",
             f"Random-phase baseline distance (computed, {RANDOM_BASELINE_SAMPLES:,} Monte-Carlo samples): "
             f"**{baseline:.4f}**; the paper quotes ≈ {PAPER_RANDOM_BASELINE}.", "",
             "## Feasible designs (ours) and the paper's table", ""]
    lines += _gait_table(bw, with_paper=True)
    lines += ["", "## Counts", "", "| Gait | feasible designs | mean dist. (feasible) | all designs | mean dist. (all) |",
              "|---|---|---|---|---|"]
    counts = {}
    for g in GAIT_NAMES:
        f = [d["distance"] for d in feasible if d["gait"] == g]
        a = [d["distance"] for d in designs if d["gait"] == g]
        counts[g] = {"feasible": len(f), "all": len(a), "mean_feasible": float(np.mean(f)) if f else None,
                     "mean_all": float(np.mean(a)) if a else None}
        mf = f"{np.mean(f):.4f}" if f else "—"
        ma = f"{np.mean(a):.4f}" if a else "—"
        lines.append(f"| {g} | {len(f)} | {mf} | {len(a)} | {ma} |")
    below = sum(d["distance"] < baseline for d in feasible)
    lines += ["", f"{below}/{len(feasible)} feasible designs lie closer to a canonical gait than the random baseline.",
              "", "## All evaluated designs (pre-filter)", ""]
    lines += _gait_table(bw_all, with_paper=False)
    (out / "table.md").write_text("\n".join(lines) + "\n")
    fields = ["source", "spec", "seed", "index", "l_upper", "l_lower", "velocity", "upright", "feasible", "selected",
              "gait", "distance", "phases", "relative_phases", "distances", "run"]
    _write_csv(out / "gaits.csv", designs, fields)
    data = {"experiment": "gaits", "options": _options_dict(opts), "random_baseline": baseline,
            "random_baseline_samples": RANDOM_BASELINE_SAMPLES, "designs": designs,
            "best_worst": bw, "best_worst_all": bw_all, "counts": counts, "closer_than_baseline": below,
            "paper": {"table": [dict(zip(("gait", "kind", "l_upper", "l_lower", "velocity", "distance", "phases"), r, strict=True))
                                for r in PAPER_GAITS], "random_baseline": PAPER_RANDOM_BASELINE}}
    write_json(out / "gaits.json", data)
    _plot_gaits(out / "gaits.png", designs, baseline)
    summary = (f"gaits: {len(feasible)}/{len(designs)} designs feasible, {below} closer than the random baseline "
               f"{baseline:.3f}; table {out / 'table.md'}")
    files = {"table": out / "table.md", "csv": out / "gaits.csv", "json": out / "gaits.json", "plot": out / "gaits.png"}
    return ExperimentResult("gaits", out, files, summary, data)


def _plot_gaits(path: Path, designs: Sequence[Mapping[str, Any]], baseline: float) -> Path:
    from glamdring_core.gaits import GAIT_NAMES

    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.8), constrained_layout=True)
    for g, col in zip(GAIT_NAMES, ("tab:blue", "tab:orange", "tab:green", "tab:red"), strict=True):
        f = [d for d in designs if d["gait"] == g and d["feasible"]]
        n = [d for d in designs if d["gait"] == g and not d["feasible"]]
        ax.scatter([d["velocity"] for d in f], [d["distance"] for d in f], color=col, s=30, label=f"{g} (feasible)")
        ax.scatter([d["velocity"] for d in n], [d["distance"] for d in n], facecolors="none", edgecolors=col, s=18,
                   alpha=0.6, label=f"{g} (infeasible)")
    ax.axhline(baseline, color="k", ls="--", lw=1, label=f"random baseline {baseline:.3f} (computed)")
    ax.axhline(PAPER_RANDOM_BASELINE, color="0.5", ls=":", lw=1, label=f"paper's baseline ≈ {PAPER_RANDOM_BASELINE}")
    ax.set_xlabel("mean forward velocity (m/s)")
    ax.set_ylabel("distance to nearest canonical gait (cycles)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.suptitle("Nearest canonical gait of every evaluated design")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------------------------------------------
# dispatch
# ------------------------------------------------------------------------------------------------------------------

EXPERIMENTS: dict[str, Callable[..., ExperimentResult]] = {"ablation": run_ablation, "payload": run_payload,
                                                           "gaits": run_gaits}


def run_experiment(name: str, opts: ExperimentOptions, include: Sequence[Path] = ()) -> ExperimentResult:
    """Run experiment ``name`` (``ablation``, ``payload`` or ``gaits``) into ``opts.out``, resuming its sub-runs."""
    if name not in EXPERIMENTS:
        raise FieldError("<cli>", "NAME", name, "one of " + ", ".join(EXPERIMENTS), "unknown experiment")
    if include and name != "gaits":
        raise FieldError("<cli>", "--include", list(map(str, include)), "only with the gaits experiment",
                         "not used by " + name)
    plugins.registry("simulator").get(opts.backend)
    plugins.registry("executor").get(opts.executor)
    if name == "gaits":
        return run_gaits(opts, include)
    return EXPERIMENTS[name](opts)
