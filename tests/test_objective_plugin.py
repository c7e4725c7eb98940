"""The example third-party objective ``speed_per_cost``: registered through an entry point, selectable from the CLI,
it ranks a real smoke synthesis and is recorded in result.json."""

from __future__ import annotations

from pathlib import Path

import pytest

from glamdring_core.spec.loader import bundled_spec
from glamdring_core.verify import plugin_contracts
from tests.helpers import exit_matches_status

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "plugins" / "glamdring-speed-per-cost"


def test_example_objective_passes_the_contract_and_scores_speed_per_kusd(extra_entry_points):
    regs = extra_entry_points("speed_per_cost", "glamdring_speed_per_cost", str(EXAMPLE))
    obj = regs["objective"].get("speed_per_cost")
    plugin_contracts.check_objective(obj)
    assert obj.score({"velocity": 0.6, "upright": True, "motor_cost": 1200.0}) == pytest.approx(0.5)
    assert obj.score({"velocity": 0.6, "upright": True, "motor_cost": None}) is None
    assert obj.score({"velocity": 0.6, "upright": False, "motor_cost": 1200.0}) is None


@pytest.mark.timeout(300)
def test_smoke_synthesis_ranked_by_the_example_objective(extra_entry_points, cli, tmp_path):
    extra_entry_points("speed_per_cost", "glamdring_speed_per_cost", str(EXAMPLE))
    listed = cli(["plugins", "--json"])
    assert listed.exit_code == 0 and "speed_per_cost" in listed.output
    out = tmp_path / "D"
    res = cli(["run", str(bundled_spec("default")), "--preset", "smoke", "--objective", "speed_per_cost",
               "--out", str(out), "--workers", "1", "--quiet"])
    # the default task at the smoke budget: feasible or not is an RL result, so the exit code must match the status
    result = exit_matches_status(res.exit_code, out)
    assert result["objective"] == "speed_per_cost" and result["spec"]["task"]["objective"] == "speed_per_cost"
    ranked = sorted((v for v in result["variants"] if v["rank"] is not None), key=lambda v: v["rank"])
    assert [v["rank"] for v in ranked] == list(range(len(ranked)))
    assert all(v["feasible"] for v in ranked)


def test_unknown_objective_or_controller_is_refused_naming_the_field_and_the_available_names(cli, tmp_path):
    for table, key in (("task", "objective"), ("controller", "name"), ("robot", "family")):
        spec = tmp_path / f"{table}.toml"
        spec.write_text(f'[{table}]\n{key} = "nope"\n')
        res = cli(["validate", str(spec)])
        assert res.exit_code == 2
        assert f"{table}.{key} = 'nope'" in res.output and "unknown" in res.output
    assert "cot, payload, speed" in cli(["validate", str(tmp_path / "task.toml")]).output
    assert "one of hopf" in cli(["validate", str(tmp_path / "controller.toml")]).output
    assert "quadruped" in cli(["validate", str(tmp_path / "robot.toml")]).output
    res = cli(["run", str(bundled_spec("default")), "--preset", "smoke", "--objective", "nope", "--out",
               str(tmp_path / "x")])
    assert res.exit_code == 2 and "task.objective = 'nope'" in res.output and not (tmp_path / "x").exists()
