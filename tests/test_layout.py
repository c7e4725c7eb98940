"""The joint layout: names, counts, index maps, array reshapes, and layout-generic users (gaits, backend, checks)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from glamdring_core.base.errors import FieldError
from glamdring_core.base.layout import JointLayout
from glamdring_core.bundle.artefacts import expected_joints
from glamdring_core.env.gaits import (
    UPPER,
    canonical_phase_matrix,
    legs_of_upper,
    phase_coherence,
    phase_matrix_from_relative_phases,
    phase_row_from_matrix,
    relative_phases,
    skew_from_upper,
    time_averaged_phase_matrix,
    time_averaged_phase_matrix_of_phases,
    upper_indices,
)
from glamdring_core.evaluation.rollouts import VariantMetrics
from glamdring_core.robot.family import default_layout
from glamdring_core.sim.backend import ActuatorBank, BatchState, robots_layout
from glamdring_robot_quadruped.constants import QUADRUPED
from glamdring_robot_quadruped.description import build_robot

HEXAPOD = JointLayout(legs=("L1", "R1", "L2", "R2", "L3", "R3"), leg_joints=("coxa", "femur", "tibia"))


# ----- the built-in quadruped -----


def test_quadruped_names_and_counts():
    assert QUADRUPED.legs == ("FL", "FR", "RL", "RR")
    assert QUADRUPED.leg_joints == ("hip_roll", "hip_pitch", "knee")
    assert QUADRUPED.joint_types == ("hip_roll", "hip_pitch", "knee")
    assert (QUADRUPED.n_legs, QUADRUPED.joints_per_leg, QUADRUPED.n_joints) == (4, 3, 12)
    assert QUADRUPED.joint_names[:4] == ("FL_hip_roll", "FL_hip_pitch", "FL_knee", "FR_hip_roll")
    assert QUADRUPED.joint_names[-1] == "RR_knee"
    assert len(set(QUADRUPED.joint_names)) == 12


def test_the_default_family_has_the_quadruped_layout():
    """Core code that names no robot takes its joints from the default family, which is the box quadruped."""
    assert default_layout() is QUADRUPED


def test_joint_names_match_the_robot_files():
    """The names the robot description, the MJCF/URDF writers and the bundle checks use are the layout's."""
    robot = build_robot((0.3, 0.3))
    assert robot.layout is QUADRUPED
    assert robot.joint_names() == list(QUADRUPED.joint_names)
    assert expected_joints() == list(QUADRUPED.joint_names)


def test_index_maps():
    assert [QUADRUPED.joint_type_of(i) for i in range(3)] == ["hip_roll", "hip_pitch", "knee"]
    assert QUADRUPED.joint_type_of(11) == "knee"
    assert [QUADRUPED.leg_of(i) for i in (0, 2, 3, 11)] == ["FL", "FL", "FR", "RR"]
    assert QUADRUPED.columns("hip_pitch") == [1, 4, 7, 10]
    assert QUADRUPED.count("knee") == 4
    for i, name in enumerate(QUADRUPED.joint_names):
        assert name == f"{QUADRUPED.leg_of(i)}_{QUADRUPED.joint_type_of(i)}"
    with pytest.raises(IndexError):
        QUADRUPED.joint_type_of(12)
    with pytest.raises(IndexError):
        QUADRUPED.leg_of(-1)
    with pytest.raises(KeyError, match="ankle"):
        QUADRUPED.columns("ankle")


def test_per_leg_and_flat_round_trip():
    a = np.arange(2 * 5 * 12, dtype=float).reshape(2, 5, 12)
    legs = QUADRUPED.per_leg(a)
    assert legs.shape == (2, 5, 4, 3)
    assert legs[1, 2, 3, 0] == a[1, 2, QUADRUPED.columns("hip_roll")[3]]
    np.testing.assert_array_equal(legs[0, 0], a[0, 0].reshape(4, 3))
    np.testing.assert_array_equal(QUADRUPED.flat(legs), a)
    with pytest.raises(ValueError, match="12 entries"):
        QUADRUPED.per_leg(np.zeros(11))
    with pytest.raises(ValueError, match=r"\(…, 4, 3\)"):
        QUADRUPED.flat(np.zeros((3, 4)))


