"""One verdict across engines: ``[task] engines``, the engine gate's choice and its record in ``result.json``."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from glamdring_core.base.errors import SpecError
from glamdring_core.spec.loader import spec_from_dict
from glamdring_core.verify.engines import VELOCITY_TOLERANCE, EngineGate, choose, velocity_gap


class _Gate:
    """Accepts the designs whose variant is in ``ok`` and records what it was asked."""

    def __init__(self, ok: set[int]):
        self.ok, self.asked = ok, []

    def accepts(self, rf) -> bool:
        self.asked.append(rf.variant)
        return rf.variant in self.ok


def _designs(*feasible: bool) -> list[SimpleNamespace]:
    return [SimpleNamespace(variant=i, feasible=f) for i, f in enumerate(feasible)]


def test_the_first_design_that_holds_in_every_engine_is_chosen():
    best_first = _designs(True, True, True)
    engines = _Gate({1, 2})
    assert choose(best_first, None, engines).variant == 1 and engines.asked == [0, 1]


def test_without_one_that_holds_everywhere_the_run_engine_best_is_shipped_and_flagged():
    assert choose(_designs(False, True, True), None, _Gate(set())).variant == 1


def test_the_robustness_gate_comes_first_and_infeasible_designs_are_never_chosen():
    robust, engines = _Gate({2}), _Gate({0, 1, 2})
    assert choose(_designs(False, True, True), robust, engines).variant == 2
    assert robust.asked == [1, 2] and engines.asked == [2]
    assert choose(_designs(False, False), None, _Gate({0, 1})) is None


def test_one_engine_turns_the_gate_off():
    ctx = SimpleNamespace(backend="mujoco")
    gate = EngineGate(ctx, ("mujoco",))
    assert not gate.active and gate.record(None) is None
    assert gate.accepts(SimpleNamespace(feasible=True)) and not gate.accepts(SimpleNamespace(feasible=False))
    assert EngineGate(SimpleNamespace(backend="pybullet"), ("mujoco", "pybullet")).others == ("mujoco",)


def test_velocity_gap():
    assert velocity_gap(1.0, 0.9) == pytest.approx(0.1)
    assert velocity_gap(0.0, 0.0) == 0.0 and velocity_gap(0.0, 0.1) == float("inf")


@pytest.mark.parametrize(("engines", "problem"), [
    (["mujoco", "bullet"], "unknown simulator 'bullet'"),
    ([], "out of range"),
    (["mujoco", "mujoco"], "out of range"),
    ("mujoco", "expected a list of strings"),
])
def test_bad_engines_are_refused_with_the_field(engines, problem):
    with pytest.raises(SpecError) as info:
        spec_from_dict({"task": {"engines": engines}}, "spec.toml")
    assert info.value.field == "task.engines" and problem in str(info.value)


def test_bad_engines_exit_2_naming_the_file_and_field(cli, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('[task]\nengines = ["mujoco", "physx"]\n')
    res = cli(["validate", str(spec)])
    assert res.exit_code == 2 and "task.engines" in res.output and "s.toml" in res.output
    assert "pybullet" in res.output  # the allowed values are listed


def test_the_chosen_design_is_judged_in_both_engines(screened_run: Path, cli):
    """The screened smoke run's ``engines`` record agrees with ``glamdring evaluate --backend pybullet``."""
    result = json.loads((screened_run / "result.json").read_text())
    engines = result["engines"]
    assert engines["required"] == ["mujoco", "pybullet"] and engines["velocity_tolerance"] == VELOCITY_TOLERANCE
    mj, pb = engines["mujoco"], engines["pybullet"]
    assert mj["velocity"] == pytest.approx(result["metrics"]["velocity"])
    assert mj["cot"] == pytest.approx(result["metrics"]["cot"])
    assert {"velocity", "cot", "feasible", "velocity_gap", "reasons"} <= set(pb)
    assert engines["agree"] == (pb["feasible"] and pb["velocity_gap"] <= VELOCITY_TOLERANCE)
    assert pb["velocity_gap"] == pytest.approx(velocity_gap(mj["velocity"], pb["velocity"]))
    assert result["design"]["variant"] in [c["design"]["variant"] for c in engines["checked"]]
    assert (screened_run / "engines.json").exists()
    res = cli(["evaluate", str(screened_run), "--backend", "pybullet", "--json"])
    assert res.exit_code == 0, res.output
    evaluated = json.loads(res.output)["metrics"]
    assert evaluated["velocity"] == pytest.approx(pb["velocity"], rel=0.03)  # the bundle's ONNX policy, seed 0
    assert "the same policy in pybullet (task.engines)" in (screened_run / "report.md").read_text()
