"""Cross-engine regression: the same variant under the same open-loop CPG command agrees in MuJoCo and PyBullet.

Pinned tolerances (glamdring_core.verify.open_loop_crosscheck.TOLERANCES, measured on seven sampled variants, docs/simulators.md):
standing height ±5 %, mean forward velocity ±0.10 m/s, mean per-actuator power ±35 %.
"""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from glamdring_core.cli import main
from glamdring_core.spec.loader import bundled_spec
from glamdring_core.verify.open_loop_crosscheck import TOLERANCES, crosscheck
from glamdring_robot_quadruped.description import build_robot


@pytest.mark.parametrize("legs", [(0.16, 0.18), (0.3, 0.3), (0.54, 0.5)])
def test_engines_agree_within_pinned_tolerances(legs):
    r = crosscheck(build_robot(legs), seconds=5.0)
    mj, pb = r["mujoco"], r["pybullet"]
    assert not mj["fell"] and not pb["fell"]
    assert abs(mj["standing_height"] - pb["standing_height"]) <= TOLERANCES["standing_height"] * mj["standing_height"]
    assert abs(mj["velocity"] - pb["velocity"]) <= TOLERANCES["velocity"]
    assert abs(mj["mean_actuator_power"] - pb["mean_actuator_power"]) <= TOLERANCES["mean_actuator_power"] * mj["mean_actuator_power"]
    assert mj["velocity"] > 0 and pb["velocity"] > 0  # both walk forward
    assert r["ok"] is True


def test_crosscheck_cli_json():
    res = CliRunner().invoke(main, ["crosscheck", str(bundled_spec("default")), "--upper", "0.3", "--lower", "0.3",
                                    "--seconds", "3", "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    for engine in ("mujoco", "pybullet"):
        assert {"standing_height", "velocity", "mean_actuator_power"} <= set(data[engine])
    assert set(data["tolerances"]) == {"standing_height", "velocity", "mean_actuator_power"}
    assert isinstance(data["ok"], bool)


def test_crosscheck_of_a_bundle_holds_the_engines_to_one_verdict(cli, feasible_bundle):
    """``glamdring crosscheck DIR``: the smoke bundle's design and policy in both engines, side by side — the same
    verdict (the pipeline chose it for holding in both, ``[task] engines``), velocity, CoT and peak power within the
    documented tolerances, and the simulated payload margin's gap reported against its tolerance (a fall threshold,
    which the two contact models put in different places: docs/simulators.md)."""
    import json

    from glamdring_core.verify.policy_crosscheck import BUNDLE_TOLERANCES, ENGINES

    res = cli(["crosscheck", str(feasible_bundle), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    for engine in ENGINES:
        for key in ("velocity", "cot", "payload_margin_sim", "payload_margin", "feasible", "reasons"):
            assert key in data[engine], (engine, key)
        assert data[engine]["payload_margin_search"]["evaluations"] > 0
    for key in ("velocity", "cot", "max_actuator_power"):
        assert data["gaps"][key] is not None and data["gaps"][key] <= BUNDLE_TOLERANCES[key], (key, data["gaps"][key])
    assert data["verdicts_agree"] and data["mujoco"]["feasible"], (data["mujoco"]["reasons"], data["pybullet"]["reasons"])
    result = json.loads((feasible_bundle / "result.json").read_text())
    assert result["engines"]["agree"] and result["engines"]["pybullet"]["feasible"]
    assert data["pybullet"]["velocity"] == pytest.approx(result["engines"]["pybullet"]["velocity"], rel=0.03)
    gap = data["gaps"]["payload_margin_sim"]
    assert gap is not None and data["within_tolerance"]["payload_margin_sim"] == (gap <= BUNDLE_TOLERANCES[
        "payload_margin_sim"])
    assert cli(["crosscheck", str(feasible_bundle.parent / "nope.toml")]).exit_code == 2
