"""Actuator envelopes, power, coverage with margin, cheapest-cover assignment (glamdring_core.actuators)."""

from __future__ import annotations

import math

import attrs
import numpy as np
import pytest

from glamdring_core.actuators import (
    Actuator,
    Catalog,
    assign,
    coverage_ratio,
    covers,
    list_catalogs,
    load_catalog,
    torque_headroom,
)
from glamdring_core.base.errors import CatalogError, GlamdringError, UnknownPluginError


@pytest.fixture(scope="module")
def default():
    return load_catalog("default")


def _unit(**kw) -> Actuator:
    base = dict(name="U", vendor="test", family="qdd", gear_ratio=8.0, kt=0.1, kt_side="motor", resistance=0.15,
                resistance_convention="phase", voltage=36.0, efficiency=0.9, i_max=40.0, peak_torque=28.0,
                rated_torque=10.0, no_load_speed=43.0, mass=0.6, cost=150.0, sources=("T",))
    base.update(kw)
    return Actuator(**base)


# -- envelope: hand-computed values ----------------------------------------------------------------------------------


def test_robstride04_envelope_hand_computed(default):
    a = default.get("RobStride 04")
    # Kt_joint 2.1 N·m/A, η 0.9, R 0.16 Ω (line to line), V 48 V: τ_V(ω) = 0.9·2.1·(48 − 2.1ω)/0.16 = 11.8125·(48 − 2.1ω)
    # current cap 0.9·2.1·63.64 = 120.28 N·m, peak 120 N·m.
    got = a.max_torque(np.array([0.0, 20.0, 22.0]))
    np.testing.assert_allclose(got, [120.0, 70.875, 21.2625], rtol=1e-9)
    assert a.max_torque(-20.0) == pytest.approx(70.875)  # sign of the speed is ignored
    assert a.stall_torque == 120.0


def test_mx64_envelope_hand_computed(default):
    a = default.get("MX-64")
    # joint-side Kt 1.62, R 2.32 Ω, V 12 V, η 0.9: τ_V(ω) = 0.9·1.62·(12 − 1.62ω)/2.32; current cap 0.9·1.62·4.1.
    k = 0.9 * 1.62 / 2.32
    got = a.max_torque(np.array([0.0, 3.0, 6.0]))
    np.testing.assert_allclose(got, [0.9 * 1.62 * 4.1, k * (12 - 1.62 * 3), k * (12 - 1.62 * 6)], rtol=1e-9)
    np.testing.assert_allclose(got, [5.9778, 4.487121, 1.432862], rtol=1e-5)


def test_phase_resistance_is_doubled_and_motor_kt_scaled():
    a = _unit()  # Kt motor 0.1 → joint 0.8; phase 0.15 Ω → terminal 0.30 Ω
    assert a.kt_joint == pytest.approx(0.8) and a.terminal_resistance == pytest.approx(0.30)
    assert a.max_torque(40.0) == pytest.approx(0.9 * 0.8 * (36 - 0.8 * 40) / 0.30)  # 9.6 N·m
    b = attrs.evolve(a, resistance=0.30, resistance_convention="line_to_line", kt=0.8, kt_side="joint")
    np.testing.assert_allclose(a.max_torque(np.linspace(0, 50, 11)), b.max_torque(np.linspace(0, 50, 11)))


def test_envelope_monotone_and_zero_beyond_no_load(default):
    for a in default:
        w0 = a.no_load_speed_model
        grid = np.linspace(0.0, 1.5 * w0, 2001)
        tau = a.max_torque(grid)
        assert tau.shape == grid.shape
        assert np.all(np.diff(tau) <= 1e-12), a.name
        assert np.all(tau >= 0.0)
        assert a.max_torque(w0) == 0.0 and a.max_torque(1.0001 * w0) == 0.0 and a.max_torque(1e4) == 0.0
        assert a.max_torque(0.999 * w0) > 0.0
        rated = a.rated_torque_at(grid)
        assert np.all(rated <= tau + 1e-12) and np.all(np.diff(rated) <= 1e-12)
        assert a.rated_torque_at(0.0) == pytest.approx(min(a.rated_torque, a.stall_torque))


def test_current_and_power(default):
    a = default.get("RobStride 04")
    i = 60.0 / (0.9 * 2.1)
    assert a.current(60.0) == pytest.approx(i) and a.current(-60.0) == pytest.approx(i)
    copper = i * i * 0.16
    assert a.electrical_power(60.0, 10.0) == pytest.approx(600.0 / 0.9 + copper)
    # braking: negative mechanical power is not recovered by default, copper loss is always paid
    assert a.electrical_power(60.0, -10.0) == pytest.approx(copper)
    regen = attrs.evolve(a, regen=True)
    assert regen.electrical_power(60.0, -10.0) == pytest.approx(-600.0 / 0.9 + copper)
    assert a.electrical_power(0.0, 15.0) == 0.0
    p = a.electrical_power(np.array([[10.0, -10.0]]), np.array([[5.0], [-5.0]]))
    assert p.shape == (2, 2) and np.all(p >= 0)


