"""End-to-end synthesis at the smoke budget: the bundle, resume after SIGKILL, executors, safe loading."""

from __future__ import annotations

import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from glamdring_core.pipeline.bundle_writer import BUNDLE_FILES
from glamdring_core.spec.loader import bundled_spec
from tests.helpers import PERMISSIVE, exit_matches_status, stable_result


def _spec(tmp_path: Path, k: int = 4, seed: int = 0) -> Path:
    p = tmp_path / f"permissive_k{k}_s{seed}.toml"
    p.write_text(PERMISSIVE.format(k=k, seed=seed))
    return p







@pytest.mark.timeout(300)
def test_default_spec_smoke_run_gives_a_complete_bundle(cli, tmp_path):
    out = tmp_path / "smoke"
    res = cli(["run", str(bundled_spec("default")), "--preset", "smoke", "--out", str(out), "--workers", "1", "--quiet"])
    # the default task at the smoke budget: feasible or not is an RL result, so the exit code must match the status
    result = exit_matches_status(res.exit_code, out)
    assert result["status"] in ("feasible", "infeasible")
    assert {"status", "spec", "design", "metrics", "gait", "variants"} <= set(result)
    assert len(result["variants"]) == 4
    for v in result["variants"]:
        assert {"link_lengths", "group", "metrics", "envelope_points", "feasible", "reasons"} <= set(v)
        assert set(v["envelope_points"]) == {"hip_roll", "hip_pitch", "knee"}
        assert v["feasible"] == (not v["reasons"])
    if result["status"] == "infeasible":
        assert res.exit_code == 3 and "INFEASIBLE" in res.output and result["reasons"]
    for name in ("variants.png", "envelopes.png", "report.md"):
        assert (out / name).stat().st_size > 0


def test_result_records_provenance(feasible_bundle):
    result = json.loads((feasible_bundle / "result.json").read_text())
    pv = result["provenance"]
    assert {"glamdring", "mujoco", "torch", "stable_baselines3", "numpy"} <= {k for k, v in pv["versions"].items() if v}
    assert pv["cpu_count"] >= 1 and pv["wall_seconds"] == result["wall_seconds"] and pv["python"]
    assert "## Provenance" in (feasible_bundle / "report.md").read_text()


def test_feasible_bundle_files_and_keys(feasible_bundle):
    result = json.loads((feasible_bundle / "result.json").read_text())
    assert result["status"] == "feasible"
    for name in BUNDLE_FILES:
        assert (feasible_bundle / name).stat().st_size > 0, name
    d = result["design"]
    assert set(d["link_lengths"]) == {"upper", "lower"} and set(d["actuators"]) == {"hip_roll", "hip_pitch", "knee"}
    assert {"omega", "mu", "phi", "s", "b"} <= set(d["cpg"])
    assert {"velocity", "cot", "max_actuator_power", "payload_margin", "total_mass"} <= set(result["metrics"])
    assert {"phases", "nearest", "distance"} <= set(result["gait"])
    assert "Design" in (feasible_bundle / "report.md").read_text()


def test_onnx_reproduces_sb3_actions(feasible_bundle):
    from glamdring_core.bundle.onnx_actor import onnx_actions
    from glamdring_core.training.group_training import load_policy

    policy, meta = load_policy(feasible_bundle)
    obs = np.random.default_rng(0).normal(size=(64, meta["obs_dim"])).astype(np.float32)
    sb3, _ = policy.predict(obs, deterministic=True)
    np.testing.assert_allclose(onnx_actions(feasible_bundle / "policy.onnx", obs), sb3, atol=1e-5)


