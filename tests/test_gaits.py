"""Gait classification: the paper's Table "Best match converged phase patterns", conventions, baseline, CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from glamdring_core.base.errors import FieldError
from glamdring_core.cli.gait import gait as gait_cli
from glamdring_core.env.gaits import (
    CANONICAL_GAITS,
    GAIT_NAMES,
    canonical_phase_matrix,
    circular_differences,
    classify,
    gait_distances,
    phase_coherence,
    phase_row_from_matrix,
    random_baseline_distance,
    relative_phases,
    time_averaged_phase_matrix,
    wrap_phase,
)

# (gait, listed distance, listed φ_0j in rad) — the paper's Table tab:gait_examples
PAPER_TABLE = [
    ("walk", 0.0504, [0, -3.10, -1.51, 1.88]),
    ("walk", 0.1470, [0, -2.53, -1.51, 0.88]),
    ("trot", 0.0040, [0, -3.14, -3.14, 0.03]),
    ("trot", 0.1789, [0, -2.80, -2.69, 0.97]),
    ("pace", 0.0145, [0, -3.14, 0.09, 3.13]),
    ("pace", 0.1095, [0, -2.73, -0.53, 3.01]),
    ("bound", 0.0026, [0, 0.01, -3.14, 3.13]),
    ("bound", 0.1251, [0, -0.57, -3.14, 2.61]),
]
PHASE_ROUNDING = 0.005  # rad: the Table lists φ_0j to 2 decimals
DIST_ROUNDING = 0.00005  # cycles: the Table lists distances to 4 decimals


def _distance_interval(row, gait, half_width=PHASE_ROUNDING):
    """Exact [min, max] of the distance to ``gait`` over all φ_0j within ±half_width of the listed values."""
    g = np.array(CANONICAL_GAITS[gait])
    lo2 = hi2 = 0.0
    for j in range(1, 4):
        a = (row[j] - half_width) / (2 * math.pi)
        b = (row[j] + half_width) / (2 * math.pi)
        cands = [a, b] + [c for c in (g[j] + k * 0.5 for k in range(-3, 4)) if a <= c <= b]
        d = circular_differences(np.array(cands), g[j])
        lo2 += d.min() ** 2
        hi2 += d.max() ** 2
    return math.sqrt(lo2), math.sqrt(hi2)


@pytest.mark.parametrize("gait,listed,row", PAPER_TABLE)
def test_paper_table_distances_reproduced_within_rounding(gait, listed, row):
    match = classify(row)
    assert match.gait == gait
    lo, hi = _distance_interval(row, gait)
    assert lo - DIST_ROUNDING <= listed <= hi + DIST_ROUNDING, (listed, lo, hi, match.distance)
    assert match.distance == pytest.approx(listed, abs=0.0015)


def test_other_metrics_do_not_reproduce_the_table():
    """The Euclidean norm is the metric: L1 and max-norm miss several rows by far more than the rounding."""
    misses = {"l1": 0, "max": 0}
    for gait, listed, row in PAPER_TABLE:
        d = circular_differences(relative_phases(row), CANONICAL_GAITS[gait])
        misses["l1"] += abs(d.sum() - listed) > 0.003
        misses["max"] += abs(d.max() - listed) > 0.003
    assert misses["l1"] >= 4 and misses["max"] >= 4


def test_canonical_gaits_round_trip_through_the_phase_matrix():
    for name in GAIT_NAMES:
        phi = canonical_phase_matrix(name)
        assert np.array_equal(phi, -phi.T)
        assert np.all(np.diag(phi) == 0)
        assert np.all(phi[np.triu_indices(4, 1)] > -math.pi) and np.all(phi <= math.pi)
        np.testing.assert_allclose(relative_phases(phi), CANONICAL_GAITS[name], atol=1e-12)
        m = classify(phase_row_from_matrix(phi))
        assert m.gait == name and m.distance < 1e-12


def test_canonical_trot_matches_the_paper_trot_row():
    row = phase_row_from_matrix(canonical_phase_matrix("trot"))
    paper = np.array([0, -3.14, -3.14, 0.03])
    assert np.all(np.abs(wrap_phase(row - paper)) <= 0.03 + 1e-9)


def test_classification_is_invariant_to_whole_turns():
    row = np.array([0, -2.53, -1.51, 0.88])
    shifted = row + 2 * math.pi * np.array([0, 1, -2, 3])
    assert classify(shifted).all_distances == pytest.approx(classify(row).all_distances)


def test_three_entry_row_and_matrix_inputs_agree():
    row = [0, -3.10, -1.51, 1.88]
    phi = np.zeros((4, 4))
    phi[0] = row
    phi[:, 0] = -np.array(row)
    assert classify(row[1:]).distance == classify(row).distance == classify(phi).distance


@pytest.mark.parametrize("bad", [[0, 1], [0.5, 1, 2, 3], [0, float("nan"), 1, 2], "abc", np.zeros((3, 3))])
def test_bad_phase_input_is_a_field_error(bad):
    with pytest.raises(FieldError):
        classify(bad)


def test_random_baseline_is_computed_not_assumed():
    d = random_baseline_distance(20_000, seed=1)
    assert 0.31 < d < 0.335  # ≈ 0.321 with the default n/seed; the paper quotes ≈ 0.25
    assert random_baseline_distance(20_000, seed=1) == d
    # sanity: a uniform sample's nearest distance can never exceed the farthest point of the 3-torus (√3/2)
    p = np.concatenate([np.zeros((100, 1)), np.random.default_rng(0).uniform(0, 1, (100, 3))], axis=1)
    assert np.all(gait_distances(p).min(axis=1) <= math.sqrt(3) / 2)


def test_time_averaged_phase_matrix_recovers_offsets():
    rng = np.random.default_rng(0)
    t = np.arange(0, 4, 0.01)
    target = canonical_phase_matrix("walk")
    theta0 = 5.0 * t
    # θ_j = θ_0 − φ_0j, plus phase jitter, for two envs with different radii
    theta = theta0[:, None, None] - target[0][None, None, :] + rng.normal(0, 0.05, (t.size, 2, 4))
    r = np.array([1.0, 0.3])[None, :, None]
    phi = time_averaged_phase_matrix(r * np.cos(theta), r * np.sin(theta))
    assert phi.shape == (2, 4, 4)
    assert np.all(np.abs(wrap_phase(phi - target)) < 0.01)
    assert np.array_equal(phi, -np.swapaxes(phi, -1, -2))
    assert np.all(phase_coherence(r * np.cos(theta), r * np.sin(theta)) > 0.99)


def test_wrap_phase_range():
    a = np.linspace(-20, 20, 4001)
    w = wrap_phase(a)
    assert np.all(w > -math.pi) and np.all(w <= math.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    assert wrap_phase(math.pi) == math.pi and wrap_phase(-math.pi) == math.pi


def test_cli_classify_json():
    res = CliRunner().invoke(gait_cli, ["classify", "--phases", "0,-3.14,-3.14,0.03", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert out["gait"] == "trot"
    assert out["distance"] == pytest.approx(0.004, abs=0.001)
    assert set(out["distances"]) == set(GAIT_NAMES) and len(out["relative_phases"]) == 4


def test_cli_classify_text_and_errors():
    runner = CliRunner()
    res = runner.invoke(gait_cli, ["classify", "--phases", "0,-3.10,-1.51,1.88"])
    assert res.exit_code == 0 and "walk" in res.output
    for bad in ("0,x,1,2", "0,1", "1,2,3,4,5"):
        res = runner.invoke(gait_cli, ["classify", "--phases", bad])
        assert res.exit_code == 2, (bad, res.output)
        assert "phases" in res.output and "Traceback" not in res.output


# ----- the controller's start pattern ([controller] init_gait) -----


@pytest.mark.parametrize("start", ["pace", "bound", "walk", "random"])
def test_a_zero_action_cpg_walks_the_start_pattern_it_is_given(start):
    """``[controller] init_gait`` reaches the controller: a zero-action evaluation (the CPG's own limit cycle) locks
    into the start pattern — the canonical gait, or for ``random`` the drawn phases — and not into trot."""
    from glamdring_core.env.gaits import initial_phases
    from glamdring_core.env.reward import Band
    from glamdring_core.evaluation.rollouts import evaluate_variants
    from glamdring_robot_quadruped.description import build_robot

    start_phases = initial_phases(start, seed=3)
    m = evaluate_variants([build_robot((0.3, 0.3))], None, Band(0.0, 10.0, 1e4), zero_action=True,
                          eval_seconds=2.0, settle_seconds=0.5, init_phases=start_phases)[0]
    got = relative_phases(m.phases)
    assert np.max(np.abs(circular_differences(got, np.array(start_phases)))) < 0.02
    if start != "random":
        assert classify(m.phases).gait == start


def test_a_random_start_is_drawn_from_the_seed_and_recorded_for_the_bundle():
    from glamdring_core.bundle.load import bundle_initial_phases
    from glamdring_core.env.gaits import initial_phases
    from glamdring_core.spec.model import ControllerSpec

    a, b = initial_phases("random", 0), initial_phases("random", 1)
    assert a == initial_phases("random", 0) and a != b and a[0] == 0.0 and all(0 <= p < 1 for p in a)
    assert ControllerSpec().initial_phases(0) is None  # trot: the controller's own start, nothing passed
    assert ControllerSpec(init_gait="pace").initial_phases(5) == CANONICAL_GAITS["pace"]

    class _Result:  # the two spec tables bundle_initial_phases reads
        spec = {"controller": {"name": "hopf", "init_gait": "random"}, "search": {"seed": 1}}

    assert bundle_initial_phases(_Result()) == b  # type: ignore[arg-type]
    _Result.spec = {"controller": {"name": "hopf"}, "search": {"seed": 1}}  # a bundle written before the key
    assert bundle_initial_phases(_Result()) is None


def test_an_unknown_start_pattern_is_a_spec_error(tmp_path):
    from glamdring_core.base.errors import SpecError
    from glamdring_core.spec.loader import load_spec

    p = tmp_path / "s.toml"
    p.write_text('[controller]\nname = "hopf"\ninit_gait = "gallop"\n')
    with pytest.raises(SpecError, match=r"controller\.init_gait.*gallop.*random"):
        load_spec(p)


def test_a_bundle_trained_from_a_pace_start_deploys_from_it(cli, tmp_path):
    """The start pattern travels with the bundle: the policy's metadata records it, ``evaluate`` and the deploy
    controller start the CPG from it, and the deploy rollout reproduces ``evaluate``'s phases."""
    from glamdring_core.bundle.deploy import Controller
    from glamdring_core.env.gaits import phase_matrix_from_relative_phases
    from tests.helpers import PERMISSIVE

    spec = tmp_path / "pace.toml"
    spec.write_text(PERMISSIVE.format(k=4, seed=0).replace("[training]", '[controller]\ninit_gait = "pace"\n[training]'))
    out = tmp_path / "run"
    res = cli(["run", str(spec), "--out", str(out), "--workers", "1", "--quiet"])
    assert res.exit_code in (0, 3), res.output
    if res.exit_code == 3:
        pytest.skip("the smoke run found no feasible design to deploy")
    assert json.loads((out / "policy.json").read_text())["init_phases"] == list(CANONICAL_GAITS["pace"])
    ctrl = Controller.from_bundle(out)
    start = ctrl.cpg.phi[0]
    assert np.allclose(np.exp(1j * start), np.exp(1j * phase_matrix_from_relative_phases(CANONICAL_GAITS["pace"])))
    evaluated = json.loads(cli(["evaluate", str(out), "--json"]).output)
    result = json.loads((out / "result.json").read_text())
    assert result["spec"]["controller"]["init_gait"] == "pace"
    assert evaluated["gait"]["phases"] == pytest.approx(result["gait"]["phases"], abs=1e-3)  # onnx vs torch: 1e-7 drifts
