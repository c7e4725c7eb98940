"""JIT (numba) kernels of :class:`~glamdring_core.env.vec_env.CPGVecEnv`'s per-step work after the physics: velocities and
their moving averages, the reward terms of :func:`glamdring_core.env.reward.compute_reward`, the episode bookkeeping and
the observation of :func:`glamdring_core.env.observation.fill_observation`.

Each kernel repeats the numpy path operation for operation so that both give the same bits: row means are numpy's
pairwise sums (:func:`_row_mean`), ``np.maximum(x, 0)`` keeps NaN and −0.0 (:func:`_max0`), and the velocity reward's
``exp`` stays a numpy call between the two reward kernels (numpy's SIMD ``exp`` differs from libm's in the last bit).
``tests/test_fused.py`` compares the fused env with the numpy env step by step. Without numba (``AVAILABLE`` False)
the env keeps the numpy path.

The kernels compile once per process (≈ 5–10 s). A process started with ``NUMBA_CACHE_DIR`` set (the run's worker
processes, :func:`glamdring_core.pipeline.synthesis.numba_cache`) caches the compiled kernels there and later
workers load them; without it nothing is cached, so nothing is written outside a run directory.
"""

from __future__ import annotations

import math
import os

import numpy as np

try:
    from numba import njit

    AVAILABLE = True
except ImportError:  # pragma: no cover - numba is a dependency; a platform without it keeps the numpy path
    AVAILABLE = False

REWARD_TERMS = ("reward_alive", "reward_vel", "reward_power", "reward_effort", "reward_smooth", "reward_increment",
                "reward_fall", "reward_velocity_violation", "reward_power_violation", "reward_tilt", "reward_yaw",
                "reward_lateral")
"""The rows of :func:`reward` 's ``terms`` output, in the order (and with the keys) of ``compute_reward``."""

CACHE = bool(os.environ.get("NUMBA_CACHE_DIR"))
"""Whether this process caches the compiled kernels (in ``$NUMBA_CACHE_DIR``, read when the module is imported)."""

