"""``glamdring experiment ablation|payload|gaits`` end to end at the smoke budget: tables, CSV, JSON, plots, resume."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from glamdring_core.env.gaits import CANONICAL_GAITS, circular_differences, classify, random_baseline_distance
from glamdring_core.experiments import (
    EVAL_PAYLOAD_FRACTIONS,
    METHODS,
    PAPER_GAITS,
    TRAIN_PAYLOAD_FRACTIONS,
    ExperimentOptions,
    ablation_cell,
    run_ablation,
)
from glamdring_core.experiments.paper import GAIT_SWEEP, GAIT_SWEEP_K

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"




def _smoke(cli, name: str, out: Path, *extra: str):
    return cli(["experiment", name, "--preset", "smoke", "--seeds", "1", "--out", str(out), "--workers", "1",
                 "--quiet", *extra])


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _assert_outputs(out: Path, name: str) -> tuple[str, list[dict[str, str]], dict]:
    for f in ("table.md", f"{name}.csv", f"{name}.json", f"{name}.png"):
        assert (out / f).stat().st_size > 0, f
    assert (out / f"{name}.png").read_bytes()[:8] == PNG_MAGIC
    return (out / "table.md").read_text(), _csv_rows(out / f"{name}.csv"), json.loads((out / f"{name}.json").read_text())


def _smoke_dir(cli, tmp_path_factory, name: str) -> Path:
    """Run experiment ``name`` at the smoke preset into a fresh folder (under a minute) and return it."""
    out = tmp_path_factory.mktemp("exp") / name
    res = _smoke(cli, name, out)
    assert res.exit_code == 0, res.output
    return out


@pytest.fixture(scope="module")
def ablation_dir(cli, tmp_path_factory) -> Path:
    return _smoke_dir(cli, tmp_path_factory, "ablation")


@pytest.fixture(scope="module")
def payload_dir(cli, tmp_path_factory) -> Path:
    return _smoke_dir(cli, tmp_path_factory, "payload")


def test_ablation_table_csv_json_plot(ablation_dir):
    table, rows, data = _assert_outputs(ablation_dir, "ablation")
    for label in ("default", "+50% payload", "40 W"):
        assert f"| {label} | ours |" in table
    assert table.count("|  | paper |") == 3
    assert "0.729 ± 0.044" in table and "NA‡" in table  # the paper's side column
    assert len(rows) == 9 and {(r["spec"], r["method"]) for r in rows} == {
        (s, m) for s in ("default", "payload50", "power40w") for m in METHODS}
    own = [r for r in rows if r["method"] == "go2_own_motor"]
    assert all(r["actuators"] and "GO-M8010-6" in r["actuators"] and float(r["velocity"]) == float(r["velocity"])
               for r in own)
    assert all(float(r["l_upper"]) == float(r["l_lower"]) == 0.219 for r in own)
    assert set(data["cells"]) == {"default", "payload50", "power40w"}
    for r in data["records"]:  # a (c) cell is n/a exactly when (a) found no feasible design
        if r["method"] == "go2_glamdring_motor":
            a = next(x for x in data["records"] if x["spec"] == r["spec"] and x["method"] == "glamdring")
            assert (r["status"] == "n/a") == (a["status"] == "infeasible")
    for s in ("default", "payload50", "power40w"):
        d = ablation_dir / s / "s0"
        assert (d / "glamdring" / "result.json").exists() and (d / "go2_own_motor" / "policy.safetensors").exists()


def test_ablation_rerun_reuses_every_sub_run(cli, ablation_dir, tmp_path):
    out = Path(shutil.copytree(ablation_dir, tmp_path / "ablation"))  # a private copy: the rerun rewrites its files
    policy = out / "default" / "s0" / "go2_own_motor" / "policy.safetensors"
    mtime = policy.stat().st_mtime_ns
    before = json.loads((out / "ablation.json").read_text())["cells"]
    res = _smoke(cli, "ablation", out)
    assert res.exit_code == 0, res.output
    assert policy.stat().st_mtime_ns == mtime
    assert json.loads((out / "ablation.json").read_text())["cells"] == before


def test_ablation_cell_marks_and_partial_seeds():
    ok = {"status": "ok", "velocity": 0.5, "cot": 0.4, "fails": []}
    slow = {"status": "fail", "velocity": 0.1, "cot": None, "fails": ["too_slow"]}
    hot = {"status": "fail", "velocity": 1.8, "cot": None, "fails": ["power", "envelope"]}
    assert ablation_cell([slow, slow], 2)["cot_text"] == "NA†"
    assert ablation_cell([hot], 1)["cot_text"] == "NA‡§"
    c = ablation_cell([ok, dict(ok, velocity=0.7, cot=0.6)], 2)
    assert c["v_text"] == "0.600 ± 0.100" and c["cot_text"] == "0.500 ± 0.100"
    assert ablation_cell([ok, slow], 2)["cot_text"] == "0.400 ± 0.000 [1/2; others NA†]"
    assert ablation_cell([{"status": "n/a", "velocity": None, "cot": None, "fails": []}], 1)["v_text"] == "n/a"


def test_ablation_with_a_feasible_codesign_trains_its_motors_on_go2_geometry(tmp_path):
    spec = tmp_path / "permissive.toml"
    spec.write_text('[task]\nv_min = 0.0\nv_max = 5.0\np_max = 2000.0\nobjective = "speed"\n'
                    '[search]\nK = 4\ngroup_size = 4\n[training]\npreset = "smoke"\n')
    res = run_ablation(ExperimentOptions(out=tmp_path / "abl", preset="smoke", seeds=1, workers=1), specs=(str(spec),))
    recs = {r["method"]: r for r in res.data["records"]}
    for r in recs.values():  # what issue 28's table needs of every record
        assert {"velocity", "cot", "cot_mechanical", "max_actuator_power", "feasible", "reasons"} <= set(r)
        assert isinstance(r["reasons"], list) and (r["feasible"] or r["status"] == "n/a" or r["reasons"])
    assert recs["glamdring"]["status"] == "ok"
    assert recs["go2_glamdring_motor"]["status"] in ("ok", "fail")
    assert recs["go2_glamdring_motor"]["actuators"] == recs["glamdring"]["actuators"]
    assert recs["go2_glamdring_motor"]["l_upper"] == 0.219
    assert "| permissive | ours |" in (tmp_path / "abl" / "table.md").read_text()


def test_payload_table_csv_json_plot(payload_dir):
    table, rows, data = _assert_outputs(payload_dir, "payload")
    for e in ("0 %", "25 %", "50 %", "75 %", "100 %", "115 %"):
        assert f"| {e} |" in table
    assert "Paper: 3/32" in table
    k = 4
    assert len(rows) == len(TRAIN_PAYLOAD_FRACTIONS) * len(EVAL_PAYLOAD_FRACTIONS) * k
    assert len(data["summary"]) == len(TRAIN_PAYLOAD_FRACTIONS) * len(EVAL_PAYLOAD_FRACTIONS)
    masses = {(r["train_fraction"], r["eval_fraction"]): float(r["total_mass"]) for r in rows if r["index"] == "0"}
    assert masses[("0.0", "1.15")] - masses[("0.0", "0.0")] == pytest.approx(1.15 * 19.67, abs=1e-6)
    for c in data["summary"]:  # envelope-feasible ⊆ velocity+power
        assert c["n_envelope"] <= c["n_velocity_power"] <= c["n"] == k
    assert all(r["envelope_ok"] != "True" or r["velocity_power_ok"] == "True" for r in rows)
    assert (payload_dir / "train050pct" / "s0" / "zeroshot" / "eval_115pct.json").exists()


def test_gaits_collects_every_sub_run_and_matches_the_paper_layout(cli, tmp_path, ablation_dir, payload_dir):
    out = tmp_path / "gaits"
    res = _smoke(cli, "gaits", out, "--include", str(ablation_dir), "--include", str(payload_dir))
    assert res.exit_code == 0, res.output
    table, rows, data = _assert_outputs(out, "gaits")
    # the gait test's own settings, 3 syntheses × K=4 variants, 3 Go2+own-motor baselines (+ any (c)),
    # 3 training payloads × 4 variants
    n_c = sum(r["method"] == "go2_glamdring_motor" and r["status"] != "n/a"
              for r in json.loads((ablation_dir / "ablation.json").read_text())["records"])
    n_sweep = sum(GAIT_SWEEP_K if s.links is None else 1 for s in GAIT_SWEEP)
    assert len(rows) == n_sweep + 12 + 3 + n_c + 12
    assert [r["setting"] for r in data["sweep"]] == sorted(s.name for s in GAIT_SWEEP)
    test = [d for d in data["designs"] if d["source"] == "gait test"]
    assert {d["init_gait"] for d in test} == {"trot", "random", "pace", "bound"}
    for d in test:  # each design's distance to its own start pattern, in the classifier's norm
        start = np.asarray(d["start_phases"])
        assert d["start_distance"] == pytest.approx(
            float(np.linalg.norm(circular_differences(np.asarray(d["relative_phases"]), start))))
        if d["init_gait"] != "random":
            assert tuple(start) == CANONICAL_GAITS[d["init_gait"]]
    assert "## The gait test" in table and "| random_s0 |" in table
    assert data["random_baseline"] == pytest.approx(random_baseline_distance(100_000, 0))
    assert f"{data['random_baseline']:.4f}" in table
    for g in ("Walk", "Trot", "Pace", "Bound"):
        for kind in ("B", "W"):
            assert table.count(f"| {g} {kind} | ours |") == 2  # feasible table and pre-filter table
            assert table.count(f"| {g} {kind} | paper |") == 1
    for r in rows:  # each row's label is the classifier's verdict on its phase row
        phases = [float(x) for x in r["phases"].split()]
        assert classify(phases).gait == r["gait"]
    for *_rest, dist, _phases in PAPER_GAITS:
        assert f"{dist:.4f}" in table


def test_gaits_refuses_to_overwrite_another_experiment(cli, ablation_dir):
    res = _smoke(cli, "gaits", ablation_dir)
    assert res.exit_code == 2 and "--include" in res.output and "ablation" in res.output


def test_unknown_experiment_and_misused_include(cli, tmp_path):
    assert cli(["experiment", "nope"]).exit_code == 2
    res = _smoke(cli, "payload", tmp_path / "p", "--include", str(tmp_path))
    assert res.exit_code == 2 and "--include" in res.output
    res = _smoke(cli, "ablation", tmp_path / "a", "--k", "8")
    assert res.exit_code == 2 and "--k" in res.output
    res = _smoke(cli, "payload", tmp_path / "p", "--k", "0")
    assert res.exit_code == 2 and "--k" in res.output


def test_payload_k_is_the_number_of_variants_per_cell(cli, tmp_path):
    """``--k K`` without ``--seeds`` is the paper's layout: one sub-run of K variants per training payload, so each
    (training, evaluation) cell counts K designs."""
    out = tmp_path / "pk"
    res = cli(["experiment", "payload", "--preset", "smoke", "--k", "8", "--out", str(out), "--workers", "1",
               "--quiet"])
    assert res.exit_code == 0, res.output
    data = json.loads((out / "payload.json").read_text())
    assert data["options"]["k"] == 8 and data["options"]["seeds"] == 1
    assert {c["n"] for c in data["summary"]} == {8}
    assert all({"n_velocity_power", "n_envelope"} <= set(c) for c in data["summary"])
    assert (out / "payload.png").read_bytes()[:8] == PNG_MAGIC


class _ElsewhereExecutor:
    """Runs each task as a worker on another machine would: pickled, and with the experiment's ``--out`` directory
    out of sight (renamed away) while it runs, so a task that reads or writes the run directory fails."""

    name = "elsewhere"
    ships_results = True
    threads_per_task = None

    def __init__(self, hidden: Path) -> None:
        self.hidden, self.tasks = hidden, 0

    def map(self, fn, items, on_result=None, on_progress=None):
        import pickle

        values = []
        for i, item in enumerate(items):
            task, arg = pickle.loads(pickle.dumps((fn, item)))
            away = self.hidden.with_name(self.hidden.name + ".away")
            self.hidden.rename(away)
            try:
                value = pickle.loads(pickle.dumps(task(arg)))
            finally:
                away.rename(self.hidden)
            self.tasks += 1
            if on_result is not None:
                on_result(i, value)
            values.append(value)
        return values


def test_the_payload_experiment_runs_on_workers_that_do_not_see_the_run_directory(tmp_path, monkeypatch):
    """Group trainings and zero-shot evaluations travel as self-contained tasks and come back to the driver, which
    writes them: the experiment runs on a cluster without a shared filesystem, as ``run`` does."""
    from glamdring_core.experiments import common
    from glamdring_core.experiments import payload as payload_mod

    out = tmp_path / "pay"
    executor = _ElsewhereExecutor(out)
    for module in (common, payload_mod):
        monkeypatch.setattr(module, "executor_for", lambda opts: executor)
    res = payload_mod.run_payload(ExperimentOptions(out=out, preset="smoke", seeds=1, workers=1))
    n_train, n_eval = len(TRAIN_PAYLOAD_FRACTIONS), len(EVAL_PAYLOAD_FRACTIONS)
    assert executor.tasks == n_train + n_train * (n_eval - 1)  # one group per training; the own payload is not re-run
    assert len(res.data["summary"]) == n_train * n_eval
    for f in ("000", "025", "050"):
        assert (out / f"train{f}pct" / "s0" / "groups" / "g00" / "policy.safetensors").exists()
        assert (out / f"train{f}pct" / "s0" / "zeroshot" / "eval_115pct.json").exists()
