"""The simulator backend contract and the engine-independent batched machinery every backend shares.

A backend simulates ``n_envs`` quadrupeds (one :class:`~glamdring_core.robot.description.RobotDescription` each; link
lengths and motors may differ per env) and steps them with joint-position targets through a PD law whose torque is
clipped at every physics substep to the assigned motor's speed-dependent envelope:

    τ = clip(kp (q* − q) − kd q̇, −τ_max(|q̇|), +τ_max(|q̇|))

:class:`BatchBackend` implements that law, the envelope tables, electrical power, fall/invalid rules, reset noise and
the body-frame readouts once, vectorised over all envs and joints; an engine plugin only supplies five small
methods (read joint state, apply torques and step, read base state, read contacts, write a reset state). The
contract itself is :class:`Backend` (a Protocol): see ``docs/simulators.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import attrs
import numpy as np

from glamdring_core.actuators.model import Actuator
from glamdring_core.base.errors import FieldError
from glamdring_core.base.layout import JointLayout
from glamdring_core.robot.description import RobotDescription
from glamdring_core.sim.terrain import SPAWN_Y


def _positive(_inst: Any, attribute: attrs.Attribute, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise FieldError("<sim>", f"sim.{attribute.name}", value, "a finite number > 0")


@attrs.frozen
class SimConfig:
    """Physics and termination settings shared by every backend (SI units)."""

    physics_dt: float = attrs.field(default=0.005, validator=_positive)
    """Physics timestep (s). 5 ms: the paper's 100 Hz control with two substeps; stable for the PD gains used."""
    control_dt: float = attrs.field(default=0.01, validator=_positive)
    """Control period (s), an integer multiple of ``physics_dt``. 10 ms = the paper's 100 Hz CPG/policy rate."""
    gravity: float = attrs.field(default=9.81, validator=_positive)
    """Gravitational acceleration magnitude (m/s²), along −z."""
    friction: float = attrs.field(default=1.0, validator=_positive)
    """Foot/trunk–ground sliding friction coefficient (dimensionless); rubber on concrete ≈ 0.8–1.0."""
    fall_tilt: float = attrs.field(default=1.0, validator=_positive)
    """Fall when the trunk's z axis is more than this (rad, ≈ 57°) from vertical."""
    fall_height_fraction: float = attrs.field(default=0.5, validator=_positive)
    """Fall when the base height drops below this fraction of the variant's standing height."""
    explode_speed: float = attrs.field(default=100.0, validator=_positive)
    """Invalid when any joint or base angular speed exceeds this (rad/s): no catalogue motor reaches 50 rad/s."""
    explode_lin_speed: float = attrs.field(default=20.0, validator=_positive)
    """Invalid when the base linear speed exceeds this (m/s): a walking quadruped of this size never does."""
    terrain: Any = None
    """The ground (:class:`glamdring_core.sim.terrain.Terrain`, ``[task] terrain``); None or flat: the plane."""
    reset_base_vel_scale: float = attrs.field(default=0.5, validator=_positive)
    """Reset noise: base linear velocity is uniform in ±``noise × scale`` m/s and angular in ±``noise × scale``
    rad/s per axis (``noise`` is the joint-angle noise in rad passed to ``reset``)."""

    def __attrs_post_init__(self) -> None:
        ratio = self.control_dt / self.physics_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise FieldError(
                "<sim>", "sim.control_dt", self.control_dt, f"an integer multiple of physics_dt = {self.physics_dt} s"
            )

    @property
    def substeps(self) -> int:
        """Physics substeps per control step."""
        return int(round(self.control_dt / self.physics_dt))