def test_actuator_validates_itself():
    with pytest.raises(CatalogError, match="efficiency"):
        _unit(efficiency=1.5)
    with pytest.raises(CatalogError, match="rated_torque"):
        _unit(rated_torque=30.0)
    with pytest.raises(CatalogError, match="resistance_convention"):
        _unit(family="brushed_dc")


# -- coverage and margin ---------------------------------------------------------------------------------------------


def test_coverage_at_the_margin_boundary(default):
    a = default.get("RobStride 04")
    # 19 rad/s: on the voltage-limited line (τ_max = 11.8125·(48 − 39.9) = 95.68 N·m) and 19·1.15 < ω₀ = 22.86 rad/s
    assert a.max_torque(19.0) == pytest.approx(95.68125)
    limit = a.max_torque(19.0) / 1.15
    assert covers(a, [[19.0, limit * (1 - 1e-9)]], margin=0.15)
    assert not covers(a, [[19.0, limit * (1 + 1e-6)]], margin=0.15)
    assert coverage_ratio(a, [[19.0, limit]]) == pytest.approx(1 / 1.15)
    # at 20 rad/s the torque would fit (70.9 N·m available) but 20·1.15 = 23 rad/s exceeds no-load: not covered
    assert not covers(a, [[20.0, 1.0]], margin=0.15) and covers(a, [[20.0, 1.0]], margin=0.1)
    # the same margin applies to speed: an unloaded point must stay below no-load/(1 + margin)
    w = a.no_load_speed_model / 1.15
    assert covers(a, [[w * (1 - 1e-9), 0.0]]) and not covers(a, [[w * (1 + 1e-6), 0.0]])
    # zero margin: the envelope itself is the limit; signs are dropped
    assert covers(a, [[-20.0, -a.max_torque(20.0)]], margin=0.0)
    assert covers(a, np.zeros((0, 2)))


def test_torque_headroom(default):
    a = default.get("RobStride 04")
    assert torque_headroom(a, [[0.0, 60.0], [20.0, 35.4375]]) == pytest.approx(2.0)
    assert torque_headroom(a, [[5.0, 0.0]]) == math.inf and torque_headroom(a, []) == math.inf


def test_bad_points_rejected(default):
    with pytest.raises(GlamdringError, match="n, 2"):
        coverage_ratio(default.get("MX-64"), [1.0, 2.0, 3.0])
    with pytest.raises(GlamdringError, match="finite"):
        coverage_ratio(default.get("MX-64"), [[np.nan, 1.0]])


# -- assignment ------------------------------------------------------------------------------------------------------


def test_cheapest_cover_with_ties_lighter_first(default):
    # CyberGear and AK80-6 both cost 80 USD and both cover 10 N·m at 5 rad/s; CyberGear is lighter (0.317 kg).
    # MX-64 (64 USD) and AK60-6 (73 USD) are cheaper but too weak.
    result = assign({"hip_pitch": [[5.0, 10.0], [1.0, 4.0]]}, default)
    assert result.ok and result.actuators == {"hip_pitch": "CyberGear"}
    swapped = Catalog("t", tuple(attrs.evolve(a, mass=1.0) if a.name == "CyberGear" else a for a in default))
    assert assign({"hip_pitch": [[5.0, 10.0]]}, swapped).actuators["hip_pitch"] == "AK80-6"


def test_assignment_per_joint_and_empty_points(default):
    result = assign({"hip_roll": [], "hip_pitch": [[10.0, 50.0]], "knee": [[2.0, 3.0]]}, default)
    assert result.ok
    assert result.actuators["hip_roll"] == "MX-64"  # no load: the cheapest motor
    assert result.actuators["hip_pitch"] == "RobStride 03"  # 50·1.15 = 57.5 ≤ 60 N·m
    assert result.actuators["knee"] == "MX-64"  # 3.45 N·m at 2.3 rad/s is inside MX-64's envelope
    assert result.messages == []


def test_infeasible_assignment_message(default):
    result = assign({"hip_roll": [[1.0, 1.0]], "knee": [[9.0, 200.0]]}, default)
    assert not result.ok
    assert result.actuators["knee"] is None and result.actuators["hip_roll"] == "MX-64"
    (msg,) = result.messages
    assert msg.startswith("no catalogue motor covers joint knee: peak demand 200.0 N·m at 9.0 rad/s")
    assert "best available RobStride 04" in msg and "120.0 N·m at that speed" in msg


def test_assignment_rejects_unknown_joint(default):
    with pytest.raises(GlamdringError, match="did you mean 'knee'"):
        assign({"kneee": []}, default, joint_types=("hip_roll", "hip_pitch", "knee"))


# -- catalogue objects -----------------------------------------------------------------------------------------------


def test_catalog_lookup(default):
    assert default.strongest().name == "RobStride 04"
    assert default.lightest().name == "MX-64"
    assert default.get("GO-M8010-6").vendor == "Unitree"
    with pytest.raises(GlamdringError) as info:
        default.get("RobStride 05")
    assert "RobStride 04" in str(info.value) and "MX-106" in str(info.value)


def test_load_catalog_by_name_path_and_unknown(default):
    by_path = load_catalog(default.source)
    assert by_path.names() == default.names()
    assert "default" in list_catalogs()
    with pytest.raises(UnknownPluginError) as info:
        load_catalog("defualt")
    assert "default" in str(info.value)
