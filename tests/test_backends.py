"""Backend contract tests, parametrised over every registered simulator (a new backend gets them for free)."""

from __future__ import annotations

import numpy as np
import pytest

from glamdring_core.base.errors import FieldError
from glamdring_core.extend.registry import registry
from glamdring_core.sim.backend import Backend, BatchState, SimConfig
from glamdring_robot_quadruped.description import build_robot

SIMULATORS = registry("simulator").names()
SHORT, MID, LONG = (0.118, 0.13), (0.3, 0.3), (0.52, 0.5)


@pytest.fixture(scope="module")
def robots():
    return [build_robot(SHORT), build_robot(MID), build_robot(LONG)]


def _make(name, robots, cfg=None, seed=0):
    return registry("simulator").get(name)(robots, cfg or SimConfig(), seed)


@pytest.fixture(params=SIMULATORS)
def sim(request, robots):
    b = _make(request.param, robots)
    yield b
    b.close()


def test_registered():
    assert {"mujoco", "pybullet"} <= set(SIMULATORS)


def test_shapes_and_dtypes(sim):
    assert isinstance(sim, Backend)
    n = sim.n_envs
    st = sim.reset()
    assert isinstance(st, BatchState)
    st = sim.step(np.stack([r.q_stance() for r in sim.robots]))
    for name, shape in [("base_lin_vel", (n, 3)), ("base_ang_vel", (n, 3)), ("projected_gravity", (n, 3)),
                        ("base_height", (n,)), ("base_pos", (n, 3)), ("q", (n, 12)), ("qd", (n, 12)),
                        ("tau", (n, 12)), ("power", (n, 12))]:
        a = getattr(st, name)
        assert a.shape == shape and a.dtype == np.float64, name
        assert np.isfinite(a).all(), name
    for name, shape in [("foot_contact", (n, 4)), ("fallen", (n,)), ("invalid", (n,))]:
        a = getattr(st, name)
        assert a.shape == shape and a.dtype == bool, name
    with pytest.raises(FieldError, match=rf"q_target = \({n + 1}, 12\).*shape \({n}, 12\)"):
        sim.step(np.zeros((n + 1, 12)))


@pytest.mark.parametrize("name", SIMULATORS)
@pytest.mark.parametrize("legs", [
    SHORT,
    MID, LONG, (0.45, 0.4)])
def test_stands_still_for_2s(name, legs):
    """Issue 4: a generated robot stands still under PD for 2 s (with the tuned gains)."""
    sim = _make(name, [build_robot(legs)])
    st = sim.reset()
    target = np.stack([r.q_stance() for r in sim.robots])
    h0 = np.array([r.standing_height for r in sim.robots])
    vel = []
    for k in range(200):
        st = sim.step(target)
        assert not st.fallen.any() and not st.invalid.any()
        if k >= 150:
            vel.append(st.base_lin_vel.copy())
    # PD sag under the weight (tuned gains: 3–6 % for these legs)
    assert np.all(np.abs(st.base_height - h0) < 0.10 * h0)
    assert np.all(np.linalg.norm(st.base_pos[:, :2], axis=1) < 0.05)
    # mean over the last 0.5 s: PyBullet's hard contacts leave a small chatter on the shortest legs (docs/simulators.md)
    assert np.all(np.linalg.norm(np.mean(vel, axis=0), axis=1) < 0.05)
    assert st.foot_contact.all()
    np.testing.assert_allclose(st.projected_gravity[:, 2], -1.0, atol=1e-3)
    sim.close()


def test_reset_subset(sim):
    sim.reset()
    rng = np.random.default_rng(1)
    target = np.stack([r.q_stance() for r in sim.robots])
    for _ in range(30):
        st = sim.step(target + rng.uniform(-0.4, 0.4, target.shape))
    before = st.q[1].copy()
    st = sim.reset(np.array([True, False, True]))
    np.testing.assert_allclose(st.q[[0, 2]], target[[0, 2]], atol=1e-9)
    np.testing.assert_allclose(st.qd[[0, 2]], 0.0, atol=1e-9)
    np.testing.assert_allclose(st.q[1], before)
    assert st.base_height[0] == pytest.approx(sim.robots[0].standing_height)


@pytest.mark.parametrize("name", SIMULATORS)
def test_deterministic_for_a_seed(name, robots):
    out = []
    for _ in range(2):
        b = _make(name, robots, seed=7)
        b.reset(noise=0.05)
        target = np.stack([r.q_stance() for r in robots])
        for k in range(20):
            st = b.step(target + 0.1 * np.sin(0.3 * k))
        out.append((st.q.copy(), st.base_pos.copy(), st.power.copy()))
        b.close()
    for a, c in zip(out[0], out[1], strict=True):
        np.testing.assert_array_equal(a, c)


@pytest.mark.parametrize("name", SIMULATORS)
def test_torque_never_exceeds_envelope_and_power_signs(name):
    """One substep per control step, so the q̇ the clip used is the previous step's readout."""
    from glamdring_core.actuators import load_catalog

    cat = load_catalog("default")
    weak = min(cat.actuators, key=lambda a: a.stall_torque)
    acts = {"hip_roll": weak, "hip_pitch": weak, "knee": weak}
    robots = [build_robot(MID, actuators=acts), build_robot(SHORT, actuators=acts)]
    b = _make(name, robots, SimConfig(physics_dt=0.0025, control_dt=0.0025))  # one substep in every engine
    st = b.reset()
    rng = np.random.default_rng(0)
    target = np.stack([r.q_stance() for r in robots])
    clipped = 0
    for k in range(150):
        qd_prev = st.qd.copy()
        st = b.step(target + rng.uniform(-1.0, 1.0, target.shape) * (k % 20 < 10))
        if st.invalid.any():
            continue
        lim = weak.max_torque(np.abs(qd_prev))
        assert np.all(np.abs(st.tau) <= lim + 1e-9)
        clipped += int(np.sum(np.abs(st.tau) > lim - 1e-6 * lim.max()))
        p = st.power
        np.testing.assert_allclose(p, weak.electrical_power(st.tau, qd_prev), rtol=1e-9, atol=1e-12)
        copper = weak.current(st.tau) ** 2 * weak.terminal_resistance
        assert np.all(p >= copper - 1e-12)
        loaded = np.abs(st.tau) > 1e-3
        assert np.all(p[loaded] > 0)
    assert clipped > 0, "the weak motor's envelope should have clipped some torques"
    b.close()


def test_nan_marks_invalid_resets_and_counts(sim, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning log (MUJOCO_LOG.TXT) into the working directory
    sim.reset()
    target = np.stack([r.q_stance() for r in sim.robots])
    sim.step(target)
    sim.inject_nan(1)
    st = sim.step(target)
    assert st.invalid.tolist() == [False, True, False]
    assert sim.invalid_count == 1
    assert st.fallen[1]
    for a in (st.q, st.qd, st.base_pos, st.tau, st.power):
        assert np.isfinite(a).all()
    np.testing.assert_allclose(st.q[1], target[1], atol=1e-9)
    bad = target.copy()
    bad[2, 4] = np.nan
    st = sim.step(bad)
    assert st.invalid.tolist() == [False, False, True]
    assert sim.invalid_count == 2
    st = sim.step(target)
    assert not st.invalid.any()


def test_set_gains(sim):
    sim.reset()
    sim.set_gains(np.zeros(12), np.zeros(12))
    st = sim.step(np.stack([r.q_stance() for r in sim.robots]) + 0.3)
    np.testing.assert_allclose(st.tau, 0.0)
