"""TunePD: per-variant, per-payload PD gains at a common natural frequency and damping ratio."""

from __future__ import annotations

import json
import math

import pytest

from glamdring_core.base.errors import FieldError
from glamdring_robot_quadruped.morphology import Body, Morphology, stance_pose
from glamdring_robot_quadruped.pd import PDConstants, PDGains, leg_inertias, total_mass, tune_pd

JT = ("hip_roll", "hip_pitch", "knee")
GO2_MOTORS = {jt: 0.53 for jt in JT}
RS04 = {jt: 1.42 for jt in JT}


def test_go2_class_gains_for_a_go2_like_robot():
    m = Morphology(0.213, 0.213)
    assert total_mass(m, 0.0, Body(), GO2_MOTORS) == pytest.approx(15.3, abs=0.2)
    g = tune_pd(m, 0.0, Body(), GO2_MOTORS)
    for jt in JT:
        assert 20.0 <= g.kp[jt] <= 60.0, g.kp  # legged-gym Go2: 20; Unitree SDK stand-up: 60
        assert 0.5 <= g.kd[jt] <= 1.0, g.kd


def test_common_natural_frequency_and_damping_across_bodies():
    c = PDConstants()
    for morph, payload, motors in [(Morphology(0.12, 0.13), 0.0, RS04), (Morphology(0.54, 0.50), 0.0, RS04),
                                   (Morphology(0.3, 0.34), 60.0, GO2_MOTORS)]:
        g = tune_pd(morph, payload, Body(), motors)
        m_sup = c.supported_fraction * total_mass(morph, payload, Body(), motors)
        h = stance_pose(morph).height
        for jt, i_leg in leg_inertias(morph).items():
            i_eff = i_leg + m_sup * h**2
            lever = morph.l_upper * math.sin(abs(stance_pose(morph).hip_pitch))
            kp_static = m_sup * 9.81 * lever / c.max_sag
            assert g.kp[jt] == pytest.approx(max(i_eff * c.omega_n**2, kp_static))
            assert g.kd[jt] == pytest.approx(2 * c.zeta * c.omega_n * i_eff)


def test_gains_grow_with_payload_and_leg_length():
    m = Morphology(0.3, 0.3)
    light = tune_pd(m, 0.0, Body(), RS04)
    heavy = tune_pd(m, 20.0, Body(), RS04)
    longer = tune_pd(Morphology(0.45, 0.45), 0.0, Body(), RS04)
    for jt in JT:
        assert heavy.kp[jt] > light.kp[jt] and heavy.kd[jt] > light.kd[jt]
        assert longer.kp[jt] > 1.5 * light.kp[jt]


def test_swing_leg_is_well_damped():
    """The same kd on the unloaded leg gives a damping ratio between ~0.4 and ~1.6 (no ringing, not sluggish)."""
    for morph in (Morphology(0.12, 0.12), Morphology(0.213, 0.213), Morphology(0.54, 0.54)):
        g = tune_pd(morph, 0.0, Body(), RS04)
        for jt, i_leg in leg_inertias(morph).items():
            zeta_swing = g.kd[jt] / (2 * math.sqrt(g.kp[jt] * i_leg))
            assert 0.4 <= zeta_swing <= 1.6, (morph, jt, zeta_swing)


def test_to_dict_is_plain_json_and_round_trips():
    g = tune_pd(Morphology(0.25, 0.28), 5.0, Body(), RS04)
    d = g.to_dict()
    assert set(d) == {"kp", "kd"} and all(type(v) is float for v in d["kp"].values())
    assert PDGains.from_dict(json.loads(json.dumps(d))) == g


def test_bad_inputs():
    with pytest.raises(FieldError, match="actuator_masses"):
        tune_pd(Morphology(0.3, 0.3), 0.0, Body(), {"hip_roll": 1.0})
    with pytest.raises(FieldError, match="task.payload"):
        tune_pd(Morphology(0.3, 0.3), -1.0, Body(), RS04)
    with pytest.raises(FieldError):
        PDGains(kp={"hip_roll": 1.0}, kd={"knee": 1.0})
