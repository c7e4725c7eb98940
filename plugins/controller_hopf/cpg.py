"""The batched Hopf CPG controller (controller family ``"hopf"``).

:class:`HopfCPG` holds, per env, the oscillator states ``(x_i, y_i)`` of the four legs and the 14 learned
parameters (ω, μ, the 6 upper entries of φ, s_hr, b_hr, s_hp, b_hp, s_k, b_k). Each :meth:`HopfCPG.step` applies
the policy's bounded increments, integrates the network with forward Euler (≤ 10 ms steps) and reads out the
joint targets. Everything is vectorised over envs with numpy. Conventions: ``docs/cpg.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import attrs
import numpy as np

from glamdring_controller_hopf import fused
from glamdring_controller_hopf.config import (
    ACTION_DIM,
    HIP_ROLL_SIGN,
    I_B,
    I_MU,
    I_OMEGA,
    I_PHI,
    I_S,
    N_OSC,
    OBS_DIM,
    OBS_PARAM_ORDER,
    HopfConfig,
)
from glamdring_controller_hopf.dynamics import euler_limit_cycle, euler_step, substeps
from glamdring_controller_hopf.joint_map import joint_targets
from glamdring_controller_hopf.trace import DEFAULT_JOINT_HIGH, DEFAULT_JOINT_LOW, CPGTrace, default_stance
from glamdring_core.base.errors import FieldError
from glamdring_core.env.gaits import (
    GAIT_NAMES,
    UPPER,
    canonical_phase_matrix,
    phase_matrix_from_relative_phases,
    skew_from_upper,
    wrap_phase,
)

_FILE = "<controller>"
#: The joints of one leg the CPG's joint map drives, in its column order (hip-roll, hip-pitch, knee): the leg of
#: every robot family the Hopf CPG controls.
LEG_JOINTS: tuple[str, ...] = ("hip_roll", "hip_pitch", "knee")
_IU = np.ascontiguousarray(UPPER[0], dtype=np.int64)
_JU = np.ascontiguousarray(UPPER[1], dtype=np.int64)
_NO_MIRROR = np.ones(N_OSC)


def _per_env(name: str, value, n: int) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape == (3,):
        a = np.tile(a, (n, 1))
    if a.shape != (n, 3):
        raise FieldError(_FILE, name, a.shape, f"shape ({n}, 3) or (3,): [hip_roll, hip_pitch, knee] in rad",
                         "wrong shape")
    if not np.all(np.isfinite(a)):
        raise FieldError(_FILE, name, a.tolist(), "finite angles in rad", "not finite")
    return a.copy()


def _start_matrix(relative_phases: Sequence[float]) -> np.ndarray:
    """The phase matrix (4, 4) rad of the ``initial_phases`` option: one relative phase (cycles) per leg."""
    p = np.asarray(relative_phases, dtype=float)
    if p.shape != (N_OSC,) or not np.all(np.isfinite(p)):
        raise FieldError(_FILE, "initial_phases", list(np.ravel(p)), f"{N_OSC} finite relative phases (cycles)",
                         "wrong start pattern")
    return phase_matrix_from_relative_phases(p)


class HopfCPG:
    """Four coupled Hopf oscillators with an affine joint readout, for ``n_envs`` robots at once.

    :param n_envs: number of envs (robots).
    :param stance: (n, 3) or (3,) standing pose [hip_roll, hip_pitch, knee] in rad; initial offsets b.
    :param joint_low: (n, 3) or (3,) lower joint limits [hr, hp, k] in rad.
    :param joint_high: (n, 3) or (3,) upper joint limits in rad.
    :param config: :class:`HopfConfig`.
    :param dt: control period in s (one :meth:`step`); split into Euler substeps of at most ``config.euler_dt``.
    :param action_mode: replaces ``config.action_mode`` when given.
    :param initial_phases: the start pattern of φ as one relative phase per leg (cycles behind FL); None: the
        canonical ``config.init_gait``.
    """

    action_dim: int = ACTION_DIM
    obs_dim: int = OBS_DIM
    angular_params: tuple[str, ...] = ("phi",)
    """The :meth:`params` that are angles (rad, wrapping at ±π): reported as circular time means."""

    def __init__(self, n_envs: int, stance, joint_low, joint_high, config: HopfConfig = HopfConfig(),
                 dt: float = 0.01, action_mode: str | None = None,
                 initial_phases: Sequence[float] | None = None) -> None:
        if action_mode is not None:

            config = attrs.evolve(config, action_mode=action_mode)
        if int(n_envs) != n_envs or n_envs < 1:
            raise FieldError(_FILE, "n_envs", n_envs, "an integer ≥ 1")
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise FieldError(_FILE, "dt", dt, "a control period > 0 s")
        n = int(n_envs)
        self.n_envs = n
        self.dt = float(dt)
        self.config = config
        self._n_sub, self._h = substeps(self.dt, config.euler_dt)
        self.stance = _per_env("stance", stance, n)
        self.joint_low = _per_env("joint_low", joint_low, n)
        self.joint_high = _per_env("joint_high", joint_high, n)
        for j, jt in enumerate(LEG_JOINTS):
            bad = np.nonzero(self.joint_low[:, j] >= self.joint_high[:, j])[0]
            if bad.size:
                e = int(bad[0])
                raise FieldError(_FILE, f"joint_limits[{e}].{jt}", [self.joint_low[e, j], self.joint_high[e, j]],
                                 "low < high (rad)", "empty joint range")
        # offset bounds: the joint limits; hip-roll also mirrored onto the right legs when mirroring
        b_low, b_high = self.joint_low.copy(), self.joint_high.copy()
        if config.mirror_right_hip_roll:
            b_low[:, 0] = np.maximum(self.joint_low[:, 0], -self.joint_high[:, 0])
            b_high[:, 0] = np.minimum(self.joint_high[:, 0], -self.joint_low[:, 0])
        for j, jt in enumerate(LEG_JOINTS):
            bad = np.nonzero((self.stance[:, j] < b_low[:, j]) | (self.stance[:, j] > b_high[:, j]))[0]
            if bad.size:
                e = int(bad[0])
                raise FieldError(_FILE, f"stance[{e}].{jt}", float(self.stance[e, j]),
                                 f"within [{b_low[e, j]:.4g}, {b_high[e, j]:.4g}] rad", "stance outside the joint limits")
        # packed parameter bounds (n, 14) in action order; φ entries are wrapped, not clamped
        lo = np.zeros((n, ACTION_DIM))
        hi = np.zeros((n, ACTION_DIM))
        lo[:, I_OMEGA], hi[:, I_OMEGA] = config.omega_range
        lo[:, I_MU], hi[:, I_MU] = config.mu_range
        lo[:, I_PHI], hi[:, I_PHI] = -math.pi, math.pi
        lo[:, I_S], hi[:, I_S] = config.scale_range
        lo[:, I_B], hi[:, I_B] = b_low, b_high
        self.param_low, self.param_high = lo, hi
        #: per-step increment (n, 14) for |a| = 1: a fixed fraction of each parameter's range
        self.increment = config.increment_fraction * (hi - lo)
        self.increment[:, I_S] = config.increment_scale
        self.increment[:, I_B] = config.increment_offset
        self._obs_spread = config.obs_spread_increments * self.increment[:, OBS_PARAM_ORDER]
        self.fused = fused.AVAILABLE
        """Step and observe through the JIT kernels (:mod:`glamdring_controller_hopf.fused`); False: numpy."""
        self._trig = np.zeros((n, 12))
        self._trig_valid = False  # cos/sin of the phase parameters as the last fused step left them
        self._is_phi = np.zeros(ACTION_DIM, dtype=bool)
        self._is_phi[I_PHI] = True
        self.action_low = -np.ones(ACTION_DIM, dtype=np.float32)
        self.action_high = np.ones(ACTION_DIM, dtype=np.float32)
        # initial packed parameters
        p0 = np.zeros((n, ACTION_DIM))
        p0[:, I_OMEGA] = config.omega_init
        p0[:, I_MU] = config.mu_init
        p0[:, I_PHI] = (canonical_phase_matrix(config.init_gait) if initial_phases is None
                        else _start_matrix(initial_phases))[UPPER]
        p0[:, I_S] = config.init_scales
        p0[:, I_B] = self.stance
        self._p0 = p0
        self._p = p0.copy()
        self.x = np.zeros((n, N_OSC))
        self.y = np.zeros((n, N_OSC))
        self.reset()

    # ------------------------------------------------------------------ parameters

    @property
    def phi(self) -> np.ndarray:
        """Current phase matrices (n, 4, 4) in rad: upper triangle in (−π, π], lower = −upper, diagonal 0."""
        return skew_from_upper(self._p[:, I_PHI])

    def params(self) -> dict[str, np.ndarray]:
        """Copies of ``omega`` (n,) rad/s, ``mu`` (n,), ``phi`` (n, 4, 4) rad, ``s`` (n, 3) rad/unit, ``b`` (n, 3) rad."""
        return {
            "omega": self._p[:, I_OMEGA].copy(),
            "mu": self._p[:, I_MU].copy(),
            "phi": self.phi,
            "s": self._p[:, I_S].copy(),
            "b": self._p[:, I_B].copy(),
        }

    def packed_params(self) -> np.ndarray:
        """Copy of the current parameters (n, 14) in action order (see ``config.ACTION_NAMES``)."""
        return self._p.copy()

    def set_params(self, mask: np.ndarray | None = None, *, omega=None, mu=None, phi=None, s=None, b=None,
                   as_initial: bool = False) -> None:
        """Overwrite parameters of the masked envs (e.g. a learned design being re-evaluated).

        Values are broadcast to the masked envs, clamped to their ranges; ``phi`` is a (…, 4, 4) matrix whose
        upper triangle is used (wrapped into (−π, π]). With ``as_initial`` they also become what
        :meth:`reset` restores.
        """
        m = self._mask(mask)
        p = self._p[m].copy()
        if omega is not None:
            p[:, I_OMEGA] = np.broadcast_to(np.asarray(omega, dtype=float), p.shape[:1])
        if mu is not None:
            p[:, I_MU] = np.broadcast_to(np.asarray(mu, dtype=float), p.shape[:1])
        if phi is not None:
            ph = np.asarray(phi, dtype=float)
            if ph.shape[-2:] != (N_OSC, N_OSC):
                raise FieldError(_FILE, "phi", ph.shape, "a 4×4 phase matrix in rad", "wrong shape")
            p[:, I_PHI] = np.broadcast_to(wrap_phase(ph[..., UPPER[0], UPPER[1]]), (p.shape[0], 6))
        if s is not None:
            p[:, I_S] = np.broadcast_to(np.asarray(s, dtype=float), (p.shape[0], 3))
        if b is not None:
            p[:, I_B] = np.broadcast_to(np.asarray(b, dtype=float), (p.shape[0], 3))
        if not np.all(np.isfinite(p)):
            raise FieldError(_FILE, "params", "non-finite", "finite parameter values", "not finite")
        self._p[m] = self._clamp(p, m)
        self._trig_valid = False
        if as_initial:
            self._p0[m] = self._p[m]

    def use_reference_path(self) -> None:
        """Step and observe through numpy from now on (:class:`glamdring_core.env.controller.ReferencePath`)."""
        self.fused = False

    @staticmethod
    def default_stance(l_upper: float, l_lower: float) -> np.ndarray:
        """:func:`glamdring_controller_hopf.trace.default_stance` (:class:`glamdring_core.env.controller.OpenLoopTrace`)."""

        return default_stance(l_upper, l_lower)

    @staticmethod
    def open_loop_targets(seconds: float, omega: float, mu: float, gait: str, *, stance: np.ndarray,
                          rng: np.random.Generator | None):
        """:func:`open_loop_targets` with the default config
        (:class:`glamdring_core.env.controller.OpenLoopTrace`)."""

        return open_loop_targets(seconds, omega, mu, gait, stance=stance, rng=rng)

    def _clamp(self, p: np.ndarray, m: np.ndarray) -> np.ndarray:
        out = np.clip(p, self.param_low[m], self.param_high[m])
        out[:, self._is_phi] = wrap_phase(p[:, self._is_phi])
        return out

    # ------------------------------------------------------------------ state

    def _mask(self, mask) -> np.ndarray:
        if mask is None:
            return np.ones(self.n_envs, dtype=bool)
        m = np.asarray(mask, dtype=bool)
        if m.shape != (self.n_envs,):
            raise ValueError(f"mask must have shape ({self.n_envs},), got {m.shape}")
        return m

    def reset(self, mask: np.ndarray | None = None, rng: np.random.Generator | None = None) -> None:
        """Restore the initial parameters of the masked envs and put their oscillators on the locked limit cycle.

        Oscillator ``i`` starts at phase ``θ_i = −φ_0i`` (leg 0 at phase 0; ``φ_0i = θ_0 − θ_i``) and the
        radius of the locked forward-Euler limit cycle (≈ √(μ + 3k/α), see ``dynamics.euler_limit_cycle``). With
        ``rng`` each phase gets N(0, ``init_phase_noise``) rad and each radius a factor 1 + N(0, ``init_radius_noise``).
        """
        m = self._mask(mask)
        k = int(m.sum())
        if k == 0:
            return
        self._p[m] = self._p0[m]
        self._trig_valid = False
        cfg = self.config
        if rng is not None and (cfg.init_param_noise > 0 or cfg.init_offset_noise > 0):
            p = self._p[m]
            rel = np.concatenate([[I_OMEGA, I_MU], I_S])
            p[:, rel] *= 1.0 + rng.normal(0.0, cfg.init_param_noise, size=(k, rel.size))
            p[:, I_B] += rng.normal(0.0, cfg.init_offset_noise, size=(k, I_B.size))
            self._p[m] = self._clamp(p, m)
        theta = -self.phi[m][:, 0, :]
        r0, _ = euler_limit_cycle(self._p[m, I_OMEGA], self._p[m, I_MU], self.config.alpha,
                                  self.config.coupling, self._h)
        radius = np.repeat(r0[:, None], N_OSC, axis=1)
        if rng is not None:
            theta = theta + rng.normal(0.0, self.config.init_phase_noise, size=(k, N_OSC))
            radius = radius * (1.0 + rng.normal(0.0, self.config.init_radius_noise, size=(k, N_OSC)))
        self.x[m] = radius * np.cos(theta)
        self.y[m] = radius * np.sin(theta)

    def set_state(self, x, y, mask: np.ndarray | None = None) -> None:
        """Overwrite the oscillator states (each broadcastable to (k, 4) for the k masked envs)."""
        m = self._mask(mask)
        xs = np.broadcast_to(np.asarray(x, dtype=float), (int(m.sum()), N_OSC))
        ys = np.broadcast_to(np.asarray(y, dtype=float), (int(m.sum()), N_OSC))
        if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))):
            raise ValueError("oscillator states must be finite")
        self.x[m], self.y[m] = xs, ys

    # ------------------------------------------------------------------ stepping

    def step(self, action: np.ndarray) -> np.ndarray:
        """Apply increments ``a`` ∈ [−1, 1]^14 (n, 14), integrate one control period, return targets (n, 12) rad.

        ``param ← clamp(param + a · increment)`` (φ entries wrap into (−π, π] instead); entries of ``a``
        outside [−1, 1] are clipped. In ``"target"`` mode (``HopfConfig.action_mode``) ``a`` names a target and
        the parameter moves toward it by at most one increment. Parameters are updated before the oscillators are integrated.
        """
        a = np.asarray(action, dtype=float)
        if a.shape != (self.n_envs, ACTION_DIM):
            raise ValueError(f"action must have shape ({self.n_envs}, {ACTION_DIM}), got {a.shape}")
        if self.fused:
            return self._step_fused(np.ascontiguousarray(a))
        if not np.all(np.isfinite(a)):
            raise ValueError("action contains NaN or inf")
        a = np.clip(a, -1.0, 1.0)
        self._trig_valid = False
        everyone = np.ones(self.n_envs, dtype=bool)
        if self.config.action_mode == "target":
            target = self._clamp(self._p0 + a * self.config.target_spread_increments * self.increment, everyone)
            delta = target - self._p
            delta[:, self._is_phi] = wrap_phase(delta[:, self._is_phi])
            self._p = self._clamp(self._p + np.clip(delta, -self.increment, self.increment), everyone)
        else:
            self._p = self._clamp(self._p + a * self.increment, everyone)
        self.advance()
        return self.targets()

    def _step_fused(self, a: np.ndarray) -> np.ndarray:
        """:meth:`step` by the JIT kernel (:mod:`glamdring_controller_hopf.fused`): the same numbers, one call."""
        cfg = self.config
        targets = np.empty((self.n_envs, 3 * N_OSC))
        if not fused.step(a, self._p, self._p0, self.param_low, self.param_high, self.increment, self._is_phi,
                          cfg.action_mode == "target", float(cfg.target_spread_increments), self.x, self.y,
                          self._n_sub, self._h, float(cfg.alpha), float(cfg.coupling), _IU, _JU,
                          HIP_ROLL_SIGN if cfg.mirror_right_hip_roll else _NO_MIRROR, self.joint_low, self.joint_high,
                          bool(cfg.clip_targets), targets, self._trig):
            raise ValueError("action contains NaN or inf")
        self._trig_valid = True
        return targets

    def advance(self) -> None:
        """Integrate the oscillators over one control period ``dt`` with the current parameters."""
        omega, mu, phi = self._p[:, I_OMEGA], self._p[:, I_MU], self.phi
        x, y = self.x, self.y
        for _ in range(self._n_sub):
            x, y = euler_step(x, y, omega, mu, phi, self.config.alpha, self.config.coupling, self._h)
        self.x, self.y = x, y

    def leg_phases(self) -> np.ndarray:
        """Oscillator phases θ_i = atan2(y_i, x_i) (rad), shape (n, 4), legs FL, FR, RL, RR."""
        return np.arctan2(self.y, self.x)

    def set_initial_gait(self, stroke: float, heights: np.ndarray, omega: float | None = None) -> None:
        """Morphology-aware start: joint-map scales s_hp = s_k = ``stroke`` / (r₀ · h) (hip roll 0), r₀ the locked
        oscillator radius after reset and h each env's stance height (m), so every body starts with the same foot
        excursion (m); ``omega`` (rad/s) the initial frequency when given. Both become what :meth:`reset` restores."""
        radius = np.sqrt(np.mean(self.x**2 + self.y**2, axis=1))
        s_leg = stroke / (radius * np.asarray(heights, dtype=float))
        scales = np.stack([np.zeros_like(s_leg), s_leg, s_leg], axis=1)
        if omega is not None:
            self.set_params(s=scales, omega=omega, as_initial=True)
        else:
            self.set_params(s=scales, as_initial=True)

    def targets(self) -> np.ndarray:
        """Joint targets (n, 12) in rad of the current state and parameters (clipped to the joint limits if
        ``config.clip_targets``)."""
        q = joint_targets(self.x, self.y, self._p[:, I_S], self._p[:, I_B], self.config.mirror_right_hip_roll)
        if self.config.clip_targets:
            q = np.clip(q, np.tile(self.joint_low, (1, N_OSC)), np.tile(self.joint_high, (1, N_OSC)))
        return q

    def observation(self) -> np.ndarray:
        """float32 (n, 28): x_FL..x_RR, y_FL..y_RR, cos φ01..cos φ23, sin φ01..sin φ23, then ω, μ, s_hr, s_hp, s_k,
        b_hr, b_hp, b_k each as (p − p₀) / (``obs_spread_increments`` · increment), p₀ the start value.

        Phases are observed as (cos φ, sin φ): the trot's entries sit at ±π, where the wrapped angle jumps from +π
        to −π on the smallest increment. The other parameters are observed relative to their start, in units of
        the moves that matter rather than their full ranges (``docs/cpg.md``)."""
        if self.fused:
            out = np.empty((self.n_envs, OBS_DIM), dtype=np.float32)
            return fused.observation(self._p, self._p0, self.x, self.y, OBS_PARAM_ORDER, self._obs_spread,
                                     self._trig, self._trig_valid, out)
        phi = self._p[:, I_PHI]
        rel = (self._p[:, OBS_PARAM_ORDER] - self._p0[:, OBS_PARAM_ORDER]) / self._obs_spread
        return np.concatenate([self.x, self.y, np.cos(phi), np.sin(phi), rel], axis=1).astype(np.float32)


def open_loop_targets(seconds: float, omega: float = 5.0, mu: float = 1.0, gait: str = "trot", *,
                      stance=None, joint_low=DEFAULT_JOINT_LOW, joint_high=DEFAULT_JOINT_HIGH, s=None,
                      config: HopfConfig = HopfConfig(), dt: float = 0.01,
                      rng: np.random.Generator | None = None) -> CPGTrace:
    """Run the CPG alone with fixed parameters (zero increments) for ``seconds`` s.

    :param omega: ω in rad/s, within ``config.omega_range``. :param mu: μ within ``config.mu_range``.
    :param gait: canonical gait for φ (walk, trot, pace, bound).
    :param stance: [hr, hp, k] offsets in rad (default :func:`default_stance`).
    :param s: scales (s_hr, s_hp, s_k) in rad/unit (default the config's initial scales).
    :param rng: perturbs the initial state (see :meth:`HopfCPG.reset`); ``None`` starts exactly on the cycle.
    :raises FieldError: for an out-of-range ω, μ, ``seconds`` or an unknown gait.
    """
    lo_w, hi_w = config.omega_range
    lo_m, hi_m = config.mu_range
    if not (np.isfinite(omega) and lo_w <= omega <= hi_w):
        raise FieldError("<cli>", "omega", omega, f"[{lo_w:g}, {hi_w:g}] rad/s", "out of range")
    if not (np.isfinite(mu) and lo_m <= mu <= hi_m):
        raise FieldError("<cli>", "mu", mu, f"[{lo_m:g}, {hi_m:g}]", "out of range")
    if gait not in GAIT_NAMES:
        raise FieldError("<cli>", "gait", gait, f"one of {', '.join(GAIT_NAMES)}", "unknown gait")
    if not (np.isfinite(seconds) and 0 < seconds <= 600):
        raise FieldError("<cli>", "seconds", seconds, "(0, 600] s", "out of range")
    stance = default_stance() if stance is None else np.asarray(stance, dtype=float)
    cpg = HopfCPG(1, stance, joint_low, joint_high, config=config, dt=dt)
    cpg.set_params(omega=omega, mu=mu, phi=canonical_phase_matrix(gait), s=s, as_initial=True)
    cpg.reset(rng=rng)
    steps = int(round(seconds / dt))
    xs, ys, qs = [cpg.x[0].copy()], [cpg.y[0].copy()], [cpg.targets()[0]]
    zero = np.zeros((1, ACTION_DIM))
    for _ in range(steps):
        qs.append(cpg.step(zero)[0])
        xs.append(cpg.x[0].copy())
        ys.append(cpg.y[0].copy())
    p = cpg.params()
    return CPGTrace(t=np.arange(steps + 1) * dt, x=np.array(xs), y=np.array(ys), targets=np.array(qs),
                    omega=float(p["omega"][0]), mu=float(p["mu"][0]), gait=gait, phi=p["phi"][0],
                    s=p["s"][0], b=p["b"][0], dt=dt)
