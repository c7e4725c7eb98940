"""Motor heating (:mod:`glamdring_core.actuators.thermal`): the two-node model, its calibration on the rated torque, and a gait
that fits the peak envelope but overheats its motor."""

from __future__ import annotations

import math

import numpy as np
import pytest

from glamdring_core.actuators.assignment import covers
from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.actuators.thermal import WINDING_MAX_C, ThermalModel, copper_loss, thermal_margins


@pytest.fixture(scope="module")
def motor():
    return load_catalog("default").get("RobStride 04")


def test_the_rated_torque_holds_the_winding_at_its_limit(motor):
    model = ThermalModel.from_actuator(motor)
    p_rated = float(copper_loss(motor, motor.rated_torque ** 2))
    assert model.steady_winding(p_rated) == pytest.approx(WINDING_MAX_C)
    assert model.time_to_limit(0.99 * p_rated) == math.inf
    # the step response starts at ambient, rises monotonically and settles at the steady temperature
    temps = [model.winding_at(2 * p_rated, t) for t in (0.0, 10.0, 100.0, 1000.0, 1e5)]
    assert temps[0] == pytest.approx(model.ambient)
    assert all(a < b for a, b in zip(temps, temps[1:], strict=False))
    assert temps[-1] == pytest.approx(model.steady_winding(2 * p_rated), rel=1e-6)


def test_the_time_to_the_limit_matches_a_forward_euler_integration(motor):
    model = ThermalModel.from_actuator(motor)
    p = 4.0 * float(copper_loss(motor, motor.rated_torque ** 2))
    t_hot = model.time_to_limit(p)
    tw = th = model.ambient
    dt, t = 0.01, 0.0
    while tw < model.t_max:
        dtw = (p - (tw - th) / model.r_wh) / model.c_w
        dth = ((tw - th) / model.r_wh - (th - model.ambient) / model.r_ha) / model.c_h
        tw, th, t = tw + dt * dtw, th + dt * dth, t + dt
    assert t == pytest.approx(t_hot, rel=0.01)


def test_a_gait_inside_the_peak_envelope_can_still_overheat_its_motor(motor):
    """Twice the rated torque held at a slow joint speed is well inside the peak envelope (with the 15 % margin),
    but its copper loss is four times the rated one: the winding reaches its limit within minutes, and a mission of
    a minute or more fails while a ten-second one passes."""
    tau, speed = 2.0 * motor.rated_torque, 1.0
    assert tau * 1.15 < motor.max_torque(speed)
    assert covers(motor, np.array([[speed, tau]]), 0.15)
    joint_of = ["knee"]
    continuous = thermal_margins([tau ** 2], {"knee": motor}, joint_of)[0]
    assert not continuous["ok"] and continuous["tau_rms"] == pytest.approx(tau)
    assert continuous["steady_winding"] > WINDING_MAX_C
    assert 10.0 < continuous["time_to_limit"] < 600.0
    assert not thermal_margins([tau ** 2], {"knee": motor}, joint_of, mission_seconds=600.0)[0]["ok"]
    assert thermal_margins([tau ** 2], {"knee": motor}, joint_of, mission_seconds=10.0)[0]["ok"]
    # at the rated torque the motor runs forever
    assert thermal_margins([motor.rated_torque ** 2 * 0.99], {"knee": motor}, joint_of)[0]["ok"]


def _held_torque_gait(tau: float, speed: float):
    """VariantMetrics of a walk that holds ``tau`` on every knee at ``speed`` (the other joints idle)."""
    from glamdring_core.evaluation.rollouts import VariantMetrics
    from glamdring_robot_quadruped.constants import QUADRUPED

    tau_sq = np.zeros(12)
    tau_sq[QUADRUPED.columns("knee")] = tau ** 2
    return VariantMetrics(
        velocity=0.8, upright=True, upright_fraction=1.0, first_fall_time=None, actuator_power=(10.0,) * 12,
        max_actuator_power=10.0, total_power=120.0, cot=0.5, total_mass=24.0,
        operating_points={"hip_roll": [[0.5, 1.0]], "hip_pitch": [[0.5, 1.0]], "knee": [[speed, tau]]}, cpg={},
        phases=[0.0, 0.5, 0.5, 0.0], seconds=10.0,
        joint_stats={"tau_sq": tau_sq.tolist(), "mech_pos": [1.0] * 12, "mech": [1.0] * 12})


def test_a_motor_that_would_overheat_is_never_assigned_and_its_design_is_infeasible():
    """The same held-torque gait: the check with the assigned motor rejects it as ``thermal``, and every motor choice
    (the paper's cheapest cover, the objective's priced sets) passes over the motor for one rated for the load."""
    from glamdring_core.judge.feasibility import check_variant, check_with_actuators
    from glamdring_core.judge.motor_sets import Limits, cheapest_covering, price_motor_sets

    catalog = load_catalog("default")
    motor = catalog.get("GO-M8010-6")  # twice its rating fits its peaks and a bigger motor's rating
    tau, speed = 2.0 * motor.rated_torque, 1.0
    assert covers(motor, np.array([[speed, tau]]), 0.15)
    m = _held_torque_gait(tau, speed)
    others = {"hip_roll": motor, "hip_pitch": motor}
    ok, reasons = check_with_actuators(m, {**others, "knee": motor}, 0.3, 2.0, 100.0, 0.15)
    assert not ok and [r.check for r in reasons] == ["thermal"] and "overheats" in reasons[0].message
    knee = cheapest_covering(m, catalog, 0.15)
    assert knee is not None and knee["knee"] != motor.name and catalog.get(knee["knee"]).rated_torque >= tau
    assert check_variant(m, 0.3, 2.0, 100.0, catalog, 0.15).feasible
    hot = _held_torque_gait(1.1 * max(a.rated_torque for a in catalog), 0.5)  # rated for by no motor at all
    verdict = check_variant(hot, 0.3, 2.0, 100.0, catalog, 0.15)
    assert not verdict.feasible and [r.check for r in verdict.reasons] == ["thermal"]
    assert "overheat" in verdict.reasons[0].message
    priced = price_motor_sets(m, {**others, "knee": motor}, catalog, Limits(0.3, 2.0, 100.0, 0.15))
    assert priced and all(e.actuators["knee"] != motor.name for e in priced)
    for est in priced:
        assert catalog.get(est.actuators["knee"]).rated_torque >= tau * est.total_mass / m.total_mass
