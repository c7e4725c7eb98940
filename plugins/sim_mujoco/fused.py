"""The fused MuJoCo control step: PD + envelope + ``mj_step`` + state read-back for every env in one JIT call.

The ``loop`` route does the same work as ~60 numpy calls and 2 × n Python ``mj_step`` calls per control step; here
:func:`control_step` (numba, ``nopython``) walks the envs and substeps itself and calls MuJoCo's C API directly
through ``ctypes`` (``mj_setState`` for the controls, ``mj_step``, ``mj_getState`` for time/qpos/qvel, ``mju_copy``
for the contact sensors) on the very ``MjData`` objects the ``loop`` route uses. The arithmetic is the ``loop``
route's, operation for operation and in the same order (no fast-math, so no FMA contraction): the equivalence test
(``tests/test_fused.py``) finds the two routes bit-identical on the same seeds.

Pointers are passed as ``uint64`` (``MjModel._address``, ``MjData._address``, ``ndarray.ctypes.data``), which is how
the x86-64 and AArch64 C ABIs pass them. Nothing is cached on disk (the compiled code embeds the library's
addresses); compiling costs ≈ 1–2 s once per process.
"""

from __future__ import annotations

import ctypes
import os

import mujoco
import numpy as np

try:  # numba is a dependency, but a platform without its wheels falls back to the ``loop`` route
    from numba import njit

    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised only where numba is missing
    AVAILABLE = False

_U64 = ctypes.c_uint64
_STATE_SPEC = int(mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS | mujoco.mjtState.mjSTATE_QVEL)
"""``mj_getState`` components read back after every substep: [time, qpos (nq), qvel (nv)] in this order."""
_CTRL_SPEC = int(mujoco.mjtState.mjSTATE_CTRL)


def _library() -> ctypes.CDLL:
    """The ``libmujoco`` the Python bindings loaded (same file, so ``dlopen`` returns the loaded library)."""
    folder = os.path.dirname(mujoco.__file__)
    names = [n for n in os.listdir(folder) if n.startswith("libmujoco") and (".so" in n or n.endswith(".dylib"))]
    if not names:  # pragma: no cover - e.g. Windows wheels (mujoco.dll)
        names = [n for n in os.listdir(folder) if n.lower().startswith("mujoco") and n.lower().endswith(".dll")]
    if not names:  # pragma: no cover
        raise ImportError(f"no MuJoCo shared library in {folder}")
    lib = ctypes.CDLL(os.path.join(folder, sorted(names)[0]))
    for name, args in (("mj_step", [_U64, _U64]), ("mj_getState", [_U64, _U64, _U64, ctypes.c_int]),
                       ("mj_setState", [_U64, _U64, _U64, ctypes.c_int]), ("mju_copy", [_U64, _U64, ctypes.c_int])):
        f = getattr(lib, name)
        f.argtypes = args
        f.restype = None
    return lib


if AVAILABLE:
    try:
        _LIB = _library()
    except (ImportError, OSError):  # pragma: no cover
        AVAILABLE = False

