"""``--pipeline paper`` / ``[search] pipeline = "paper"``: Algorithm 1 as written, one switch away, and what still
differs from the paper recorded in ``result.json``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from glamdring_core.actuators import assign, load_catalog
from glamdring_core.base.errors import SpecError
from glamdring_core.evaluation.rollouts import VariantMetrics
from glamdring_core.judge.feasibility import check_variant, joint_points
from glamdring_core.spec.loader import bundled_spec, load_spec, override, spec_from_dict
from glamdring_core.spec.pipeline import PAPER_SEARCH, PAPER_TRAINING
from glamdring_core.spec.resolved import spec_to_toml_dict
from glamdring_robot_quadruped.constants import JOINT_TYPES

ROOT = Path(__file__).resolve().parents[1]


def test_the_switch_fixes_the_paper_s_settings_and_round_trips():
    spec = override(load_spec(bundled_spec("default")), pipeline="paper", preset="quick", k=8)
    assert spec.search.paper and spec.screen == 0 and spec.k == 8
    assert {k: getattr(spec.search, k) for k in PAPER_SEARCH} == PAPER_SEARCH
    cfg = spec.training_config
    assert cfg.action_mode == "increment" and spec.training.init == "scratch"
    assert {k: getattr(cfg, k) for k in PAPER_TRAINING} == PAPER_TRAINING
    d = spec.to_dict()
    assert d["search"]["pipeline"] == "paper" and d["training"]["action_mode"] == "increment"
    assert spec_from_dict(spec_to_toml_dict(spec), spec.source) == spec
    # glamdring's own pipeline leaves its resolved spec as it was: no pipeline key
    assert "pipeline" not in load_spec(bundled_spec("default")).to_dict()["search"]


@pytest.mark.parametrize(("table", "key", "value"), [
    ("search", "screen", 256), ("search", "replicas", 2), ("search", "assignment", "objective"),
    ("training", "init", "prior"), ("task", "robustness", 0.9),
])
def test_a_spec_that_contradicts_the_paper_s_pipeline_is_refused(table, key, value):
    data = {"search": {"pipeline": "paper"}, table: {key: value}} if table != "search" else {
        "search": {"pipeline": "paper", key: value}}
    with pytest.raises(SpecError) as info:
        spec_from_dict(data, "paper.toml")
    assert info.value.field == f"{table}.{key}" and "paper" in str(info.value)
    with pytest.raises(SpecError) as info:
        spec_from_dict({"search": {"pipeline": "paper"}, "training": {"overrides": {"action_mode": "target"}}}, "p.toml")
    assert info.value.field == "training.overrides.action_mode"


def test_an_explicit_exploration_schedule_is_kept_and_listed_as_a_departure():
    spec = spec_from_dict({"search": {"pipeline": "paper"},
                           "training": {"preset": "quick", "overrides": {"anneal_after": 0.6, "lr_final_fraction": 0.1}}},
                          "p.toml")
    cfg = spec.training_config
    assert cfg.action_mode == "increment" and cfg.anneal_after == 0.6 and cfg.lr_final_fraction == 0.1
    assert cfg.log_std_init == PAPER_TRAINING["log_std_init"]
    from glamdring_core.spec.pipeline import paper_departures

    listed = {d["what"]: d for d in paper_departures(spec, "mujoco")}
    assert listed["training.overrides.anneal_after"]["ours"] == "0.6"
    assert "training.overrides.log_std_init" not in listed


def test_the_paper_pipeline_runs_and_records_its_departures(cli, tmp_path):
    out = tmp_path / "P0"
    res = cli(["run", "default", "--pipeline", "paper", "--preset", "smoke", "--k", "4", "--seed", "0",
               "--out", str(out), "--quiet", "--workers", "1"])
    assert res.exit_code in (0, 3), res.output
    result = json.loads((out / "result.json").read_text())
    assert result["pipeline"]["mode"] == "paper"
    deps = result["pipeline"]["departures"]
    assert {"simulator", "power", "reward", "budget", "K"} <= {d["what"] for d in deps}
    for d in deps:
        assert set(d) == {"what", "paper", "ours", "docs"} and (ROOT / d["docs"]).is_file()
    assert result["spec"]["training"]["action_mode"] == "increment" and result["spec"]["training"]["init"] == "scratch"
    assert result["spec"]["search"]["screen"] == 0 and result["screen"] is None and "engines" not in result
    # the cheapest covering motors, judged on peaks alone (no thermal check)
    catalog = load_catalog("default")
    for row in result["variants"]:
        m = VariantMetrics.from_dict(json.loads((out / "evaluations.json").read_text())[row["index"]])
        expected = assign({j: joint_points(m, j) for j in JOINT_TYPES}, catalog, 0.15, None).actuators
        assert row["actuators"] == expected
        assert not any("overheats" in r or "continuously" in r for r in row["reasons"])
    # without the thermal check a continuous torque no motor carries no longer decides: RMS 200 N·m on every joint
    first = json.loads((out / "evaluations.json").read_text())[0]
    hot = VariantMetrics.from_dict({**first, "joint_stats": {**first["joint_stats"], "tau_sq": [200.0**2] * 12}})
    with_thermal = check_variant(hot, 0.0, 10.0, 1e4, catalog, 0.15)
    assert not with_thermal.feasible and any(r.check == "thermal" for r in with_thermal.reasons)
    without = check_variant(hot, 0.0, 10.0, 1e4, catalog, 0.15, thermal=False)
    assert not any(r.check == "thermal" for r in without.reasons)


def test_init_other_than_scratch_with_the_paper_pipeline_is_a_usage_error(cli):
    res = cli(["run", "default", "--pipeline", "paper", "--init", "prior", "--preset", "smoke"])
    assert res.exit_code == 2 and "from scratch" in res.output
