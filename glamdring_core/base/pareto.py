"""Pareto fronts over a few criteria, vectorised: which rows of a table no other row dominates."""

from __future__ import annotations

import numpy as np

#: Rows compared at once against the whole table (bounds the (chunk, n, d) comparison's memory).
CHUNK = 256


def pareto_mask(values: np.ndarray) -> np.ndarray:
    """For an (n, d) table of criteria to *minimise* (negate one to maximise it; NaN counts as +∞), a bool (n,)
    array: True where no other row is ≤ in every criterion and < in at least one."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 2:
        raise ValueError(f"expected an (n, d) table, got shape {v.shape}")
    v = np.where(np.isnan(v), np.inf, v)
    n = len(v)
    keep = np.ones(n, dtype=bool)
    for s in range(0, n, CHUNK):
        rows = v[s:s + CHUNK][:, None, :]  # (c, 1, d)
        le = np.all(v[None, :, :] <= rows, axis=2)  # (c, n): row j is ≤ row i everywhere
        lt = np.any(v[None, :, :] < rows, axis=2)
        keep[s:s + CHUNK] = ~np.any(le & lt, axis=1)
    return keep