def test_tile_and_by_joint():
    np.testing.assert_array_equal(QUADRUPED.tile([0.1, 0.8, -1.5]), np.tile([0.1, 0.8, -1.5], 4))
    limits = np.array([[-1.0, 1.0], [-2.0, 3.0], [-2.7, -0.8]])
    np.testing.assert_array_equal(QUADRUPED.tile(limits), np.tile(limits, (4, 1)))
    gains = {"hip_roll": 1.0, "hip_pitch": 2.0, "knee": 3.0}
    assert QUADRUPED.by_joint(gains) == [1.0, 2.0, 3.0] * 4
    with pytest.raises(ValueError, match="3 entries"):
        QUADRUPED.tile([1.0, 2.0])


def test_robot_vectors_follow_the_layout():
    robot = build_robot((0.3, 0.3))
    assert robot.kp_vector().shape == robot.kd_vector().shape == robot.q_stance().shape == (12,)
    np.testing.assert_array_equal(QUADRUPED.per_leg(robot.kp_vector())[:, 2], [robot.kp["knee"]] * 4)
    np.testing.assert_array_equal(QUADRUPED.per_leg(robot.q_stance())[2], robot.stance)
    assert robot.limits_array().shape == (12, 2)
    assert [a is robot.actuators[QUADRUPED.joint_type_of(i)] for i, a in enumerate(robot.joint_actuators())] == [True] * 12


# ----- other layouts -----


def test_hexapod_layout():
    assert (HEXAPOD.n_legs, HEXAPOD.n_joints) == (6, 18)
    assert HEXAPOD.joint_names[3] == "R1_coxa"
    assert HEXAPOD.leg_of(17) == "R3" and HEXAPOD.joint_type_of(17) == "tibia"
    assert HEXAPOD.columns("femur") == [1, 4, 7, 10, 13, 16]
    a = np.random.default_rng(0).normal(size=(7, 18))
    assert HEXAPOD.per_leg(a).shape == (7, 6, 3)
    np.testing.assert_array_equal(HEXAPOD.flat(HEXAPOD.per_leg(a)), a)


def test_repeated_joint_types_are_distinct_joints():
    """Two joints of one type on a leg (e.g. two identical pitch motors) share a motor type, not a name slot."""
    biped = JointLayout(legs=("L", "R"), leg_joints=("hip_pitch", "knee", "ankle_pitch", "knee_2"))
    assert biped.joint_types == ("hip_pitch", "knee", "ankle_pitch", "knee_2")
    twin = JointLayout(legs=("L", "R"), leg_joints=("pitch", "pitch_b"))
    assert twin.count("pitch") == 2


@pytest.mark.parametrize("legs, joints, match", [
    ((), ("knee",), "non-empty"),
    (("FL", "FL"), ("knee",), "distinct"),
    (("FL",), ("knee", "knee"), "not distinct"),
    (("FL", ""), ("knee",), "non-empty strings"),
    ("FL", ("knee",), "string"),
])
def test_malformed_layouts_are_rejected(legs, joints, match):
    with pytest.raises(ValueError, match=match):
        JointLayout(legs=legs, leg_joints=joints)


def test_layouts_compare_by_value():
    assert JointLayout(["FL", "FR", "RL", "RR"], ["hip_roll", "hip_pitch", "knee"]) == QUADRUPED
    assert hash(JointLayout(QUADRUPED.legs, QUADRUPED.leg_joints)) == hash(QUADRUPED)
    assert HEXAPOD != QUADRUPED


# ----- the phase utilities are generic in the number of legs -----


def test_upper_indices_match_the_quadruped_constant():
    i, j = upper_indices(4)
    np.testing.assert_array_equal(i, UPPER[0])
    np.testing.assert_array_equal(j, UPPER[1])
    assert [legs_of_upper(m) for m in (0, 1, 3, 6, 15)] == [1, 2, 3, 4, 6]
    with pytest.raises(ValueError):
        legs_of_upper(5)