@attrs.frozen
class BatchState:
    """Preallocated batched readouts, refilled in place by every ``reset``/``step`` (n = n_envs).

    Velocities are in the body frame; ``base_pos`` is relative to the env's own spawn origin (x, y) and the ground
    (z). Joint arrays are in the order of the robots' :class:`~glamdring_core.base.layout.JointLayout` (leg-major: every
    joint type of the first leg, then of the next); ``n_joints`` and ``n_legs`` are its counts.
    """

    base_lin_vel: np.ndarray  #: (n, 3) m/s, body frame
    base_ang_vel: np.ndarray  #: (n, 3) rad/s, body frame
    projected_gravity: np.ndarray  #: (n, 3) unit gravity direction in the body frame ((0, 0, −1) upright)
    base_height: np.ndarray  #: (n,) m, trunk centre above the ground
    base_pos: np.ndarray  #: (n, 3) m
    base_quat: np.ndarray  #: (n, 4) world orientation (w, x, y, z)
    q: np.ndarray  #: (n, n_joints) rad
    qd: np.ndarray  #: (n, n_joints) rad/s
    tau: np.ndarray  #: (n, n_joints) N·m applied at the last substep (after envelope clipping)
    power: np.ndarray  #: (n, n_joints) W electrical per actuator, mean over the substeps of the last step
    foot_contact: np.ndarray  #: (n, n_legs) bool
    trunk_contact: np.ndarray  #: (n,) bool, trunk touches the ground
    fallen: np.ndarray  #: (n,) bool: tilt > fall_tilt or height < fraction × standing or trunk contact (or invalid)
    invalid: np.ndarray  #: (n,) bool: NaN/Inf or exploding state at this step; the env has been reset to stance

    @classmethod
    def empty(cls, n: int, layout: JointLayout) -> BatchState:
        """Zero-filled arrays for ``n`` envs of robots with joint layout ``layout``."""
        f = lambda *s: np.zeros(s, dtype=np.float64)  # noqa: E731
        b = lambda *s: np.zeros(s, dtype=bool)  # noqa: E731
        nj, nl = layout.n_joints, layout.n_legs
        st = cls(f(n, 3), f(n, 3), f(n, 3), f(n), f(n, 3), f(n, 4), f(n, nj), f(n, nj), f(n, nj), f(n, nj),
                 b(n, nl), b(n), b(n), b(n))
        st.base_quat[:, 0] = 1.0
        st.projected_gravity[:, 2] = -1.0
        return st


@runtime_checkable
class Backend(Protocol):
    """What a simulator plugin's ``factory(robots, sim_config, seed)`` returns.

    ``n_joints`` and ``n_legs`` below are the counts of the robots' joint layout (:func:`robots_layout`).
    """

    n_envs: int
    robots: list[RobotDescription]
    sim_config: SimConfig
    state: BatchState
    invalid_count: int

    def reset(self, mask: np.ndarray | None = None, noise: float = 0.0, rng: np.random.Generator | None = None) -> BatchState:
        """Reset the envs in ``mask`` ((n,) bool; all if None) to the stance state, joint angles perturbed by
        U(±noise) rad and base velocities by U(±noise × reset_base_vel_scale); returns :attr:`state`."""
        ...

    def step(self, q_target: np.ndarray) -> BatchState:
        """Advance one control step with joint targets ``q_target`` ((n, n_joints) float64, rad); returns :attr:`state`."""
        ...

    def set_gains(self, kp: np.ndarray, kd: np.ndarray) -> None:
        """Replace the PD gains ((n, n_joints) or (n_joints,) arrays, N·m/rad and N·m·s/rad)."""
        ...

    def close(self) -> None:
        """Release engine resources."""
        ...


# ---------------------------------------------------------------------------------------------------------
# Vectorised actuator machinery
# ---------------------------------------------------------------------------------------------------------

#: Number of speed samples of each envelope table (over [0, ω_top]).
ENVELOPE_TABLE_POINTS = 8192
#: Speed (rad/s) beyond which every envelope is taken as zero if it has not reached zero earlier.
ENVELOPE_MAX_SPEED = 300.0


