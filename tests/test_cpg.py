"""Hopf CPG controller: the paper's oscillator equation, conventions, bounds, batching, plugin contract, CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from glamdring_controller_hopf import ACTION_DIM, OBS_DIM, HopfConfig, HopfCPG, default_stance, open_loop_targets
from glamdring_controller_hopf.config import HIP_ROLL_SIGN, I_PHI
from glamdring_controller_hopf.dynamics import euler_limit_cycle, hopf_derivatives, locked_radius
from glamdring_controller_hopf.trace import DEFAULT_JOINT_HIGH, DEFAULT_JOINT_LOW, measured_frequency
from glamdring_core.base.errors import FieldError
from glamdring_core.cli.cpg import cpg as cpg_cli
from glamdring_core.env.controller import Controller
from glamdring_core.env.gaits import (
    CANONICAL_GAITS,
    GAIT_NAMES,
    canonical_phase_matrix,
    classify,
    phase_row_from_matrix,
    time_averaged_phase_matrix,
    wrap_phase,
)
from glamdring_core.extend.registry import registry
from glamdring_core.verify.plugin_contracts import check_controller

STANCE = default_stance()
LOW, HIGH = np.array(DEFAULT_JOINT_LOW), np.array(DEFAULT_JOINT_HIGH)


def make(n=1, config=HopfConfig(), dt=0.01, stance=STANCE):
    return HopfCPG(n, stance, LOW, HIGH, config=config, dt=dt)


def run(cpg, seconds):
    """Zero-increment rollout; returns x, y histories (T, n, 4)."""
    xs, ys = [], []
    zero = np.zeros((cpg.n_envs, ACTION_DIM))
    for _ in range(int(round(seconds / cpg.dt))):
        cpg.step(zero)
        xs.append(cpg.x.copy())
        ys.append(cpg.y.copy())
    return np.array(xs), np.array(ys)


# ---------------------------------------------------------------------------------------------- dynamics


def test_derivatives_are_the_papers_equation():
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=(2, 4)), rng.normal(size=(2, 4))
    om, mu = np.array([3.0, 7.0]), np.array([0.5, 2.0])
    phi = np.stack([canonical_phase_matrix("walk"), canonical_phase_matrix("bound")])
    dx, dy = hopf_derivatives(x, y, om, mu, phi, 10.0, 1.0)
    for e in range(2):
        for i in range(4):
            r2 = x[e, i] ** 2 + y[e, i] ** 2
            cx = sum(x[e, j] * math.cos(phi[e, i, j]) - y[e, j] * math.sin(phi[e, i, j]) for j in range(4) if j != i)
            cy = sum(x[e, j] * math.sin(phi[e, i, j]) + y[e, j] * math.cos(phi[e, i, j]) for j in range(4) if j != i)
            assert dx[e, i] == pytest.approx(10 * (mu[e] - r2) * x[e, i] - om[e] * y[e, i] + cx, abs=1e-12)
            assert dy[e, i] == pytest.approx(10 * (mu[e] - r2) * y[e, i] + om[e] * x[e, i] + cy, abs=1e-12)


@pytest.mark.parametrize("omega,mu,r_tol", [(2.0, 0.25, 0.01), (5.0, 1.0, 0.01), (9.0, 4.0, 0.01),
                                            (15.0, 1.0, 0.06), (15.0, 0.1, 0.5)])
def test_uncoupled_oscillator_converges_to_radius_sqrt_mu_and_frequency_omega(omega, mu, r_tol):
    """k = 0: radius √μ and frequency ω, up to forward Euler's O(ω²h/α) radius inflation (docs/cpg.md)."""
    cpg = make(config=HopfConfig(coupling=0.0))
    cpg.set_params(omega=omega, mu=mu)
    cpg.set_state(0.05 * np.ones(4), np.zeros(4))  # far off the cycle
    x, y = run(cpg, 8.0)
    x, y = x[-300:, 0], y[-300:, 0]
    r = np.hypot(x, y)
    r_euler, w_euler = euler_limit_cycle(omega, mu, 10.0, 0.0, 0.01)
    assert np.allclose(r, r_euler, rtol=1e-6)  # exactly the forward-Euler cycle
    assert r.mean() == pytest.approx(math.sqrt(mu), rel=r_tol)
    f = measured_frequency(np.arange(300) * 0.01, x, y)
    assert f == pytest.approx(w_euler, rel=1e-6)
    assert f == pytest.approx(omega, rel=0.005)


