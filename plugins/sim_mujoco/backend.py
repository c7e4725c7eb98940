"""glamdring plugin ``sim_mujoco``: the MuJoCo batched backend (registered as simulator ``"mujoco"``).

Each env has its own ``MjModel`` (shared between envs with the same :class:`RobotDescription` object) compiled from
the robot description's ``to_mjcf``; the PD law + envelope clipping run over all envs at every physics substep
(see :class:`glamdring_core.sim.backend.BatchBackend`). Three stepping routes:

* ``"fused"`` (default where numba imports): one JIT call per control step does the PD law, the envelope, every
  env's ``mj_step`` (through MuJoCo's C API) and the state read-back (:mod:`glamdring_sim_mujoco.fused`); the same
  numbers as ``loop``, bit for bit.
* ``"loop"``: one ``MjData`` per env, numpy PD/envelope per substep and a Python ``mj_step`` loop reading
  ``qpos``/``qvel`` views env by env (the reference path; ``CPGVecEnv(fused=False)`` selects it).
* ``"rollout"``: one ``mujoco.rollout`` call per substep steps the whole batch from a batched state array
  (``nstep=1``); the state and sensor outputs are batched arrays, so reading q/q̇/contacts needs no per-env Python.

``docs/performance.md`` records the measured speeds of the routes.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco import rollout as _rollout

from glamdring_core.base.errors import FieldError
from glamdring_core.robot.description import RobotDescription
from glamdring_core.sim.backend import (
    ENVELOPE_TABLE_POINTS,
    BatchBackend,
    SimConfig,
    quat_rotate,
    quat_rotate_inverse,
)
from glamdring_core.sim.terrain import compile_with_terrain
from glamdring_sim_mujoco import fused

#: Default stepping route (see module docstring and docs/performance.md): ``fused`` where numba imports.
DEFAULT_ROUTE = "fused" if fused.AVAILABLE else "loop"
ROUTES = ("fused", "loop", "rollout")
#: Threads of the rollout pool. 1: on the 2-core target machine the trainer's other process uses the second core,
#: and at these batch sizes a second thread did not pay for its synchronisation (docs/performance.md).
DEFAULT_THREADS = 1
#: ``time`` written into the batched state before every substep: MuJoCo resets a diverged ``MjData`` to
#: ``time = 0``, so a time below half of this after a step marks an env the engine itself reset.
_TIME_SENTINEL = 1000.0


def compile_model(desc: RobotDescription, cfg: SimConfig) -> mujoco.MjModel:
    """``MjModel`` of one description with the config's timestep, gravity, friction and terrain."""
    m = compile_with_terrain(desc.to_mjcf(friction=cfg.friction, timestep=cfg.physics_dt), cfg.terrain)
    m.opt.gravity[:] = (0.0, 0.0, -cfg.gravity)
    names = desc.joint_names()
    for a in range(m.nu):  # actuator order must equal joint order (docs/calibration.md pitfall)
        j = m.actuator_trnid[a, 0]
        if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) != names[a] or m.jnt_qposadr[j] != 7 + a:
            raise AssertionError(f"actuator {a} does not drive joint {names[a]}")
    return m


