"""The prior (``glamdring pretrain``, ``--init``) and the design-space map (``glamdring map``)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from glamdring_core.spec.loader import bundled_spec, load_spec, override
from glamdring_core.training.prior import PRIOR_FILE, load_prior, resolve_init, round_bodies

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def tiny_prior(tmp_path_factory) -> Path:
    """A two-update pretrain (8192 env-steps): the whole pipeline, not a useful prior."""
    from click.testing import CliRunner

    from glamdring_core.cli import main

    out = tmp_path_factory.mktemp("prior") / "P"
    res = CliRunner().invoke(main, ["pretrain", "--out", str(out), "--steps", "8192", "--quiet", "--json",
                                    "--coverage-grid", "3", "--workers", "1"],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return out


def test_pretrain_writes_a_loadable_prior_with_its_ranges(tiny_prior, cli, tmp_path):
    record = json.loads((tiny_prior / PRIOR_FILE).read_text())
    assert record["steps"] == 8192 and record["seed"] == 0 and record["provenance"]["versions"]
    prior = load_prior(tiny_prior)
    r = prior.ranges
    assert r.upper[0] < r.upper[1] and r.payload == (0.0, pytest.approx(0.5 * 19.67))
    meta = json.loads((tiny_prior / "policy.json").read_text())
    assert meta["observation_bounds"] == [list(r.upper), list(r.lower)] and meta["num_timesteps"] == 8192
    assert len(json.loads((tiny_prior / "coverage" / "map.json").read_text())) == 9  # the coverage map, 3 × 3
    # a rerun into the same --out resumes (here: finds it finished) instead of training again; on a private copy,
    # since the rerun writes into its --out
    again = Path(shutil.copytree(tiny_prior, tmp_path / "P"))
    res = cli(["pretrain", "--out", str(again), "--steps", "8192", "--quiet", "--json"])
    assert res.exit_code == 0 and json.loads(res.stdout)["wall_seconds"] == record["wall_seconds"]
    # other settings into the same --out are refused
    assert cli(["pretrain", "--out", str(again), "--steps", "4096", "--quiet"]).exit_code == 2


def test_each_round_draws_new_bodies_and_payloads(tmp_path):
    from glamdring_core.pipeline.context import Context, robot_for, tuned_variant
    from glamdring_robot_quadruped.morphology import Morphology

    spec = load_spec(bundled_spec("default"))
    ctx = Context.create(spec, tmp_path)
    from glamdring_robot_quadruped.description import nominal_actuators
    from glamdring_robot_quadruped.morphology import compute_link_bounds

    box = compute_link_bounds(ctx.body, ctx.catalog, 0.0)
    (a, pa), (b, pb) = round_bodies(spec, box, 8, 0, 0), round_bodies(spec, box, 8, 0, 1)
    assert [r.l_upper for r in a] != [r.l_upper for r in b] and pa != pb
    assert all(0.0 <= p <= 0.5 * 19.67 for p in pa + pb)
    assert round_bodies(spec, box, 8, 0, 1)[1] == pb  # deterministic per (seed, round)
    # each body is exactly the robot synthesis would build for that variant and payload
    r0, p0 = b[0], pb[0]
    v = tuned_variant(ctx, 0, Morphology(r0.l_upper, r0.l_lower), 0, nominal_actuators("default"), p0)
    same = robot_for(ctx, v, payload=p0)
    assert same.kp == r0.kp and same.stance == r0.stance and same.total_mass == r0.total_mass


def test_init_resolves_prior_scratch_and_incompatible_specs(tiny_prior):
    from glamdring_robot_quadruped.morphology import LinkBounds

    spec = override(load_spec(bundled_spec("default")), init=str(tiny_prior))
    box = LinkBounds(load_prior(tiny_prior).ranges.upper, load_prior(tiny_prior).ranges.lower)
    assert resolve_init(spec, box).mode == "prior"
    assert resolve_init(override(spec, init="scratch"), box).mode == "scratch"
    paper = override(spec, preset="paper")  # increment action mode: not what the prior was trained with
    from glamdring_core.base.errors import GlamdringError

    with pytest.raises(GlamdringError, match="action_mode"):
        resolve_init(paper, box)
    wide = LinkBounds((0.05, 0.9), (0.05, 0.9))
    with pytest.raises(GlamdringError, match="outside the prior"):
        resolve_init(spec, wide)


@pytest.mark.timeout(600)
def test_run_accepts_a_pretrain_output_and_records_the_init(tiny_prior, cli, tmp_path):
    from tests.helpers import PERMISSIVE

    spec = tmp_path / "spec.toml"
    spec.write_text(PERMISSIVE.format(k=4, seed=0))
    out = tmp_path / "R"
    res = cli(["run", str(spec), "--init", str(tiny_prior), "--out", str(out), "--workers", "1", "--quiet"])
    assert res.exit_code == 0, res.output  # the permissive spec: every body passes
    result = json.loads((out / "result.json").read_text())
    assert result["init"]["mode"] == "prior" and result["spec"]["training"]["init"] == str(tiny_prior)
    meta = json.loads((out / "groups" / "g00" / "policy.json").read_text())
    assert meta["init"] == str(tiny_prior) and meta["observation_bounds"][0] == list(load_prior(tiny_prior).ranges.upper)
    assert "initial policy: **prior**" in (out / "report.md").read_text()


def test_an_incompatible_pretrain_output_is_a_clean_error(tiny_prior, cli, tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text('[training]\npreset = "paper"\n')
    res = cli(["run", str(spec), "--init", str(tiny_prior), "--out", str(tmp_path / "R"), "--quiet"])
    assert res.exit_code == 2 and "action_mode" in res.stderr


@pytest.mark.timeout(600)
def test_map_evaluates_every_admissible_cell(tiny_prior, cli, tmp_path):
    out = tmp_path / "M"
    res = cli(["map", str(REPO / "specs" / "default.toml"), "--grid", "4", "--policy", str(tiny_prior),
               "--out", str(out), "--workers", "1", "--json"])
    assert res.exit_code == 0, res.output
    cells = json.loads((out / "map.json").read_text())
    assert len(cells) == 16 and (out / "map.png").stat().st_size > 10_000
    for c in cells:
        assert {"upper", "lower", "velocity", "max_actuator_power", "upright", "feasible"} <= set(c)
        assert c["admissible"] == (c["velocity"] is not None)
        assert not c["feasible"] or (0.3 <= c["velocity"] <= 2.0 and c["upright"])
    assert any(c["admissible"] for c in cells)


def test_map_overlays_a_run(feasible_bundle, cli, tmp_path):
    out = tmp_path / "M"
    spec = tmp_path / "spec.toml"
    from tests.helpers import PERMISSIVE

    spec.write_text(PERMISSIVE.format(k=4, seed=0))
    res = cli(["map", str(spec), "--grid", "3", "--policy", str(feasible_bundle), "--out", str(out), "--workers", "1"])
    assert res.exit_code == 0, res.output
    info = json.loads((out / "map_info.json").read_text())
    assert len(info["overlay"]["variants"]) == 4 and info["overlay"]["selected"] is not None


def test_validate_rejects_an_init_that_is_not_a_pretrain_output(cli, tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text('[training]\ninit = "nowhere"\n')
    res = cli(["validate", str(spec)])
    assert res.exit_code == 2 and "training.init" in res.stderr and "nowhere" in res.stderr
