"""The built-in ``lhs`` sampler: Latin hypercube over 𝓛 with stratification-preserving resampling."""

from __future__ import annotations

import json

import numpy as np
import pytest

from glamdring_core.base.errors import FieldError
from glamdring_core.builtin.samplers import latin_hypercube
from glamdring_robot_quadruped.morphology import LinkBounds, Morphology, admissible_mask, is_admissible

PAPER = LinkBounds(upper=(0.118, 0.540), lower=(0.118, 0.540))


def strata(bounds: LinkBounds, variants, k: int) -> np.ndarray:
    x = np.array([m.as_array() for m in variants])
    s = np.floor((x - bounds.lo) / (bounds.hi - bounds.lo) * k).astype(int)
    return np.minimum(s, k - 1)


def test_32_variants_admissible_and_stratified():
    v = latin_hypercube(PAPER, 32, 0, None)
    assert len(v) == 32 and all(isinstance(m, Morphology) for m in v)
    assert all(PAPER.contains(m) for m in v)
    assert max(m.aspect_ratio for m in v) <= 1.27 + 1e-12
    assert all(is_admissible(m)[0] for m in v)
    s = strata(PAPER, v, 32)
    assert sorted(s[:, 0]) == list(range(32)) and sorted(s[:, 1]) == list(range(32))


@pytest.mark.parametrize("seed", [1, 2, 3, 17, 12345])
def test_stratified_for_many_seeds(seed):
    v = latin_hypercube(PAPER, 32, seed, None)
    s = strata(PAPER, v, 32)
    assert len(set(s[:, 0])) == 32 and len(set(s[:, 1])) == 32
    assert all(is_admissible(m)[0] for m in v)


def test_deterministic_and_seed_dependent():
    a = latin_hypercube(PAPER, 32, 7, None)
    assert a == latin_hypercube(PAPER, 32, 7, None)
    b = latin_hypercube(PAPER, 32, 8, None)
    assert a != b and len({(m.l_upper, m.l_lower) for m in a + b}) == 64


def test_admissible_points_keep_their_lhs_coordinates():
    """With no rules the sampler is plain scipy LHS; with rules, admissible LHS points are kept as drawn."""
    from scipy.stats import qmc

    from glamdring_robot_quadruped.morphology import AdmissibilityRules

    loose = AdmissibilityRules(max_aspect_ratio=np.inf, stance_height_fraction=0.75)
    plain = qmc.LatinHypercube(d=2, rng=np.random.default_rng(5)).random(16)
    plain = PAPER.lo + plain * (PAPER.hi - PAPER.lo)
    got = np.array([m.as_array() for m in latin_hypercube(PAPER, 16, 5, loose)])
    np.testing.assert_allclose(got, plain)
    strict = np.array([m.as_array() for m in latin_hypercube(PAPER, 16, 5, None)])
    keep = admissible_mask(plain[:, 0], plain[:, 1])
    assert keep.any() and not keep.all()
    np.testing.assert_allclose(strict[keep], plain[keep])


def test_stratification_wherever_the_rules_allow():
    # l_lower ≤ 1.27 · 0.3 = 0.381 m: only l-strata 0..7 of 16 (width 0.025 m) hold admissible geometry
    b = LinkBounds(upper=(0.2, 0.3), lower=(0.2, 0.6))
    v = latin_hypercube(b, 16, 3, None)
    assert all(is_admissible(m)[0] and b.contains(m) for m in v)
    s = strata(b, v, 16)
    assert sorted(s[:, 0]) == list(range(16))
    assert set(s[:, 1]) == set(range(8))


def test_unpacks_as_pairs_and_registered_as_lhs():
    (lu, ll), = latin_hypercube(PAPER, 1, 0, None)
    assert PAPER.upper[0] <= lu <= PAPER.upper[1]
    from glamdring_core.extend.registry import registry

    assert registry("sampler").get("lhs") is latin_hypercube


def test_bad_arguments():
    with pytest.raises(FieldError, match="search.K"):
        latin_hypercube(PAPER, 0, 0, None)
    with pytest.raises(FieldError, match="search.seed"):
        latin_hypercube(PAPER, 4, -1, None)
    from glamdring_core.base.errors import GlamdringError

    with pytest.raises(GlamdringError, match="no admissible"):
        latin_hypercube(LinkBounds(upper=(0.1, 0.2), lower=(0.3, 0.5)), 4, 0, None)


def test_sample_cli_json():
    pytest.importorskip("glamdring_core.spec.loader")
    pytest.importorskip("glamdring_core.actuators")
    from click.testing import CliRunner

    from glamdring_core.cli.design import sample
    from glamdring_core.spec.loader import bundled_spec

    r = CliRunner().invoke(sample, [str(bundled_spec("default")), "--k", "6", "--seed", "3", "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert len(out) == 6
    for v in out:
        m = Morphology(v["link_lengths"]["upper"], v["link_lengths"]["lower"])
        assert is_admissible(m)[0]
        assert set(v["pd"]["kp"]) == {"hip_roll", "hip_pitch", "knee"}
        assert v["stance"]["height"] == pytest.approx(0.75 * m.leg_length)
    again = CliRunner().invoke(sample, [str(bundled_spec("default")), "--k", "6", "--seed", "3", "--json"])
    assert json.loads(again.stdout) == out
