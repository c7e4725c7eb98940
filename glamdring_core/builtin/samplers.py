"""Built-in morphology samplers: ``lhs``, the paper's Latin hypercube over 𝓛 with admissibility resampling.

:func:`latin_hypercube` (Algorithm 1 line 3) draws ``k`` points with ``scipy.stats.qmc.LatinHypercube`` — one
point in each of the ``k`` strata of ``l_upper`` and each of the ``k`` strata of ``l_lower`` — scales them into
the box and resamples every inadmissible geometry (aspect ratio > 1.27 or no stance-centering pose) while keeping
that stratification wherever the rules allow:

1. **Same cell first.** A Latin hypercube pairs u-stratum ``i`` with l-stratum ``j``; an inadmissible point is
   redrawn uniformly inside the same cell ``(i, j)`` (up to :data:`MAX_REDRAWS` tries, then one of the cell's
   admissible probe points).
2. **Swap strata when the cell is entirely inadmissible.** Cells are probed on a :data:`PROBE`² grid (coarser for
   K > 32, :func:`probes_per_side`); the pairing
   of u-strata to l-strata is then repaired with a minimum-change assignment (``linear_sum_assignment``): keep
   every original pairing whose cell is admissible, re-pair the others (seeded random tie-breaks) so that every
   row and every column is still used exactly once. A re-paired sample keeps its own u-coordinate and takes over
   the l-coordinate the Latin hypercube drew for its new l-stratum (then step 1 if that point is inadmissible).
   When both links share one interval (as :func:`compute_link_bounds` returns) the diagonal cells contain
   ``l_u = l_l`` and such an assignment always exists.
3. **Last resort** (no complete assignment exists, e.g. custom, very different bounds per link): an unpaired
   sample keeps its u-stratum and takes any admissible l; if its whole u-stratum is inadmissible, any admissible
   point of the box. Only then does stratification break, and only in the dimension(s) that had to give.

Deterministic for a given seed; a different seed gives a different design.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.stats import qmc

from glamdring_core.base.errors import FieldError, GlamdringError
from glamdring_core.extend.hookspecs import hookimpl
from glamdring_core.extend.registry import registry
from glamdring_core.robot.design import LinkBounds, Morphology
from glamdring_core.robot.family import DEFAULT_FAMILY

MAX_REDRAWS: int = 64
"""Uniform redraws tried inside a cell before falling back to one of its admissible probe points."""
PROBE: int = 16
"""Probe grid per cell side (PROBE² points per cell) used to decide whether a cell holds any admissible geometry.
A cell whose admissible part is smaller than about 1/PROBE of its side in both directions may be judged empty;
then step 2 simply moves that stratum to another partner."""
PROBE_CHUNK: int = 1 << 21
"""Probe points evaluated at once (≈ 2M: tens of MB), so the sampler's memory stays bounded for any K (it grows as
K² cells × PROBE² probes otherwise: 64 GiB at K = 4096)."""
MAX_K: int = 1024
"""Largest K the sampler accepts: its work grows as K² cells (≈ 2 s at K = 1024 on one core); the paper uses 32."""
_BIG = 1e6


def probes_per_side(k: int) -> int:
    """Probe points per cell side for ``k`` strata: :data:`PROBE` up to K = 32, then fewer (never under 4) so the
    probe grid keeps about the same resolution over the whole box (PROBE·32 = 512 points per side) instead of
    growing as K²."""
    return int(min(PROBE, max(4, -(-PROBE * 32 // k))))


def _probe_offsets(p: int) -> np.ndarray:
    return (np.arange(p) + 0.5) / p


def _to_metres(unit: np.ndarray, lo: np.ndarray, span: np.ndarray) -> np.ndarray:
    return lo + unit * span


def latin_hypercube(
    bounds: LinkBounds, k: int, seed: int, rules: Any = None
) -> list[Morphology]:
    """``k`` admissible link-length variants Latin-hypercube-sampled in ``bounds`` (see the module docstring).

    :param bounds: the admissible box 𝓛 (m).
    :param k: number of variants (≥ 1).
    :param seed: integer seed; the same seed gives the same variants.
    :param rules: the robot family's admissibility rules (``family.rules``): ``rules.mask(l_upper, l_lower)`` is
        the elementwise admissibility of link lengths (m); None: the default family's.
    :returns: ``k`` :class:`Morphology` (each also unpacks as ``(l_upper, l_lower)``).
    :raises GlamdringError: when no admissible geometry exists in the box.
    """
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= MAX_K:
        raise FieldError("<sampler>", "search.K", k, f"an integer in [1, {MAX_K}]")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise FieldError("<sampler>", "search.seed", seed, "an integer ≥ 0")
    k = int(k)
    rules = registry("robot").get(DEFAULT_FAMILY).rules if rules is None else rules
    lo, span = bounds.lo, bounds.hi - bounds.lo
    rng = np.random.default_rng([int(seed), 0x5A4D])  # redraw stream, independent of the LHS stream

    unit = qmc.LatinHypercube(d=2, rng=np.random.default_rng(int(seed))).random(k)  # (k, 2) in [0, 1)
    strata = np.minimum(np.floor(unit * k).astype(int), k - 1)
    # fractional offset of the LHS point inside its stratum, indexed by stratum: u_off[row], l_off[col]
    u_off = np.empty(k)
    l_off = np.empty(k)
    u_off[strata[:, 0]] = unit[:, 0] * k - strata[:, 0]
    l_off[strata[:, 1]] = unit[:, 1] * k - strata[:, 1]
    rows = strata[:, 0]
    orig_col = np.empty(k, dtype=int)
    orig_col[rows] = strata[:, 1]  # orig_col[row] = l-stratum the LHS paired with u-stratum `row`

    def admissible_unit(pts: np.ndarray) -> np.ndarray:
        m = _to_metres(pts, lo, span)
        return np.asarray(rules.mask(m[..., 0], m[..., 1]), dtype=bool)

    # --- which cells hold admissible geometry (probe grid, a few rows of cells at a time) ----------------
    n_probe = probes_per_side(k)
    off = _probe_offsets(n_probe)
    ou, ol = np.meshgrid(off, off, indexing="ij")  # (P, P)
    ci = np.arange(k)

    def cell_probes(r: int, c: int) -> np.ndarray:
        """(P, P) admissibility of the probe points of cell (r, c)."""
        return admissible_unit(np.stack([(r + ou) / k, (c + ol) / k], axis=-1))

    cell_ok = np.zeros((k, k), dtype=bool)
    rows_per_chunk = max(1, PROBE_CHUNK // (k * n_probe * n_probe))
    for r0 in range(0, k, rows_per_chunk):
        rows_c = ci[r0:r0 + rows_per_chunk]
        pu = (rows_c[:, None, None, None] + ou[None, None]) / k  # (c, 1, P, P) u-coordinate of probes of row r
        pl = (ci[None, :, None, None] + ol[None, None]) / k  # (1, k, P, P)
        pu, pl = np.broadcast_arrays(pu, pl)
        cell_ok[rows_c] = admissible_unit(np.stack([pu, pl], axis=-1)).any(axis=(2, 3))
    if not cell_ok.any():
        raise GlamdringError(f"no admissible link geometry in the box {bounds.to_dict()} under {rules}")

    # --- minimum-change repair of the stratum pairing ---------------------------------------------------
    cost = np.ones((k, k)) + 1e-3 * rng.random((k, k))
    cost[ci, orig_col] = 0.0
    cost[~cell_ok] = _BIG
    r_idx, col = linear_sum_assignment(cost)
    col = col[np.argsort(r_idx)]  # col[row]

    def draw_in_cell(r: int, c: int, first: np.ndarray | None) -> np.ndarray:
        if first is not None and admissible_unit(first[None])[0]:
            return first
        for _ in range(MAX_REDRAWS):
            p = (np.array([r, c]) + rng.random(2)) / k
            if admissible_unit(p[None])[0]:
                return p
        a, b = np.nonzero(cell_probes(r, c))
        j = rng.integers(len(a))
        return np.array([(r + off[a[j]]) / k, (c + off[b[j]]) / k])

    out_unit = np.empty((k, 2))
    matched = cell_ok[ci, col]
    used_cols = set(col[matched].tolist())
    for r in range(k):
        c = int(col[r])
        if matched[r]:
            out_unit[r] = draw_in_cell(r, c, np.array([(r + u_off[r]) / k, (c + l_off[c]) / k]))
            continue
        # last resort: keep the u-stratum if any l is admissible there, else anywhere admissible; in both
        # cases prefer an l-stratum no other sample uses yet
        if cell_ok[r].any():
            cc = np.nonzero(cell_ok[r])[0]
            rr = np.full_like(cc, r)
        else:
            rr, cc = np.nonzero(cell_ok)
        fresh = np.array([c_ not in used_cols for c_ in cc.tolist()])
        if fresh.any():
            rr, cc = rr[fresh], cc[fresh]
        j = int(rng.integers(len(rr)))
        used_cols.add(int(cc[j]))
        out_unit[r] = draw_in_cell(int(rr[j]), int(cc[j]), None)

    metres = _to_metres(out_unit, lo, span)
    # return in the Latin hypercube's own (random) sample order, not sorted by u-stratum
    metres = metres[strata[:, 0]]
    metres = np.clip(metres, bounds.lo, bounds.hi)
    return [Morphology(float(a), float(b)) for a, b in metres]


@hookimpl
def glamdring_register_samplers(register):
    """Register the built-in ``lhs`` sampler (:func:`latin_hypercube`)."""
    register("lhs", latin_hypercube)