@pytest.mark.parametrize("gait", GAIT_NAMES)
def test_coupled_network_locks_to_the_commanded_phases(gait):
    cpg = make(config=HopfConfig(init_gait=gait))
    rng = np.random.default_rng(3)
    cpg.set_state(rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4))  # random start, not on the cycle
    x, y = run(cpg, 10.0)
    phi = time_averaged_phase_matrix(x[-200:], y[-200:])[0]
    assert np.all(np.abs(wrap_phase(phi - canonical_phase_matrix(gait))) < 1e-3)
    m = classify(phase_row_from_matrix(phi))
    assert m.gait == gait and m.distance < 1e-3
    # locked radius is √(μ + 3k/α) (continuous time), not √μ: coupling adds 3k to the growth rate
    r = np.hypot(x[-200:], y[-200:])
    assert r.mean() == pytest.approx(float(locked_radius(1.0, 10.0, 1.0)), rel=0.01)
    assert np.allclose(r, euler_limit_cycle(5.0, 1.0, 10.0, 1.0, 0.01)[0], rtol=1e-5)
    assert measured_frequency(np.arange(200) * 0.01, x[-200:, 0], y[-200:, 0]) == pytest.approx(5.0, rel=0.002)


def test_coupling_sign_oscillator_i_leads_j_by_phi_ij():
    """For walk, FR/RL/RR reach their x maximum p_j = 1/2, 3/4, 1/4 cycles *after* FL: φ_0j = θ_0 − θ_j."""
    trace = open_loop_targets(6.0, omega=4.0, mu=1.0, gait="walk")
    period = 2 * math.pi / trace.measured_frequency()
    t, x = trace.t, trace.x
    late = t > 3.0
    t_fl = t[late][np.argmax(x[late, 0])]
    for j, p in enumerate(CANONICAL_GAITS["walk"]):
        after = t >= t_fl
        win = after & (t < t_fl + period)
        t_j = t[win][np.argmax(x[win, j])]
        lag = ((t_j - t_fl) / period) % 1.0
        assert min(abs(lag - p), 1 - abs(lag - p)) < 0.02, (j, lag, p)
    # and the phase matrix has φ_0j = +2π p_j (mod 2π), e.g. φ_02 = −π/2 for RL (¾ cycle lag)
    assert trace.phi[0, 2] == pytest.approx(-math.pi / 2)


# ---------------------------------------------------------------------------------------------- readout


def test_joint_map_matches_the_papers_equation():
    rng = np.random.default_rng(1)
    cpg = make(n=3, config=HopfConfig(clip_targets=False))
    s = rng.uniform(-1.5, 1.5, (3, 3))
    b = np.array([[0.1, 0.7, -1.5], [-0.2, 0.3, -1.2], [0.0, 1.0, -2.0]])
    cpg.set_params(s=s, b=b)
    x, y = rng.normal(size=(3, 4)), rng.normal(size=(3, 4))
    cpg.set_state(x, y)
    q = cpg.targets().reshape(3, 4, 3)
    # the default is literally the paper's θ_hr,i = s_hr y_i + b_hr (no mirror)
    np.testing.assert_allclose(q[:, :, 0], s[:, :1] * y + b[:, :1], atol=1e-14)
    np.testing.assert_allclose(q[:, :, 1], s[:, 1:2] * x + b[:, 1:2], atol=1e-14)
    np.testing.assert_allclose(q[:, :, 2], s[:, 2:3] * x + b[:, 2:3], atol=1e-14)
    # the optional mirror flips the right legs' hip roll
    mirrored = make(n=3, config=HopfConfig(clip_targets=False, mirror_right_hip_roll=True))
    mirrored.set_params(s=s, b=b)
    mirrored.set_state(x, y)
    np.testing.assert_allclose(mirrored.targets().reshape(3, 4, 3)[:, :, 0], HIP_ROLL_SIGN * (s[:, :1] * y + b[:, :1]),
                               atol=1e-14)


def test_default_hip_roll_offset_shifts_all_feet_the_same_way_and_mirror_abducts():
    cpg = make()
    cpg.set_params(s=[0.0, 0.0, 0.0], b=[0.2, STANCE[1], STANCE[2]])
    # paper's map: one shared offset → every foot moves to +y (a common lateral shift, the roll-balance channel)
    np.testing.assert_allclose(cpg.targets().reshape(4, 3)[:, 0], [0.2, 0.2, 0.2, 0.2])
    cpg = make(config=HopfConfig(mirror_right_hip_roll=True))
    cpg.set_params(s=[0.0, 0.0, 0.0], b=[0.2, STANCE[1], STANCE[2]])
    hr = cpg.targets().reshape(4, 3)[:, 0]
    # positive hip roll (axis +x) moves the foot to +y: outward for FL/RL, so right legs need −0.2
    np.testing.assert_allclose(hr, [0.2, -0.2, 0.2, -0.2])


