"""The learning issue's bar, measured as a new user would: the README's main job (quick preset, default spec) must
find a walking, feasible design. Minutes of training on 2 cores, so marked ``slow`` (not run in CI); run with
``python -m pytest -q -m slow tests/test_quality.py``. docs/results.md records what it measured."""

from __future__ import annotations

import json

import pytest

from glamdring_core.spec.loader import bundled_spec


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_readme_main_job_finds_a_walking_feasible_design(cli, tmp_path):
    out = tmp_path / "D0"
    res = cli(["run", str(bundled_spec("default")), "--out", str(out), "--seed", "0", "--quiet"])
    assert res.exit_code == 0, res.output
    result = json.loads((out / "result.json").read_text())
    variants = result["variants"]
    assert sum(v["feasible"] for v in variants) >= len(variants) // 2
    upright = [v["metrics"]["velocity"] for v in variants if v["metrics"]["upright"]]
    assert len(upright) >= 0.75 * len(variants) and max(upright) >= 0.6
    for group in result["training"]:
        assert group["fall_fraction_last20"] <= 0.3, group