def test_hexapod_phase_matrix_round_trip():
    """A tripod gait on six legs: legs L1, R2, L3 in phase, R1, L2, R3 half a cycle behind."""
    p = np.array([0.0, 0.5, 0.5, 0.0, 0.0, 0.5])
    phi = phase_matrix_from_relative_phases(p)
    assert phi.shape == (6, 6)
    np.testing.assert_allclose(phi, -phi.T)
    np.testing.assert_allclose(np.diag(phi), 0.0)
    row = phase_row_from_matrix(phi)
    np.testing.assert_allclose(np.abs(row), [0.0, math.pi, math.pi, 0.0, 0.0, math.pi])
    np.testing.assert_allclose(relative_phases(row, n_legs=HEXAPOD.n_legs), p, atol=1e-12)
    i, j = upper_indices(6)
    np.testing.assert_array_equal(skew_from_upper(phi[i, j]), phi)


def test_hexapod_time_averaged_phases():
    t = np.arange(400) * 0.01
    omega = 2.0 * math.pi * 1.5
    offsets = np.array([0.0, -0.5, -0.5, 0.0, 0.0, -0.5]) * 2.0 * math.pi
    theta = omega * t[:, None] + offsets[None, :]  # (T, 6): leg j lags leg 0 by −offsets[j]
    phi = time_averaged_phase_matrix_of_phases(theta)
    assert phi.shape == (6, 6)
    np.testing.assert_allclose(np.abs(phase_row_from_matrix(phi)), np.abs(offsets), atol=1e-9)
    x, y = np.cos(theta), np.sin(theta)
    np.testing.assert_allclose(time_averaged_phase_matrix(x, y), phi, atol=1e-12)
    assert phase_coherence(x, y).shape == (15,)
    np.testing.assert_allclose(phase_coherence(x, y), 1.0)
    batched = time_averaged_phase_matrix_of_phases(np.stack([theta, theta], axis=1))
    assert batched.shape == (2, 6, 6)


def test_quadruped_phase_functions_unchanged():
    phi = canonical_phase_matrix("trot")
    assert phi.shape == (4, 4)
    np.testing.assert_allclose(np.abs(phase_row_from_matrix(phi)), [0.0, math.pi, math.pi, 0.0])
    np.testing.assert_allclose(relative_phases(phase_row_from_matrix(phi)), [0.0, 0.5, 0.5, 0.0])
    with pytest.raises(FieldError, match="4 numbers"):
        relative_phases([0.0, 1.0])


# ----- the backend machinery takes its sizes from the layout -----


def test_batch_state_and_actuator_bank_sizes():
    st = BatchState.empty(3, HEXAPOD)
    assert st.q.shape == st.tau.shape == st.power.shape == (3, 18)
    assert st.foot_contact.shape == (3, 6)
    assert BatchState.empty(2, QUADRUPED).q.shape == (2, 12)
    robot = build_robot((0.3, 0.3))
    act = robot.actuators["knee"]
    bank = ActuatorBank([[act] * 18, [act] * 18])
    assert bank.index.shape == (2, 18)
    assert bank.max_torque(np.zeros((2, 18))).shape == (2, 18)
    with pytest.raises(FieldError, match="same number of joints"):
        ActuatorBank([[act] * 18, [act] * 12])


def test_robots_layout():
    robot = build_robot((0.3, 0.3))
    assert robots_layout([robot, robot]) is QUADRUPED

    class Hexapod:
        layout = HEXAPOD

    with pytest.raises(FieldError, match="one joint layout"):
        robots_layout([robot, Hexapod()])


def test_power_by_joint_type_uses_the_layout():
    power = tuple(float(k) for k in range(18))
    m = VariantMetrics(velocity=0.0, upright=True, upright_fraction=1.0, first_fall_time=None, actuator_power=power,
                       max_actuator_power=17.0, total_power=float(sum(power)), cot=None, total_mass=1.0,
                       operating_points={}, cpg={}, phases=[], seconds=1.0)
    assert m.power_by_joint_type(HEXAPOD) == {"coxa": 15.0, "femur": 16.0, "tibia": 17.0}
    with pytest.raises(ValueError, match="12 joints"):
        m.power_by_joint_type()
    quad = VariantMetrics(**{**m.to_dict(), "actuator_power": tuple(float(k) for k in range(12))})
    assert quad.power_by_joint_type() == {"hip_roll": 9.0, "hip_pitch": 10.0, "knee": 11.0}