class MujocoBackend(BatchBackend):
    """MuJoCo implementation of :class:`glamdring_core.sim.backend.Backend`.

    :param robots: one description per env. :param sim_config: physics settings. :param seed: reset-noise seed.
    :param route: ``"rollout"`` or ``"loop"``. :param nthread: rollout threads (route ``rollout`` only).
    """

    def __init__(
        self,
        robots: Sequence[RobotDescription],
        sim_config: SimConfig | None = None,
        seed: int = 0,
        route: str = DEFAULT_ROUTE,
        nthread: int = DEFAULT_THREADS,
    ) -> None:
        super().__init__(robots, sim_config, seed)
        if route not in ROUTES or (route == "fused" and not fused.AVAILABLE):
            raise FieldError("<sim>", "route", route, "'fused' (needs numba), 'loop' or 'rollout'")
        self.route = route
        cache: dict[int, mujoco.MjModel] = {}
        for r in self.robots:
            if id(r) not in cache:
                cache[id(r)] = compile_model(r, self.sim_config)
        self.models = [cache[id(r)] for r in self.robots]
        m0 = self.models[0]
        self.nq, self.nv, self.nu = m0.nq, m0.nv, m0.nu
        n = self.n_envs
        self._engine_flag = np.zeros(n, dtype=bool)
        if route in ("loop", "fused"):
            self.datas = [mujoco.MjData(m) for m in self.models]
            self._qpos = [d.qpos for d in self.datas]
            self._qvel = [d.qvel for d in self.datas]
            self._ctrl = [d.ctrl for d in self.datas]
            self._sens = [d.sensordata for d in self.datas]
            if route == "fused":
                self._init_fused()
        else:
            spec = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
            self.nstate = mujoco.mj_stateSize(m0, spec)
            probe = mujoco.MjData(m0)
            probe.time = 1.0
            probe.qpos[:] = np.arange(2, 2 + self.nq)
            probe.qvel[:] = np.arange(100, 100 + self.nv)
            buf = np.zeros(self.nstate)
            mujoco.mj_getState(m0, probe, buf, spec)
            self._i_time = int(np.flatnonzero(buf == 1.0)[0])
            self._i_qpos = int(np.flatnonzero(buf == 2.0)[0])
            self._i_qvel = int(np.flatnonzero(buf == 100.0)[0])
            self._runner = _rollout.Rollout(nthread=max(int(nthread), 0))
            self._rdatas = [mujoco.MjData(m0) for _ in range(max(int(nthread), 1))]
            self._x = np.zeros((n, self.nstate))
            init = mujoco.MjData(m0)
            mujoco.mj_getState(m0, init, buf, spec)
            self._x[:] = buf
            self._x_out = np.zeros((n, 1, self.nstate))
            self._u = np.zeros((n, 1, self.nu))
            self._sens_out = np.zeros((n, 1, m0.nsensordata))
            self._qpos_v = self._x[:, self._i_qpos : self._i_qpos + self.nq]
            self._qvel_v = self._x[:, self._i_qvel : self._i_qvel + self.nv]
            self._spec = spec
        self.reset()

    def use_reference_path(self) -> None:
        """Step through the generic ``loop`` route from now on where the ``fused`` route was chosen
        (:class:`glamdring_core.env.controller.ReferencePath`); ``rollout`` stays."""
        if self.route == "fused":
            self.route = "loop"

    def _init_fused(self) -> None:
        """Buffers and C addresses of the ``fused`` route (:mod:`glamdring_sim_mujoco.fused`)."""
        n, bank = self.n_envs, self.bank
        model = bank.power_model
        if (model is None or self.nu != self.layout.n_joints or self.models[0].nsensordata < 5
                or not hasattr(self.models[0], "_address")):
            self.route = "loop"  # an actuator with its own power law: the generic path computes it
            return
        self._power = model
        self._addr_models = np.array([m._address for m in self.models], dtype=np.uint64)
        self._addr_datas = np.array([d._address for d in self.datas], dtype=np.uint64)
        self._addr_sensors = np.array([d.sensordata.ctypes.data for d in self.datas], dtype=np.uint64)
        self._nsens = int(self.models[0].nsensordata)
        self._rows = np.zeros((n, 1 + self.nq + self.nv))
        self._sens_rows = np.zeros((n, self._nsens))
        self._invalid = np.zeros(n, dtype=bool)
        self._min_height = self.sim_config.fall_height_fraction * self.standing_height

    def _advance(self, qt: np.ndarray) -> np.ndarray:
        if self.route != "fused":
            return super()._advance(qt)
        st, b, p, cfg = self.state, self.bank, self._power, self.sim_config
        fused.control_step(
            self._addr_models, self._addr_datas, self._addr_sensors, np.ascontiguousarray(qt), self.q_stance,
            self.kp, self.kd, b.table, b.row_offset, b.inv_dw, ENVELOPE_TABLE_POINTS, cfg.substeps,
            p["efficiency"], p["efficiency_kt"], p["resistance"], p["regen"], self._rows, self._sens_rows,
            self._tau_buf, self._qd_buf, self._engine_flag, st.power, st.tau, st.q, st.qd, st.base_pos, st.base_quat,
            self._lin_w, self._ang_w, st.base_lin_vel, st.base_ang_vel, st.projected_gravity, st.base_height,
            st.foot_contact, st.trunk_contact, st.fallen, self._cos_tilt, self._min_height, cfg.explode_speed,
            cfg.explode_lin_speed, self._invalid, self.nq, self.nv, self._nsens)
        return self._invalid

    # ----- engine hooks -----
    def _engine_joint_state(self, q: np.ndarray, qd: np.ndarray) -> None:
        if self.route == "rollout":
            q[:] = self._qpos_v[:, 7:]
            qd[:] = self._qvel_v[:, 6:]
            return
        for i in range(self.n_envs):
            q[i] = self._qpos[i][7:]
            qd[i] = self._qvel[i][6:]

    def _engine_step(self, tau: np.ndarray) -> None:
        if self.route == "rollout":
            self._u[:, 0, :] = tau
            self._x[:, self._i_time] = _TIME_SENTINEL
            self._runner.rollout(
                self.models, self._rdatas, self._x, self._u, nstep=1, skip_checks=True,
                control_spec=mujoco.mjtState.mjSTATE_CTRL.value, state=self._x_out, sensordata=self._sens_out,
                initial_warmstart=None, chunk_size=None,
            )
            self._x[:] = self._x_out[:, 0, :]
            self._engine_flag |= self._x[:, self._i_time] < 0.5 * _TIME_SENTINEL
            return
        for i in range(self.n_envs):
            self._ctrl[i][:] = tau[i]
            d = self.datas[i]
            t0 = d.time
            mujoco.mj_step(self.models[i], d)
            if d.time < t0:
                self._engine_flag[i] = True

    def _engine_base_state(self, pos, quat, lin_w, ang_w) -> None:
        if self.route == "rollout":
            pos[:] = self._qpos_v[:, 0:3]
            quat[:] = self._qpos_v[:, 3:7]
            lin_w[:] = self._qvel_v[:, 0:3]
            body_ang = self._qvel_v[:, 3:6]
        else:
            for i in range(self.n_envs):
                pos[i] = self._qpos[i][0:3]
                quat[i] = self._qpos[i][3:7]
                lin_w[i] = self._qvel[i][0:3]
                ang_w[i] = self._qvel[i][3:6]
            body_ang = ang_w.copy()
        # MuJoCo's free-joint angular velocity is in the body frame; the shared code expects world frame.
        ang_w[:] = quat_rotate(quat, body_ang)

    def _engine_contacts(self, foot: np.ndarray, trunk: np.ndarray) -> None:
        if self.route == "rollout":
            s = self._sens_out[:, 0, :]
        else:
            s = np.stack([d for d in self._sens])
        foot[:] = s[:, 0:4] > 0.0
        trunk[:] = s[:, 4] > 0.0

    def _engine_reset(self, idx, q, qd, pos, quat, lin_w, ang_w) -> None:
        body_ang = quat_rotate_inverse(quat, ang_w)
        if self.route == "rollout":
            self._qpos_v[idx, 0:3] = pos
            self._qpos_v[idx, 3:7] = quat
            self._qpos_v[idx, 7:] = q
            self._qvel_v[idx, 0:3] = lin_w
            self._qvel_v[idx, 3:6] = body_ang
            self._qvel_v[idx, 6:] = qd
            self._sens_out[idx] = 0.0
        else:
            for k, i in enumerate(idx):
                d = self.datas[i]
                mujoco.mj_resetData(self.models[i], d)
                d.qpos[0:3] = pos[k]
                d.qpos[3:7] = quat[k]
                d.qpos[7:] = q[k]
                d.qvel[0:3] = lin_w[k]
                d.qvel[3:6] = body_ang[k]
                d.qvel[6:] = qd[k]
                mujoco.mj_forward(self.models[i], d)
        self._engine_flag[idx] = False

    def _engine_invalid(self) -> np.ndarray:
        out = self._engine_flag.copy()
        self._engine_flag[:] = False
        return out

    def inject_nan(self, env: int) -> None:
        """Test hook: corrupt env ``env``'s joint velocities with NaN (the next ``step`` must flag and reset it)."""
        if self.route == "rollout":
            self._qvel_v[env, 6:] = np.nan
        else:
            self.datas[env].qvel[6:] = np.nan

    def close(self) -> None:
        if self.route == "rollout":
            self._runner.close()


def make_backend(robots: Sequence[RobotDescription], sim_config: SimConfig | None = None, seed: int = 0) -> MujocoBackend:
    """Simulator factory registered as ``"mujoco"``: ``factory(robots, sim_config, seed)``."""
    return MujocoBackend(robots, sim_config, seed)