def test_zero_increment_knee_flexes_while_the_leg_swings_forward():
    trace = open_loop_targets(3.0)
    hp = trace.targets[:, 1::3]
    k = trace.targets[:, 2::3]
    d_hp, d_k = np.diff(hp, axis=0), np.diff(k, axis=0)
    forward = d_hp < -1e-4  # hip pitch decreasing = leg swinging forward (positive hip pitch swings it back)
    assert forward.any() and np.all(d_k[forward] < 0)  # knee more negative = more flexed
    assert np.all(k <= HIGH[2] + 1e-12) and np.all(k >= LOW[2] - 1e-12)


def test_targets_are_clipped_to_joint_limits():
    cpg = make()
    cpg.set_params(mu=4.0, s=[1.5, 1.5, 1.5])
    x, _ = run(cpg, 1.0)
    q = cpg.targets().reshape(4, 3)
    assert np.all(q >= LOW - 1e-12) and np.all(q <= HIGH + 1e-12)


# ---------------------------------------------------------------------------------------------- actions, bounds


def test_increments_fraction_of_range_for_oscillator_absolute_for_joint_map_and_phi_wraps():
    cfg = HopfConfig()
    cpg = make(config=cfg)
    p0 = cpg.packed_params()
    a = np.zeros((1, ACTION_DIM))
    a[0, 0] = 1.0  # Δω
    a[0, 13] = -1.0  # Δb_k
    cpg.step(a)
    p1 = cpg.packed_params()
    assert p1[0, 0] - p0[0, 0] == pytest.approx(cfg.increment_fraction * 14.0)
    assert p1[0, 13] - p0[0, 13] == pytest.approx(-cfg.increment_offset)  # offsets: absolute increments (rad)
    # φ_01 of a trot is π: a positive increment wraps it just above −π instead of clamping at π
    a = np.zeros((1, ACTION_DIM))
    a[0, 2] = 1.0
    cpg.step(a)
    phi01 = cpg.params()["phi"][0, 0, 1]
    assert phi01 == pytest.approx(-math.pi + cfg.increment_fraction * 2 * math.pi)


