"""Feasibility on hand-made rollout logs, objective rankings, assignment, payload margin and the infeasible summary."""

from __future__ import annotations

import numpy as np
import pytest

from glamdring_core.actuators import load_catalog
from glamdring_core.evaluation.rollouts import VariantMetrics, bin_operating_points
from glamdring_core.extend import registry as plugins
from glamdring_core.judge import ranking
from glamdring_core.judge.feasibility import check_variant, check_with_actuators, payload_margin, summarise

CAT = load_catalog("default")


def metrics(velocity=0.6, upright=True, power=20.0, knee_power=None, points=None, mass=20.0, cot=0.3) -> VariantMetrics:
    p = [power] * 12
    if knee_power is not None:
        for leg in range(4):
            p[3 * leg + 2] = knee_power
    pts = points or {"hip_roll": [[1.0, 2.0]], "hip_pitch": [[3.0, 5.0]], "knee": [[5.0, 8.0]]}
    return VariantMetrics(velocity=velocity, upright=upright, upright_fraction=1.0 if upright else 0.3,
                          first_fall_time=None if upright else 2.5, actuator_power=tuple(p), max_actuator_power=max(p),
                          total_power=sum(p), cot=cot, total_mass=mass, operating_points=pts, cpg={}, phases=[0, 3.14, 3.14, 0],
                          seconds=10.0)


def check(m):
    return check_variant(m, 0.3, 2.0, 40.0, CAT, 0.15)


def test_feasible_variant_gets_cheapest_cover():
    f = check(metrics())
    assert f.feasible and f.reasons == () and f.assignment.ok
    costs = {a.name: a.cost for a in CAT}
    for joint, name in f.assignment.actuators.items():
        # nothing cheaper covers it
        assert all(costs[o.name] >= costs[name] or not _covers(o, joint) for o in CAT)


def _covers(act, joint):
    from glamdring_core.actuators import covers

    return covers(act, metrics().operating_points[joint], 0.15)


@pytest.mark.parametrize("m,check_name,joint", [
    (metrics(velocity=0.1), "too_slow", None),
    (metrics(velocity=3.0), "too_fast", None),
    (metrics(upright=False), "fell", None),
    (metrics(knee_power=55.0), "power", "knee"),
    (metrics(points={"hip_roll": [[1, 2]], "hip_pitch": [[3, 5]], "knee": [[9.0, 150.0]]}), "envelope", "knee"),
])
def test_each_failed_check_is_named(m, check_name, joint):
    f = check(m)
    assert not f.feasible
    assert [r.check for r in f.reasons] == [check_name]
    assert f.reasons[0].joint == joint


def test_envelope_message_says_how_far():
    f = check(metrics(points={"hip_roll": [[1, 2]], "hip_pitch": [[3, 5]], "knee": [[9.0, 150.0]]}))
    msg = f.reasons[0].message
    assert "no catalogue motor covers joint knee" in msg and "150.0 N·m at 9.0 rad/s" in msg


def test_summary_counts_reasons():
    verdicts = [check(metrics(velocity=0.1)), check(metrics(velocity=0.1)), check(metrics(knee_power=80.0)), check(metrics())]
    s = summarise(verdicts)
    assert s.startswith("1/4 variants feasible: 2 too slow, 1 over power on knee")


def test_summary_names_the_binding_point_not_the_largest_torque():
    # 45 N·m at 11 rad/s is inside the strongest motor's envelope; 10 N·m at 30 rad/s is beyond every unit's
    # reach at that speed, so it is the point that makes the joint infeasible and the one both texts must name
    f = check(metrics(points={"hip_roll": [[1, 2]], "hip_pitch": [[11.0, 45.0], [30.0, 10.0]], "knee": [[5, 8]]}))
    (reason,) = f.reasons
    assert (reason.value, reason.limit) == (10.0, 30.0) and "10.0 N·m at 30.0 rad/s" in reason.message
    assert "no motor covers hip_pitch demand 10.0 N·m at 30.0 rad/s" in summarise([f])