class ActuatorBank:
    """The actuators of every (env, joint), tabulated once so clipping and power are vectorised.

    Envelope: each distinct actuator's ``max_torque`` is sampled on a uniform grid of :data:`ENVELOPE_TABLE_POINTS`
    speeds in ``[0, ω_top]`` (ω_top = the largest speed where any envelope is still positive, + 10 %) and made
    non-increasing; the limit at ``|q̇|`` is the table value at the *next* grid point, which for a non-increasing
    envelope never exceeds the true ``max_torque(|q̇|)`` (error ≤ slope × ω_top / points, ≈ 0.1 N·m for the
    back-EMF line of a 120 N·m unit, exactly zero on the current-limited plateau). Speeds beyond ω_top give 0.

    Power: ``electrical_power`` is called once per distinct actuator per control step, on all substeps' (τ, q̇)
    stacked — no per-env Python work.
    """

    def __init__(self, actuators: Sequence[Sequence[Any]]) -> None:
        """:param actuators: per env, the actuator object of every joint in joint order (all rows the same length)."""
        n = len(actuators)
        widths = {len(row) for row in actuators}
        if len(widths) > 1:
            raise FieldError("<sim>", "actuators", sorted(widths), "the same number of joints in every env")
        uniq: list[Any] = []
        index = np.zeros((n, widths.pop() if widths else 0), dtype=np.int64)
        for i, row in enumerate(actuators):
            for j, act in enumerate(row):
                for k, u in enumerate(uniq):
                    if u is act:
                        index[i, j] = k
                        break
                else:
                    uniq.append(act)
                    index[i, j] = len(uniq) - 1
        self.unique = uniq
        self.index = index
        coarse = np.linspace(0.0, ENVELOPE_MAX_SPEED, 30001)
        top = 0.0
        for u in uniq:
            t = np.asarray(u.max_torque(coarse), dtype=float)
            pos = np.nonzero(t > 0)[0]
            top = max(top, coarse[pos[-1]] if pos.size else 0.0)
        self.omega_top = max(1.1 * top, 1e-3)
        grid = np.linspace(0.0, self.omega_top, ENVELOPE_TABLE_POINTS)
        self.inv_dw = (ENVELOPE_TABLE_POINTS - 1) / self.omega_top
        tables = []
        for u in uniq:
            t = np.clip(np.asarray(u.max_torque(grid), dtype=float), 0.0, None)
            tables.append(np.minimum.accumulate(t))
        table = np.stack(tables)
        # one extra zero column for speeds beyond ω_top
        self.table = np.concatenate([table, np.zeros((len(uniq), 1))], axis=1).ravel()
        self.row_offset = index * (ENVELOPE_TABLE_POINTS + 1)
        self.masks = [index == k for k in range(len(uniq))]
        self.power_model = self._power_model()

    def _power_model(self) -> dict[str, np.ndarray] | None:
        """Per-(env, joint) constants of ``Actuator.electrical_power`` (efficiency η, η·Kt_joint, terminal resistance,
        regen) for a fused engine path, or None when some actuator computes its power another way."""

        if not all(type(u).electrical_power is Actuator.electrical_power for u in self.unique):
            return None
        pick = lambda f: np.array([f(u) for u in self.unique])[self.index]  # noqa: E731
        return {"efficiency": pick(lambda u: float(u.efficiency)),
                "efficiency_kt": pick(lambda u: float(u.efficiency * u.kt_joint)),
                "resistance": pick(lambda u: float(u.terminal_resistance)), "regen": pick(lambda u: bool(u.regen))}

    def max_torque(self, qd: np.ndarray) -> np.ndarray:
        """(n, n_joints) torque limit (N·m) at joint speeds ``qd`` (rad/s)."""
        k = np.abs(qd) * self.inv_dw
        np.nan_to_num(k, copy=False, nan=ENVELOPE_TABLE_POINTS, posinf=ENVELOPE_TABLE_POINTS)
        idx = np.minimum(k.astype(np.int64) + 1, ENVELOPE_TABLE_POINTS)
        return self.table[self.row_offset + idx]

    def power(self, tau: np.ndarray, qd: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Mean electrical power (W) over the leading (substep) axis of ``tau``/``qd`` (S, n, n_joints), into ``out``."""
        if len(self.unique) == 1:
            out[:] = np.asarray(self.unique[0].electrical_power(tau, qd)).mean(axis=0)
            return out
        for u, m in zip(self.unique, self.masks, strict=True):
            out[m] = np.asarray(u.electrical_power(tau[:, m], qd[:, m])).mean(axis=0)
        return out


# ---------------------------------------------------------------------------------------------------------
# Quaternion helpers (w, x, y, z), vectorised
# ---------------------------------------------------------------------------------------------------------


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (explicit: ``np.cross`` costs ~5× more on small batches)."""
    out = np.empty_like(b)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def quat_rotate(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` (n, 3) by unit quaternions ``quat`` (n, 4, w x y z): R v."""
    w = quat[:, :1]
    u = quat[:, 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def quat_rotate_inverse(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate world vectors ``v`` (n, 3) into the frames with world orientation ``quat`` (n, 4): Rᵀ v."""
    w = quat[:, :1]
    u = -quat[:, 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


# ---------------------------------------------------------------------------------------------------------
# Shared batched backend
# ---------------------------------------------------------------------------------------------------------


def robots_layout(robots: Sequence[Any]) -> JointLayout:
    """The joint layout shared by ``robots`` (each one's ``layout``). A batch steps one joint array shape, so differing
    layouts are an error."""
    layouts = {r.layout for r in robots}
    if len(layouts) != 1:
        raise FieldError("<sim>", "robots", sorted(str(x) for x in layouts), "robots of one joint layout per batch")
    return layouts.pop()


class BatchBackend:
    """Engine-independent part of a backend; engine plugins subclass it and implement the ``_engine_*`` methods.

    Subclass hooks (all vectorised over envs on the engine side as far as the engine allows):

    * ``_engine_joint_state(q, qd)``: fill (n, n_joints) joint angles/speeds from the engine.
    * ``_engine_step(tau)``: apply (n, n_joints) joint torques and advance every env one physics step.
    * ``_engine_base_state(pos, quat, lin_vel_world, ang_vel_world)``: fill base readouts (world frame, pos relative
      to each env's origin).
    * ``_engine_contacts(foot, trunk)``: fill (n, n_legs) / (n,) contact flags.
    * ``_engine_reset(idx, q, qd, base_pos, base_quat, lin_vel_world, ang_vel_world)``: write a state for envs idx.
    """

    def __init__(self, robots: Sequence[RobotDescription], sim_config: SimConfig | None = None, seed: int = 0) -> None:
        if len(robots) == 0:
            raise FieldError("<sim>", "robots", [], "a non-empty list of RobotDescription")
        self.robots = list(robots)
        self.n_envs = len(self.robots)
        self.sim_config = sim_config if sim_config is not None else SimConfig()
        self.rng = np.random.default_rng(seed)
        self.invalid_count = 0
        n, S = self.n_envs, self.sim_config.substeps
        self.layout = robots_layout(self.robots)
        """The joint layout every env's robot shares (:func:`robots_layout`)."""
        self.state = BatchState.empty(n, self.layout)
        self.kp = np.stack([r.kp_vector() for r in self.robots])
        self.kd = np.stack([r.kd_vector() for r in self.robots])
        self.q_stance = np.stack([r.q_stance() for r in self.robots])
        self.limits = np.stack([r.limits_array() for r in self.robots])
        self.standing_height = np.array([r.standing_height for r in self.robots])
        self.bank = ActuatorBank([r.joint_actuators() for r in self.robots])
        nj = self.layout.n_joints
        self._tau_buf = np.zeros((S, n, nj))
        self._qd_buf = np.zeros((S, n, nj))
        self._lin_w = np.zeros((n, 3))
        self._ang_w = np.zeros((n, 3))
        self._err = np.zeros((n, nj))
        self._cos_tilt = math.cos(self.sim_config.fall_tilt)

    # ----- contract -----
    def set_gains(self, kp: np.ndarray, kd: np.ndarray) -> None:
        """Replace PD gains: (n, n_joints) or (n_joints,) arrays (N·m/rad, N·m·s/rad)."""
        shape = (self.n_envs, self.layout.n_joints)
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), shape).copy()
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), shape).copy()

    def reset(self, mask: np.ndarray | None = None, noise: float = 0.0, rng: np.random.Generator | None = None) -> BatchState:
        """Reset envs in ``mask`` (all if None) to stance, optionally perturbed; see :class:`Backend`."""
        idx = np.arange(self.n_envs) if mask is None else np.flatnonzero(np.asarray(mask, dtype=bool))
        if idx.size:
            self._reset_idx(idx, float(noise), rng if rng is not None else self.rng)
        self._refresh(fill_power=False)
        st = self.state
        if idx.size:
            st.tau[idx] = 0.0
            st.power[idx] = 0.0
            st.invalid[idx] = False
        return st

    def step(self, q_target: np.ndarray) -> BatchState:
        """One control step of the clipped PD law; see :class:`Backend`."""
        qt = np.asarray(q_target, dtype=np.float64)
        if qt.shape != (self.n_envs, self.layout.n_joints):
            raise FieldError("<sim>", "q_target", qt.shape, f"an array of shape ({self.n_envs}, {self.layout.n_joints})")
        st = self.state
        invalid = self._advance(qt)
        if invalid.any():
            idx = np.flatnonzero(invalid)
            self.invalid_count += int(idx.size)
            self._reset_idx(idx, 0.0, self.rng)
            self._refresh(fill_power=False)
            st.tau[idx] = 0.0
            st.power[idx] = 0.0
            st.fallen[idx] = True
        st.invalid[:] = invalid
        return st

    def _advance(self, qt: np.ndarray) -> np.ndarray:
        """The physics of one control step with targets ``qt`` (a row with a non-finite entry holds the stance
        instead): every substep's clipped PD torque and engine step, then the power and the state read-back; returns
        the (n,) flags of bad target rows and non-finite/exploding states. An engine may override it with a fused
        path that computes the same numbers (``sim_mujoco``'s ``fused`` route)."""
        bad = np.asarray(~np.isfinite(qt).all(axis=1), dtype=bool)
        if bad.any():
            qt = np.where(bad[:, None], self.q_stance, qt)
        st = self.state
        q, qd, err = st.q, st.qd, self._err
        for s in range(self.sim_config.substeps):
            self._engine_joint_state(q, qd)
            np.subtract(qt, q, out=err)
            tau = self._tau_buf[s]
            np.multiply(self.kp, err, out=tau)
            tau -= self.kd * qd
            lim = self.bank.max_torque(qd)
            np.clip(tau, -lim, lim, out=tau)
            np.nan_to_num(tau, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
            self._qd_buf[s] = qd
            self._engine_step(tau)
        st.tau[:] = self._tau_buf[-1]
        self.bank.power(self._tau_buf, self._qd_buf, st.power)
        self._refresh(fill_power=True)
        return bad | self._check_invalid()

    def close(self) -> None:
        """Release engine resources (nothing by default)."""

    def push(self, mask: np.ndarray, dv: np.ndarray) -> None:
        """Add ``dv`` (n, 3) m/s, world frame, to the trunk velocity of the masked envs, keeping every other state:
        an impulse of ``m·dv`` on the trunk (the randomised evaluation's pushes). Engine-independent: it rewrites
        the state through the engine's reset method."""
        idx = np.flatnonzero(np.asarray(mask, dtype=bool))
        if idx.size == 0:
            return
        n, nj = self.n_envs, self.state.q.shape[1]
        q, qd = np.empty((n, nj)), np.empty((n, nj))
        pos, quat, lin, ang = np.empty((n, 3)), np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3))
        self._engine_joint_state(q, qd)
        self._engine_base_state(pos, quat, lin, ang)
        self._engine_reset(idx, q[idx], qd[idx], pos[idx], quat[idx], lin[idx] + np.asarray(dv)[idx], ang[idx])

    # ----- internals -----
    def _reset_idx(self, idx: np.ndarray, noise: float, rng: np.random.Generator) -> None:
        k = idx.size
        q = self.q_stance[idx].copy()
        lin = np.zeros((k, 3))
        ang = np.zeros((k, 3))
        if noise > 0:
            q += rng.uniform(-noise, noise, size=q.shape)
            v = noise * self.sim_config.reset_base_vel_scale
            lin = rng.uniform(-v, v, size=(k, 3))
            ang = rng.uniform(-v, v, size=(k, 3))
        lo, hi = self.limits[idx, :, 0], self.limits[idx, :, 1]
        q = np.clip(q, lo, hi)
        pos = np.zeros((k, 3))
        pos[:, 2] = self.standing_height[idx]
        terrain = self.sim_config.terrain
        if noise > 0 and terrain is not None and not terrain.is_flat:

            pos[:, 1] = rng.uniform(-SPAWN_Y, SPAWN_Y, size=k)
        quat = np.zeros((k, 4))
        quat[:, 0] = 1.0
        self._engine_reset(idx, q, np.zeros_like(q), pos, quat, lin, ang)

    def _refresh(self, fill_power: bool) -> None:
        st = self.state
        self._engine_joint_state(st.q, st.qd)
        self._engine_base_state(st.base_pos, st.base_quat, self._lin_w, self._ang_w)
        st.base_height[:] = st.base_pos[:, 2]
        st.base_lin_vel[:] = quat_rotate_inverse(st.base_quat, self._lin_w)
        st.base_ang_vel[:] = quat_rotate_inverse(st.base_quat, self._ang_w)
        g = np.zeros((self.n_envs, 3))
        g[:, 2] = -1.0
        st.projected_gravity[:] = quat_rotate_inverse(st.base_quat, g)
        self._engine_contacts(st.foot_contact, st.trunk_contact)
        st.fallen[:] = (
            (-st.projected_gravity[:, 2] < self._cos_tilt)
            | (st.base_height < self.sim_config.fall_height_fraction * self.standing_height)
            | st.trunk_contact
        )

    def _check_invalid(self) -> np.ndarray:
        st = self.state
        cfg = self.sim_config
        finite = (
            np.isfinite(st.q).all(axis=1)
            & np.isfinite(st.qd).all(axis=1)
            & np.isfinite(st.base_pos).all(axis=1)
            & np.isfinite(self._lin_w).all(axis=1)
            & np.isfinite(self._ang_w).all(axis=1)
        )
        with np.errstate(invalid="ignore"):
            fast = (
                (np.abs(st.qd).max(axis=1) > cfg.explode_speed)
                | (np.abs(self._ang_w).max(axis=1) > cfg.explode_speed)
                | (np.linalg.norm(self._lin_w, axis=1) > cfg.explode_lin_speed)
            )
        return ~finite | fast | self._engine_invalid()

    def _engine_invalid(self) -> np.ndarray:
        """(n,) bool: envs the engine itself flagged (e.g. MuJoCo's automatic reset after a bad state)."""
        return np.zeros(self.n_envs, dtype=bool)

    # ----- engine hooks -----
    def _engine_joint_state(self, q: np.ndarray, qd: np.ndarray) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _engine_step(self, tau: np.ndarray) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _engine_base_state(self, pos, quat, lin_w, ang_w) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _engine_contacts(self, foot: np.ndarray, trunk: np.ndarray) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _engine_reset(self, idx, q, qd, pos, quat, lin_w, ang_w) -> None:  # pragma: no cover - abstract
        raise NotImplementedError
