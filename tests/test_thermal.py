"""Motor heating (:mod:`glamdring_core.thermal`): the two-node model, its calibration on the rated torque, and a gait
that fits the peak envelope but overheats its motor."""

from __future__ import annotations

import math

import numpy as np
import pytest

from glamdring_core.assignment import covers
from glamdring_core.catalog_files import load_catalog
from glamdring_core.thermal import WINDING_MAX_C, ThermalModel, copper_loss, thermal_margins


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
