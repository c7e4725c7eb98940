"""The simulated payload margin (:mod:`glamdring_core.verify.payload_sim`): the batched bisection on known thresholds."""

from __future__ import annotations

import pytest

from glamdring_core.verify.payload_sim import bisect_margin


def _threshold(limit: float, calls: list[int]):
    def meets(extra):
        calls.append(len(extra))
        return [(e <= limit, [] if e <= limit else ["fell"]) for e in extra]
    return meets


@pytest.mark.parametrize("limit", [0.3, 3.4, 7.77, 19.9])
def test_the_margin_brackets_the_first_failing_payload_from_below(limit):
    calls: list[int] = []
    r = bisect_margin(_threshold(limit, calls), upper=20.0, tolerance=0.25, points=8)
    assert r.margin <= limit < r.failing and r.failing - r.margin <= 0.25
    assert r.failed_checks == ("fell",) and not r.censored
    assert r.evaluations == sum(calls) and len(calls) <= 3  # 20 kg / 81 < 0.25 kg: three rounds at most


def test_a_design_that_fails_as_built_has_no_margin_and_one_that_never_fails_is_censored():
    r = bisect_margin(lambda extra: [(False, ["envelope"]) for _ in extra], upper=10.0)
    assert (r.margin, r.failing, r.failed_checks, r.evaluations) == (0.0, 0.0, ("envelope",), 8)
    r = bisect_margin(lambda extra: [(True, []) for _ in extra], upper=10.0)
    assert r.censored and r.margin == 10.0 and r.failing is None


def test_a_gait_that_walks_again_when_heavier_is_judged_by_its_first_failure():
    r = bisect_margin(lambda extra: [(not 2.0 < e < 5.0, []) for e in extra], upper=20.0, tolerance=0.1)
    assert r.margin <= 2.0 < r.failing


def test_bad_search_bounds_are_refused():
    with pytest.raises(ValueError, match="upper > 0"):
        bisect_margin(lambda extra: [], upper=0.0)