def test_objectives_rank_feasible_variants():
    reg = plugins.registry("objective")
    rows = [(0, {"velocity": 0.5, "cot": 0.4, "upright": True, "in_band": True, "payload_margin": 3.0}),
            (1, {"velocity": 0.9, "cot": 0.6, "upright": True, "in_band": True, "payload_margin": 1.0}),
            (2, {"velocity": 0.7, "cot": 0.2, "upright": True, "in_band": True, "payload_margin": 8.0}),
            (3, {"velocity": 1.5, "cot": 0.1, "upright": False, "in_band": True, "payload_margin": 9.0})]
    def rank(name):
        obj = reg.get(name)
        return ranking.rank(obj, [(i, obj.score(m)) for i, m in rows])
    assert rank("speed")[0] == 3 and rank("speed")[:3] == [3, 1, 2]
    assert rank("cot") == [2, 0, 1]  # CoT only over upright, in-band variants
    assert rank("payload")[:2] == [3, 2]


def test_payload_margin_positive_inside_negative_outside():
    acts = {j: CAT.get("RobStride 04") for j in ("hip_roll", "hip_pitch", "knee")}
    light = metrics(points={"hip_roll": [[1, 2]], "hip_pitch": [[3, 10]], "knee": [[5, 20]]}, mass=20.0)
    assert payload_margin(light, acts, 0.15) > 0
    heavy = metrics(points={"hip_roll": [[1, 2]], "hip_pitch": [[3, 10]], "knee": [[5, 119.0]]}, mass=20.0)
    assert payload_margin(heavy, acts, 0.15) < 0
    ok, reasons = check_with_actuators(heavy, acts, 0.3, 2.0, 100.0, 0.15)
    assert not ok and reasons[0].check == "envelope"


def test_binning_keeps_max_torque_per_speed_bin():
    import numpy as np

    pts = bin_operating_points(np.array([0.1, 0.2, 0.7, 3.0]), np.array([5.0, 7.0, 2.0, 1.0]))
    assert pts == [[0.2, 7.0], [0.7, 2.0], [3.0, 1.0]]


def test_a_brief_torque_spike_is_not_an_operating_point_when_excursions_are_tolerated():
    from glamdring_core.evaluation.rollouts import sustained_points

    tau = np.array([1, 1, 5, 1, 1, 3, 3, 3, 1, np.nan, np.nan], float)[:, None]
    qd = np.arange(11, dtype=float)[:, None]
    same_q, same_t = sustained_points(qd, tau, 1)
    assert same_t is tau and same_q is qd  # window 1: every sample, the paper's rule
    q2, t2 = sustained_points(qd, tau, 2)
    assert np.nanmax(t2) == 3.0  # the one-sample spike of 5 is gone, the three-sample plateau of 3 stays
    assert np.all(np.isnan(t2[-2:]))  # after the fall
    assert np.all(q2[:-2] >= qd[:-2])  # paired with the fastest speed of the window


def test_the_excursion_tolerance_only_lowers_the_logged_envelope():
    from glamdring_core.env.reward import Band
    from glamdring_core.evaluation.rollouts import evaluate_variants
    from glamdring_robot_quadruped.description import build_robot

    robot = build_robot((0.3, 0.3))
    every, tolerant = (evaluate_variants([robot], None, Band(0.0, 5.0, 1e3), zero_action=True, eval_seconds=2.0,
                                         excursion_seconds=s)[0] for s in (0.0, 0.05))
    assert every.velocity == tolerant.velocity and every.actuator_power == tolerant.actuator_power
    for j, pts in every.operating_points.items():
        assert max(t for _, t in tolerant.operating_points[j]) <= max(t for _, t in pts) + 1e-12
    assert any(max(t for _, t in tolerant.operating_points[j]) < max(t for _, t in pts)
               for j, pts in every.operating_points.items())