if AVAILABLE:
    _mj_step = _LIB.mj_step
    _mj_get_state = _LIB.mj_getState
    _mj_set_state = _LIB.mj_setState
    _mju_copy = _LIB.mju_copy

    @njit(cache=False)
    def _rotate(w, u0, u1, u2, v0, v1, v2):  # pragma: no cover - compiled
        """``backend.quat_rotate`` for one vector: v + w t + u × t with t = 2 u × v (same operation order)."""
        t0 = 2.0 * (u1 * v2 - u2 * v1)
        t1 = 2.0 * (u2 * v0 - u0 * v2)
        t2 = 2.0 * (u0 * v1 - u1 * v0)
        return (v0 + w * t0 + (u1 * t2 - u2 * t1), v1 + w * t1 + (u2 * t0 - u0 * t2),
                v2 + w * t2 + (u0 * t1 - u1 * t0))

    @njit(cache=False)
    def control_step(models, datas, sensors, qt, q_stance, kp, kd, table, row_offset, inv_dw, points, substeps,
                     efficiency, efficiency_kt, resistance, regen, rows, sens, tau_buf, qd_buf, engine_flag,
                     power, tau_out, q, qd, pos, quat, lin_w, ang_w, lin_b, ang_b, gravity, height, foot, trunk,
                     fallen, cos_tilt, min_height, explode, explode_lin, invalid, nq, nv, nsens):  # pragma: no cover
        """One control step of every env; fills the state arrays in place (see :class:`BatchState`).

        ``qt`` (n, 12) targets (a row with a non-finite entry holds ``q_stance`` instead and is flagged invalid);
        ``rows`` (n, 1 + nq + nv) scratch for [time, qpos, qvel]; ``sens`` (n, nsens); ``tau_buf``/``qd_buf`` (S,
        n, 12) the applied torques and the speeds they were computed at, ``tau_out`` the last substep's torques;
        ``invalid`` gets the bad-target/non-finite/exploding/engine-reset flag (``engine_flag`` is or-ed in and
        cleared). Returns the number of invalid envs.
        """
        n = qt.shape[0]
        nj = qt.shape[1]
        iq = 1 + 7  # joint angles in a state row
        iv = 1 + nq + 6  # joint speeds
        target = np.empty((n, nj))
        bad = np.zeros(n, dtype=np.bool_)
        for i in range(n):
            for j in range(nj):
                bad[i] = bad[i] or not np.isfinite(qt[i, j])
            for j in range(nj):
                target[i, j] = q_stance[i, j] if bad[i] else qt[i, j]
            _mj_get_state(models[i], datas[i], rows[i].ctypes.data, _STATE_SPEC)
        for s in range(substeps):
            for i in range(n):
                for j in range(nj):
                    speed = rows[i, iv + j]
                    tau = kp[i, j] * (target[i, j] - rows[i, iq + j])
                    tau -= kd[i, j] * speed
                    k = abs(speed) * inv_dw
                    idx = points
                    if k < points:
                        idx = min(np.int64(k) + 1, points)
                    lim = table[row_offset[i, j] + idx]
                    if tau < -lim:
                        tau = -lim
                    elif tau > lim:
                        tau = lim
                    if not np.isfinite(tau):
                        tau = 0.0
                    tau_buf[s, i, j] = tau
                    qd_buf[s, i, j] = speed
                t0 = rows[i, 0]
                _mj_set_state(models[i], datas[i], tau_buf[s, i].ctypes.data, _CTRL_SPEC)
                _mj_step(models[i], datas[i])
                _mj_get_state(models[i], datas[i], rows[i].ctypes.data, _STATE_SPEC)
                if rows[i, 0] < t0:
                    engine_flag[i] = True
        count = 0
        for i in range(n):
            for j in range(nj):  # mean electrical power over the substeps (Actuator.electrical_power)
                tau_out[i, j] = tau_buf[substeps - 1, i, j]
                total = 0.0
                for s in range(substeps):
                    t = tau_buf[s, i, j]
                    mech = t * qd_buf[s, i, j] / efficiency[i, j]
                    if not regen[i, j] and mech < 0.0:
                        mech = 0.0
                    cur = abs(t) / efficiency_kt[i, j]
                    total += mech + cur * cur * resistance[i, j]
                power[i, j] = total / substeps
            _mju_copy(sens[i].ctypes.data, sensors[i], nsens)
            finite = True
            fast = False
            for j in range(nj):
                q[i, j] = rows[i, iq + j]
                qd[i, j] = rows[i, iv + j]
                finite = finite and np.isfinite(q[i, j]) and np.isfinite(qd[i, j])
                fast = fast or abs(qd[i, j]) > explode
            for a in range(3):
                pos[i, a] = rows[i, 1 + a]
                lin_w[i, a] = rows[i, 1 + nq + a]
            for a in range(4):
                quat[i, a] = rows[i, 4 + a]
            w, u0, u1, u2 = quat[i, 0], quat[i, 1], quat[i, 2], quat[i, 3]
            b0, b1, b2 = rows[i, 1 + nq + 3], rows[i, 1 + nq + 4], rows[i, 1 + nq + 5]
            ang_w[i, 0], ang_w[i, 1], ang_w[i, 2] = _rotate(w, u0, u1, u2, b0, b1, b2)  # body → world
            lin_b[i, 0], lin_b[i, 1], lin_b[i, 2] = _rotate(w, -u0, -u1, -u2, lin_w[i, 0], lin_w[i, 1], lin_w[i, 2])
            ang_b[i, 0], ang_b[i, 1], ang_b[i, 2] = _rotate(w, -u0, -u1, -u2, ang_w[i, 0], ang_w[i, 1], ang_w[i, 2])
            gravity[i, 0], gravity[i, 1], gravity[i, 2] = _rotate(w, -u0, -u1, -u2, 0.0, 0.0, -1.0)
            height[i] = pos[i, 2]
            for a in range(4):
                foot[i, a] = sens[i, a] > 0.0
            trunk[i] = sens[i, 4] > 0.0
            fallen[i] = (-gravity[i, 2] < cos_tilt) or (height[i] < min_height[i]) or trunk[i]
            lin2 = 0.0
            for a in range(3):
                finite = finite and np.isfinite(pos[i, a]) and np.isfinite(lin_w[i, a]) and np.isfinite(ang_w[i, a])
                fast = fast or abs(ang_w[i, a]) > explode
                lin2 += lin_w[i, a] * lin_w[i, a]
            fast = fast or np.sqrt(lin2) > explode_lin
            invalid[i] = bad[i] or (not finite) or fast or engine_flag[i]
            engine_flag[i] = False
            count += invalid[i]
        return count