@pytest.mark.parametrize("kind", ["random", "extreme"])
def test_parameters_stay_in_range_and_phi_skew_symmetric(kind):
    n = 8
    cpg = make(n=n)
    rng = np.random.default_rng(2)
    period = 1600  # long enough for the finest increment (s: 0.002/step over a 3-wide range) to cross its range
    for step in range(5 * period):
        if kind == "random":
            a = rng.uniform(-1, 1, (n, ACTION_DIM))
        else:  # saturate far beyond the bounds, flipping sign every period
            a = np.full((n, ACTION_DIM), 1e6 if (step // period) % 2 == 0 else -1e6)
        q = cpg.step(a)
        assert np.all(np.isfinite(q))
    p = cpg.params()
    assert np.all((p["omega"] >= 1.0) & (p["omega"] <= 15.0))
    assert np.all((p["mu"] >= 0.1) & (p["mu"] <= 4.0))
    assert np.all(np.abs(p["s"]) <= 1.5)
    assert np.all((p["b"] >= LOW) & (p["b"] <= HIGH))
    up = p["phi"][:, [0, 0, 0, 1, 1, 2], [1, 2, 3, 2, 3, 3]]
    assert np.all((up > -math.pi) & (up <= math.pi))
    assert np.array_equal(p["phi"], -np.swapaxes(p["phi"], 1, 2))
    obs = cpg.observation()
    assert np.all(np.abs(obs[:, 8:20]) <= 1.0 + 1e-6) and np.all(np.isfinite(obs))  # cos/sin of the phases
    # the other parameters: relative to the start, in units of 50 increments, so bounded by range / (50 · increment)
    assert np.all(np.abs(obs[:, 20:]) <= np.max((cpg.param_high - cpg.param_low) / (50 * cpg.increment)) + 1e-6)
    if kind == "extreme":  # the last period pushed +1e6: ranged parameters sit at their upper bound
        assert np.allclose(p["omega"], 15.0) and np.allclose(p["mu"], 4.0) and np.allclose(p["s"], 1.5)
        assert np.allclose(p["b"], HIGH)


def test_action_shape_and_finiteness_are_checked():
    cpg = make(n=2)
    with pytest.raises(ValueError, match=r"\(2, 14\)"):
        cpg.step(np.zeros((2, 13)))
    with pytest.raises(ValueError, match="NaN"):
        cpg.step(np.full((2, 14), np.nan))


def test_bad_construction_is_a_field_error():
    with pytest.raises(FieldError, match="stance"):
        HopfCPG(1, [0.0, 0.5, 0.1], LOW, HIGH)  # knee > upper limit
    with pytest.raises(FieldError, match="joint_limits"):
        HopfCPG(1, STANCE, HIGH, LOW)
    with pytest.raises(FieldError):
        HopfCPG(2, np.zeros((3, 3)), LOW, HIGH)


# ---------------------------------------------------------------------------------------------- batching, state


def test_batched_envs_with_different_params_match_single_env_runs():
    stances = np.array([STANCE, default_stance(0.2, 0.25), default_stance(0.5, 0.45)])
    omegas, mus, gaits = [3.0, 8.0, 14.0], [0.3, 1.0, 3.5], ["walk", "pace", "bound"]
    batch = HopfCPG(3, stances, LOW, HIGH)
    for e in range(3):
        m = np.arange(3) == e
        batch.set_params(m, omega=omegas[e], mu=mus[e], phi=canonical_phase_matrix(gaits[e]), as_initial=True)
    batch.reset()
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, (50, 3, ACTION_DIM))
    qb = np.array([batch.step(a) for a in actions])
    for e in range(3):
        single = HopfCPG(1, stances[e], LOW, HIGH)
        single.set_params(omega=omegas[e], mu=mus[e], phi=canonical_phase_matrix(gaits[e]), as_initial=True)
        single.reset()
        qs = np.array([single.step(a[e:e + 1]) for a in actions])[:, 0]
        np.testing.assert_allclose(qb[:, e], qs, atol=1e-12)


def test_reset_mask_and_rng():
    cpg = make(n=3)
    obs0 = cpg.observation()
    run(cpg, 0.5)
    cpg.step(np.ones((3, ACTION_DIM)))
    cpg.reset(np.array([True, False, True]))
    obs = cpg.observation()
    np.testing.assert_array_equal(obs[[0, 2]], obs0[[0, 2]])
    assert not np.allclose(obs[1], obs0[1])
    cpg.reset(rng=np.random.default_rng(7))
    a = cpg.observation()
    cpg.reset(rng=np.random.default_rng(7))
    assert np.array_equal(a, cpg.observation()) and not np.allclose(a[:, :8], obs0[:, :8])
    # the reset state sits on the locked limit cycle at the commanded phases
    cpg.reset()
    theta = np.arctan2(cpg.y, cpg.x)
    np.testing.assert_allclose(wrap_phase(theta[:, :1] - theta), cpg.params()["phi"][:, 0, :], atol=1e-12)


def test_initial_parameter_noise_only_with_an_rng_and_inside_the_ranges():
    cfg = HopfConfig(init_param_noise=0.5, init_offset_noise=0.3)
    cpg = make(n=64, config=cfg)
    p0 = cpg.packed_params()
    cpg.reset()  # no rng: the initial parameters exactly (evaluation rollouts)
    np.testing.assert_array_equal(cpg.packed_params(), p0)
    cpg.reset(rng=np.random.default_rng(3))
    p = cpg.packed_params()
    assert np.all(p >= cpg.param_low - 1e-12) and np.all(p <= cpg.param_high + 1e-12)
    assert np.std(p[:, 0]) > 0.1 * p0[0, 0] and np.std(p[:, 1]) > 0.1 * p0[0, 1]  # ω and μ spread
    np.testing.assert_array_equal(p[:, I_PHI], p0[:, I_PHI])  # the commanded gait is kept
    assert np.std(p[:, 13]) > 0.1  # knee offset b_k spread (rad)
    default = make(n=4)
    default.reset(rng=np.random.default_rng(3))
    np.testing.assert_array_equal(default.packed_params(), default._p0)  # off by default


def test_observation_layout():
    cpg = make(n=2)
    obs = cpg.observation()
    assert obs.shape == (2, OBS_DIM) == (2, 28) and obs.dtype == np.float32
    np.testing.assert_allclose(obs[:, :4], cpg.x, rtol=1e-6)
    np.testing.assert_allclose(obs[:, 4:8], cpg.y, atol=1e-6)
    phi = cpg.packed_params()[0, I_PHI]
    np.testing.assert_allclose(obs[0, 8:14], np.cos(phi), atol=1e-6)
    np.testing.assert_allclose(obs[0, 14:20], np.sin(phi), atol=1e-6)
    np.testing.assert_allclose(obs[:, 20:], 0.0, atol=1e-6)  # every parameter at its start value
    a = np.zeros((2, ACTION_DIM))
    a[:, 0] = 1.0  # one full ω increment: 0.005 · 14 rad/s
    cpg.step(a)
    assert cpg.observation()[0, 20] == pytest.approx(1 / 50)


def test_phase_observation_has_no_seam_at_pi():
    """The trot's phases start at +π; the smallest increment wraps them to −π + ε. φ/π jumped from +1 to −1 there
    (defect 1 of the learning issue); cos/sin must move by about the increment only."""
    cpg = make(n=1)
    before = cpg.observation()[0, 8:20].copy()
    phi0 = cpg.packed_params()[0, I_PHI]
    assert np.any(np.isclose(np.abs(phi0), math.pi))
    a = np.zeros((1, ACTION_DIM))
    a[0, I_PHI] = 1.0
    cpg.step(a)
    assert np.any(cpg.packed_params()[0, I_PHI] < 0) and np.any(phi0 > 3.0)  # the wrap happened
    np.testing.assert_allclose(cpg.observation()[0, 8:20], before, atol=0.05)


def test_control_period_is_split_into_euler_substeps():
    a, b = make(dt=0.02), make(dt=0.01)
    a.step(np.zeros((1, ACTION_DIM)))
    b.step(np.zeros((1, ACTION_DIM)))
    b.step(np.zeros((1, ACTION_DIM)))
    np.testing.assert_allclose(a.x, b.x, atol=1e-12)


# ---------------------------------------------------------------------------------------------- plugin, CLI


def test_registered_as_hopf_and_passes_the_controller_contract():
    factory = registry("controller").get("hopf")
    assert factory is HopfCPG
    ctrl = factory(4, STANCE, LOW, HIGH)
    assert isinstance(ctrl, Controller)
    check_controller(ctrl)


def test_cli_trace_json():
    res = CliRunner().invoke(cpg_cli, ["trace", "--omega", "6", "--mu", "0.5", "--gait", "pace", "--seconds", "4",
                                       "--every", "10", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert len(out["t"]) == 41 and len(out["x"][0]) == 4 and len(out["targets"][0]) == 12
    assert out["gait"] == "pace" and out["nearest_gait"] == "pace"
    assert out["measured_frequency"] == pytest.approx(6.0, rel=0.01)
    assert out["measured_radius"] == pytest.approx(float(euler_limit_cycle(6.0, 0.5, 10.0, 1.0, 0.01)[0]), rel=1e-4)
    assert out["measured_radius"] == pytest.approx(math.sqrt(0.5 + 0.3), rel=0.02)
    assert classify(out["phases"]).distance < 1e-3


def test_cli_trace_plot_and_text(tmp_path):
    png = tmp_path / "trace.png"
    res = CliRunner().invoke(cpg_cli, ["trace", "--seconds", "1", "--plot", str(png)])
    assert res.exit_code == 0, res.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "measured frequency" in res.output


@pytest.mark.parametrize("args,field", [
    (["--omega", "0.5"], "omega"), (["--omega", "16"], "omega"), (["--mu", "0.05"], "mu"), (["--mu", "5"], "mu"),
    (["--gait", "gallop"], "gait"), (["--seconds", "0"], "seconds"), (["--every", "0"], "every"),
])
def test_cli_trace_rejects_bad_input(args, field):
    res = CliRunner().invoke(cpg_cli, ["trace", *args])
    assert res.exit_code == 2
    assert field in res.output and "Traceback" not in res.output


def test_target_action_mode_moves_toward_the_target_by_bounded_increments():
    """The ``target`` switch: a constant action holds a parameter at p₀ + a · spread instead of ramping it, and
    no step moves a parameter by more than one increment."""
    cpg = make(n=1, config=HopfConfig(action_mode="target"))
    p0 = cpg.packed_params()
    a = np.full((1, ACTION_DIM), 0.25)
    prev = p0
    for _ in range(400):
        cpg.step(a)
        p = cpg.packed_params()
        step = p - prev
        step[:, I_PHI] = (step[:, I_PHI] + math.pi) % (2 * math.pi) - math.pi
        assert np.all(np.abs(step) <= cpg.increment + 1e-12)
        prev = p
    want = p0 + 0.25 * 100 * cpg.increment
    non_phase = np.setdiff1d(np.arange(ACTION_DIM), I_PHI)
    np.testing.assert_allclose(p[:, non_phase], np.clip(want, cpg.param_low, cpg.param_high)[:, non_phase], atol=1e-9)
    cpg.step(np.zeros((1, ACTION_DIM)))  # a zero action heads back to the start value
    assert abs(cpg.packed_params()[0, 0] - p0[0, 0]) < abs(p[0, 0] - p0[0, 0])