@pytest.mark.parametrize("backend", ["mujoco", "pybullet"])
def test_evaluate_bundle_in_either_engine(cli, feasible_bundle, backend):
    res = cli(["evaluate", str(feasible_bundle), "--backend", backend, "--seconds", "2", "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert {"velocity", "cot", "max_actuator_power", "payload_margin", "total_mass"} <= set(data["metrics"])


def test_evaluate_with_payload_changes_mass(cli, feasible_bundle):
    res = cli(["evaluate", str(feasible_bundle), "--payload", "5", "--seconds", "1", "--json"])
    base = json.loads((feasible_bundle / "result.json").read_text())["metrics"]["total_mass"]
    assert json.loads(res.output)["metrics"]["total_mass"] == pytest.approx(base + 5.0)


class _Boom:
    def __reduce__(self):
        return (os.system, ("touch PWNED",))


def test_malicious_pickle_in_bundle_is_refused(cli, feasible_bundle, tmp_path):
    bad = tmp_path / "bad"
    bad.mkdir()
    for name in ("result.json", "policy.json"):
        (bad / name).write_bytes((feasible_bundle / name).read_bytes())
    (bad / "policy.safetensors").write_bytes(pickle.dumps(_Boom()))
    res = cli(["evaluate", str(bad), "--seconds", "1"])
    assert res.exit_code == 2
    assert "refusing to load a pickle" in res.output and "policy.safetensors" in res.output
    assert not (Path.cwd() / "PWNED").exists() and not (bad / "PWNED").exists()


def test_corrupt_result_file_named_not_traceback(cli, feasible_bundle, tmp_path):
    bad = tmp_path / "corrupt"
    bad.mkdir()
    (bad / "result.json").write_text((feasible_bundle / "result.json").read_text()[:100])
    for cmd in (["evaluate", str(bad)], ["report", str(bad)]):
        res = cli(cmd)
        assert res.exit_code == 2 and "result.json" in res.output and "Traceback" not in res.output


def _copy(bundle: Path, tmp_path: Path) -> Path:
    """A private copy of a shared bundle (file times kept), for a test that deletes, rewrites or resumes."""
    return Path(shutil.copytree(bundle, tmp_path / "bundle"))


def test_report_regenerates(cli, feasible_bundle, tmp_path):
    bundle = _copy(feasible_bundle, tmp_path)
    (bundle / "report.md").unlink()
    res = cli(["report", str(bundle)])
    assert res.exit_code == 0 and (bundle / "report.md").exists()
    assert (bundle / "report.md").read_text() == (feasible_bundle / "report.md").read_text()


def test_rerun_with_same_out_resumes_and_matches(cli, feasible_bundle, tmp_path):
    bundle = _copy(feasible_bundle, tmp_path)
    before = json.loads((bundle / "result.json").read_text())
    spec = tmp_path / "same.toml"
    spec.write_text(PERMISSIVE.format(k=4, seed=0))
    trained = {p: p.stat().st_mtime_ns for p in bundle.glob("groups/*/policy.safetensors")}
    res = cli(["run", str(spec), "--out", str(bundle), "--workers", "1", "--quiet"])
    assert res.exit_code == 0
    assert trained and {p: p.stat().st_mtime_ns for p in trained} == trained  # no group was retrained
    assert stable_result(json.loads((bundle / "result.json").read_text())) == stable_result(before)


def test_resume_after_sigkill_reproduces_uninterrupted_run(cli, tmp_path):
    spec = _spec(tmp_path, k=8, seed=1)
    ref, killed = tmp_path / "ref", tmp_path / "killed"
    assert cli(["run", str(spec), "--out", str(ref), "--workers", "1", "--quiet"]).exit_code == 0  # every body passes
    cmd = [sys.executable, "-m", "glamdring_core.cli", "run", str(spec), "--out", str(killed), "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        first_group = killed / "groups" / "g00" / "evaluation.json"
        while not first_group.exists() and proc.poll() is None:  # bounded by the suite's timeout, not a wall clock
            time.sleep(0.05)
        assert first_group.exists(), "first group never finished"
    finally:  # SIGKILL mid-run is the case under test; on a failure above it also ends the run, never leaked
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert not (killed / "result.json").exists()
    res = cli(["run", str(spec), "--out", str(killed), "--workers", "1", "--quiet"])
    assert res.exit_code == 0, res.output
    assert stable_result(json.loads((killed / "result.json").read_text())) == stable_result(json.loads((ref / "result.json").read_text()))


def test_ray_executor_matches_local(cli, tmp_path):
    pytest.importorskip("ray")
    spec = _spec(tmp_path, k=8, seed=2)
    local, remote = tmp_path / "local", tmp_path / "ray"
    assert cli(["run", str(spec), "--out", str(local), "--workers", "2", "--quiet"]).exit_code == 0  # every body passes
    assert cli(["run", str(spec), "--out", str(remote), "--executor", "ray", "--workers", "2", "--quiet"]).exit_code == 0
    assert stable_result(json.loads((remote / "result.json").read_text())) == stable_result(json.loads((local / "result.json").read_text()))


def test_other_spec_in_same_out_is_refused(cli, feasible_bundle, tmp_path):
    import shutil

    other = tmp_path / "run"
    shutil.copytree(feasible_bundle, other)  # the refusal takes the run directory's lock: not the shared bundle's
    res = cli(["run", str(bundled_spec("default")), "--preset", "smoke", "--out", str(other), "--quiet"])
    assert res.exit_code == 2 and "different spec" in res.output and "spec.task.v_min" in res.output


def test_empty_design_space_is_an_infeasible_answer(cli, tmp_path):
    spec = tmp_path / "heavy.toml"
    spec.write_text('[task]\npayload = 200.0\n[body]\nmass = 300.0\nnominal_mass = 400.0\n[training]\npreset = "smoke"\n')
    out = tmp_path / "run"
    res = cli(["run", str(spec), "--out", str(out), "--quiet"])
    assert res.exit_code == 3 and "empty link-length design space" in res.output
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "infeasible" and result["variants"] == [] and "RobStride 04" in result["reasons"][0]
    assert (out / "report.md").exists()


def test_reselect_orders_candidates_by_their_as_built_objective(monkeypatch):
    """``[search] reselect``: the candidates feasible with their assigned motors come first, best as-built CoT first;
    the ones infeasible as built follow in their training-time order."""
    from types import SimpleNamespace

    from glamdring_core.evaluation.rollouts import VariantMetrics
    from glamdring_core.pipeline import synthesis

    cots = {0: 1.3, 1: 4.4, 2: 0.9, 3: 1.1}  # as-built CoT per variant; variant 3 over the power budget as built

    def fake_zero_shot(ctx, rank, variant, acts, bounds):
        power = 120.0 if variant.index == 3 else 40.0
        m = VariantMetrics(velocity=0.8, upright=True, upright_fraction=1.0, first_fall_time=None,
                           actuator_power=(power,) * 12, max_actuator_power=power, total_power=12 * power,
                           cot=cots[variant.index], total_mass=20.0, operating_points={}, cpg={}, phases=[0.0] * 4,
                           seconds=10.0)
        return None, m

    monkeypatch.setattr(synthesis, "zero_shot", fake_zero_shot)
    monkeypatch.setattr(synthesis, "check_with_actuators",
                        lambda m, acts, v_min, v_max, p_max, margin: (m.max_actuator_power <= p_max, []))
    monkeypatch.setattr(synthesis, "score_with_actuators", lambda objective, m, acts, margin, v_min, v_max: m.cot)
    from glamdring_core.spec.loader import load_spec

    spec = load_spec(bundled_spec("default"))
    catalog = SimpleNamespace(get=lambda name: name)
    ctx = SimpleNamespace(spec=spec, catalog=catalog, margin=0.15)
    verdict = SimpleNamespace(assignment=SimpleNamespace(names=lambda: dict.fromkeys(("hip_roll", "hip_pitch", "knee"), "m")))
    variants = [SimpleNamespace(index=i) for i in range(4)]
    order = synthesis.stage_reselect(ctx, [3, 1, 0, 2], variants, [verdict] * 4, bounds=None)
    assert order == [2, 0, 1, 3]
