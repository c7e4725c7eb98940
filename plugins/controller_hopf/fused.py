"""JIT (numba) kernels of one :class:`~glamdring_controller_hopf.cpg.HopfCPG` control step and its observation.

:func:`step` does in one pass over the envs what :meth:`HopfCPG.step` does in ~40 numpy calls: clip the actions,
move the 14 parameters (``increment`` or ``target`` mode, φ wrapped), integrate the coupled oscillators with forward
Euler and read out the clipped joint targets. :func:`observation` writes the controller's 28 observation floats.
Both repeat the numpy path operation for operation (the coupling sums in the order ``np.einsum`` adds four terms,
(p₀ + p₂) + (p₁ + p₃)); the equivalence tests compare the two. Without numba the numpy path is used.
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit

    AVAILABLE = True
except ImportError:  # pragma: no cover - numba is a dependency; a platform without it keeps the numpy path
    AVAILABLE = False

if AVAILABLE:

    @njit(cache=False)
    def _wrap(a):  # pragma: no cover - compiled
        """``gaits.wrap_phase``: into (−π, π] (Python's float ``%`` is numpy's ``mod``)."""
        return math.pi - ((math.pi - a) % (2.0 * math.pi))

    @njit(cache=False)
    def _clip(v, lo, hi):  # pragma: no cover - compiled
        """``np.clip`` of one finite value."""
        if v < lo:
            v = lo
        if v > hi:
            v = hi
        return v

    @njit(cache=False)
    def step(action, p, p0, low, high, increment, is_phi, target_mode, spread, x, y, n_sub, h, alpha, coupling,
             iu, ju, sign, joint_low, joint_high, clip_targets, targets, trig):  # pragma: no cover - compiled
        """One control step of every env in place: parameters ``p`` (n, 14), oscillators ``x``, ``y`` (n, 4), joint
        targets (n, 12), and ``trig`` (n, 12) = cos, sin of the 6 new phase parameters (what :func:`observation`
        reads). Returns False (and changes nothing) when an action is not finite."""
        n, m = action.shape
        for i in range(n):
            for k in range(m):
                if not math.isfinite(action[i, k]):
                    return False
        for i in range(n):
            for k in range(m):
                a = _clip(action[i, k], -1.0, 1.0)
                if target_mode:
                    raw = p0[i, k] + a * spread * increment[i, k]
                    if is_phi[k]:
                        d = _wrap(_wrap(raw) - p[i, k])
                    else:
                        d = _clip(raw, low[i, k], high[i, k]) - p[i, k]
                    v = p[i, k] + _clip(d, -increment[i, k], increment[i, k])
                else:
                    v = p[i, k] + a * increment[i, k]
                p[i, k] = _wrap(v) if is_phi[k] else _clip(v, low[i, k], high[i, k])
        c = np.zeros((4, 4))
        s = np.zeros((4, 4))
        nx = np.zeros(4)
        ny = np.zeros(4)
        for i in range(n):
            for k in range(6):
                u = p[i, 2 + k]
                a, b = iu[k], ju[k]
                cu, su = math.cos(u), math.sin(u)
                trig[i, k] = cu
                trig[i, 6 + k] = su
                c[a, b] = cu * 1.0
                s[a, b] = su * 1.0
                c[b, a] = math.cos(-u) * 1.0
                s[b, a] = math.sin(-u) * 1.0
            omega, mu = p[i, 0], p[i, 1]
            for _ in range(n_sub):
                for r in range(4):
                    xr, yr = x[i, r], y[i, r]
                    grow = alpha * (mu - (xr * xr + yr * yr))
                    ecx = (c[r, 0] * x[i, 0] + c[r, 2] * x[i, 2]) + (c[r, 1] * x[i, 1] + c[r, 3] * x[i, 3])
                    esy = (s[r, 0] * y[i, 0] + s[r, 2] * y[i, 2]) + (s[r, 1] * y[i, 1] + s[r, 3] * y[i, 3])
                    esx = (s[r, 0] * x[i, 0] + s[r, 2] * x[i, 2]) + (s[r, 1] * x[i, 1] + s[r, 3] * x[i, 3])
                    ecy = (c[r, 0] * y[i, 0] + c[r, 2] * y[i, 2]) + (c[r, 1] * y[i, 1] + c[r, 3] * y[i, 3])
                    dx = grow * xr - omega * yr + coupling * (ecx - esy)
                    dy = grow * yr + omega * xr + coupling * (esx + ecy)
                    nx[r] = xr + h * dx
                    ny[r] = yr + h * dy
                for r in range(4):
                    x[i, r] = nx[r]
                    y[i, r] = ny[r]
            for leg in range(4):
                q = (sign[leg] * (p[i, 8] * y[i, leg] + p[i, 9]) + 0.0, p[i, 10] * x[i, leg] + p[i, 11] + 0.0,
                     p[i, 12] * x[i, leg] + p[i, 13] + 0.0)
                for j in range(3):
                    v = q[j]
                    if clip_targets:
                        v = _clip(v, joint_low[i, j], joint_high[i, j])
                    targets[i, 3 * leg + j] = v
        return True

    @njit(cache=False)
    def observation(p, p0, x, y, order, spread, trig, trig_valid, out):  # pragma: no cover - compiled
        """The controller observation (n, 28) float32 into ``out``: x, y, cos φ, sin φ, (p − p₀)/spread; cos φ and
        sin φ from ``trig`` where :func:`step` left them (``trig_valid``), else computed."""
        n = p.shape[0]
        for i in range(n):
            for r in range(4):
                out[i, r] = x[i, r]
                out[i, 4 + r] = y[i, r]
            for k in range(6):
                if trig_valid:
                    out[i, 8 + k] = trig[i, k]
                    out[i, 14 + k] = trig[i, 6 + k]
                else:
                    out[i, 8 + k] = math.cos(p[i, 2 + k])
                    out[i, 14 + k] = math.sin(p[i, 2 + k])
            for k in range(order.size):
                o = order[k]
                out[i, 20 + k] = (p[i, o] - p0[i, o]) / spread[i, k]
        return out