if AVAILABLE:

    @njit(cache=CACHE)
    def _max0(x):  # pragma: no cover - compiled
        """``np.maximum(x, 0.0)`` of one value (NaN and −0.0 pass through, as in numpy)."""
        return x if (x >= 0.0 or x != x) else 0.0

    @njit(cache=CACHE)
    def _row_sum(a, i):  # pragma: no cover - compiled
        """``a.sum(axis=1)[i]`` of a C-contiguous float64 (n, m) array, as numpy adds it (pairwise, 8 partial sums)."""
        m = a.shape[1]
        if m < 8:
            res = 0.0
            for k in range(m):
                res += a[i, k]
            return res
        r0, r1, r2, r3 = a[i, 0], a[i, 1], a[i, 2], a[i, 3]
        r4, r5, r6, r7 = a[i, 4], a[i, 5], a[i, 6], a[i, 7]
        k = 8
        while k < m - (m % 8):
            r0 += a[i, k]
            r1 += a[i, k + 1]
            r2 += a[i, k + 2]
            r3 += a[i, k + 3]
            r4 += a[i, k + 4]
            r5 += a[i, k + 5]
            r6 += a[i, k + 6]
            r7 += a[i, k + 7]
            k += 8
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while k < m:
            res += a[i, k]
            k += 1
        return res

    @njit(cache=CACHE)
    def _row_mean(a, i):  # pragma: no cover - compiled
        """``a.mean(axis=1)[i]``: the pairwise row sum divided by the row length."""
        return _row_sum(a, i) / a.shape[1]

    @njit(cache=CACHE)
    def velocities(base_pos, prev_x, dt, alpha, v_fwd, v_avg, power, p_avg, fallen, invalid, done_fall, lo, hi,
                   sigma, exp_arg):  # pragma: no cover - compiled
        """Forward velocity (m/s) and its moving average, the power moving average, ``fallen | invalid``, and the
        argument −(d/σ)² of the velocity reward's Gaussian (d = distance of v to the rewarded band [lo, hi])."""
        n = base_pos.shape[0]
        for i in range(n):
            x = base_pos[i, 0]
            v = (x - prev_x[i]) / dt
            prev_x[i] = x
            v_fwd[i] = v
            v_avg[i] += alpha * (v - v_avg[i])
            for j in range(power.shape[1]):
                p_avg[i, j] += alpha * (power[i, j] - p_avg[i, j])
            done_fall[i] = fallen[i] or invalid[i]
            d = _max0(lo - v) + _max0(v - hi)
            exp_arg[i] = -((d / sigma) ** 2)

    @njit(cache=CACHE)
    def reward(gauss, v_fwd, v_avg, base_lin_vel, base_ang_vel, gravity, power, p_avg, tau, stall, action,
               prev_action, fallen, steps, dt, lambda_v, lambda_p, ramp, lo, w_vel, p_max, v_min, v_max, w_power,
               w_effort, w_smooth, w_increment, fall_penalty, violation_delay, alive_bonus, w_tilt, w_yaw, w_lateral,
               max_steps, terms, total, ep_return, ep_dist, ep_energy, timeout, dones):  # pragma: no cover - compiled
        """The reward terms (len(REWARD_TERMS), n) and their sum, then the step's bookkeeping (``steps`` += 1, episode return,
        distance and energy, time-outs and dones); ``gauss`` = exp(:func:`velocities`' argument)."""
        n = v_fwd.shape[0]
        nj = power.shape[1]
        na = action.shape[1]
        rel = np.empty((1, nj))
        sq = np.empty((1, na))
        sq2 = np.empty((1, na))
        excess = np.empty((1, nj))
        for i in range(n):
            v = v_fwd[i]
            r_vel = w_vel * gauss[i]
            if ramp and v < lo:
                r_vel = w_vel * _max0(v) / max(lo, 1e-6)
            p_mean = _row_mean(power, i)
            for j in range(nj):
                t = tau[i, j] / stall[i, j]
                rel[0, j] = t**2
            for k in range(na):
                sq[0, k] = (action[i, k] - prev_action[i, k]) ** 2
                sq2[0, k] = action[i, k] ** 2
            c_v = _max0(v_min - v_avg[i]) + _max0(v_avg[i] - v_max)
            if not steps[i] * dt >= violation_delay:
                c_v = 0.0
            for j in range(nj):
                excess[0, j] = _max0(p_avg[i, j] - p_max) / p_max
            c_p = _row_sum(excess, 0)
            up = not fallen[i]
            terms[0, i] = alive_bonus * (1.0 if up else 0.0)
            terms[1, i] = r_vel
            terms[2, i] = -w_power * (p_mean / p_max)
            terms[3, i] = -w_effort * _row_mean(rel, 0)
            terms[4, i] = -w_smooth * _row_mean(sq, 0)
            terms[5, i] = -w_increment * _row_mean(sq2, 0)
            terms[6, i] = -(fall_penalty * (1.0 if fallen[i] else 0.0))
            terms[7, i] = -lambda_v * c_v
            terms[8, i] = -lambda_p * c_p
            g0, g1 = gravity[i, 0] ** 2, gravity[i, 1] ** 2
            terms[9, i] = -w_tilt * ((0.0 + g0) + g1)
            terms[10, i] = -w_yaw * base_ang_vel[i, 2] ** 2
            terms[11, i] = -w_lateral * base_lin_vel[i, 1] ** 2
            r = 0.0
            for k in range(terms.shape[0]):
                r += terms[k, i]
            total[i] = r
            steps[i] += 1
            ep_return[i] += r
            ep_dist[i] += v * dt
            ep_energy[i] += p_mean * dt
            timeout[i] = steps[i] >= max_steps
            dones[i] = fallen[i] or timeout[i]

    @njit(cache=CACHE)
    def observation(out, controller, q, stance_q, qd, qd_scale, lin_vel, ang_vel, ang_scale, gravity, prev_action,
                    links, clip):  # pragma: no cover - compiled
        """``fill_observation``: the blocks in order, cast to float32, NaN → 0, ±inf → ±clip, clipped to ±clip."""
        n = out.shape[0]
        c = controller.shape[1]
        for i in range(n):
            for k in range(c):
                out[i, k] = controller[i, k]
            b = c
            for j in range(q.shape[1]):
                out[i, b + j] = q[i, j] - stance_q[i, j]
            b += q.shape[1]
            for j in range(qd.shape[1]):
                out[i, b + j] = qd[i, j] * qd_scale
            b += qd.shape[1]
            for a in range(3):
                out[i, b + a] = lin_vel[i, a]
                out[i, b + 3 + a] = ang_vel[i, a] * ang_scale
                out[i, b + 6 + a] = gravity[i, a]
            b += 9
            for k in range(prev_action.shape[1]):
                out[i, b + k] = prev_action[i, k]
            b += prev_action.shape[1]
            for k in range(links.shape[1]):
                out[i, b + k] = links[i, k]
            for k in range(out.shape[1]):
                v = out[i, k]
                if math.isnan(v):
                    v = 0.0
                elif v > clip:
                    v = clip
                elif v < -clip:
                    v = -clip
                out[i, k] = v
        return out
