"""Inter-leg phase patterns: canonical gaits, the phase-matrix convention and nearest-gait classification.

This module owns the paper's gait analysis (§ "Gait-Like Coordination Emerges Without Gait Rewards"):

* the four canonical gaits as *relative phases* ``p_j`` of the legs FL, FR, RL, RR (fraction of a cycle, in
  [0, 1)): walk ``[0, ½, ¾, ¼]``, trot ``[0, ½, ½, 0]``, pace ``[0, ½, 0, ½]``, bound ``[0, 0, ½, ½]``;
* the phase-matrix convention shared with the Hopf CPG: ``φ_ij = θ_i − θ_j`` at phase lock (the steady state
  of the paper's coupled Hopf equation, see ``docs/cpg.md``), so ``p_j = φ_0j / 2π mod 1`` is how far leg ``j``
  *lags* leg 0 (FL), in cycles. With this reading the paper's walk is the lateral-sequence walk
  (RL → FL → RR → FR);
* reduction of a phase matrix (or its leading row ``φ_0j`` in rad) to relative phases and nearest-neighbour
  classification with the Euclidean norm of the per-leg circular differences
  ``d_j = min(|p_j − g_j| mod 1, 1 − |p_j − g_j| mod 1)`` — the metric that reproduces every distance of the
  paper's Table "Best match converged phase patterns" (see ``docs/gaits.md``);
* time-averaged phase matrices from oscillator state histories, and the Monte-Carlo random baseline.

The canonical gaits and their classification are the quadruped's (:data:`GAIT_LEGS`, four legs); the phase-matrix
helpers and the time averages work for any number of legs and take it from their arrays' shapes (the legs are the
last axis, in the robot's leg order, :class:`glamdring_core.base.layout.JointLayout`).

All angles are in rad, relative phases in cycles (dimensionless).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping

import attrs
import numpy as np

from glamdring_core.base.errors import FieldError

#: The legs the canonical gaits are defined for, in phase-vector order: a quadruped's FL, FR, RL, RR.
GAIT_LEGS: tuple[str, ...] = ("FL", "FR", "RL", "RR")
#: How many legs a canonical gait has.
GAIT_N_LEGS: int = len(GAIT_LEGS)

#: Canonical gaits as relative phases (cycles) of FL, FR, RL, RR behind FL (the paper's § Gait-Like Coordination).
CANONICAL_GAITS: Mapping[str, tuple[float, float, float, float]] = {
    "walk": (0.0, 0.5, 0.75, 0.25),
    "trot": (0.0, 0.5, 0.5, 0.0),
    "pace": (0.0, 0.5, 0.0, 0.5),
    "bound": (0.0, 0.0, 0.5, 0.5),
}
GAIT_NAMES: tuple[str, ...] = tuple(CANONICAL_GAITS)
#: Phase patterns a controller may start from (``[controller] init_gait``): the canonical gaits and ``random``.
INIT_GAITS: tuple[str, ...] = (*GAIT_NAMES, "random")
#: Entropy mixed into the search seed for a ``random`` start, so its phases do not repeat another stream's draws.
RANDOM_START_STREAM = 0x6A17
_GAIT_ARRAY = np.array([CANONICAL_GAITS[g] for g in GAIT_NAMES])  # (n_gaits, 4)



@functools.lru_cache(maxsize=16)
def upper_indices(n_legs: int) -> tuple[np.ndarray, np.ndarray]:
    """Upper-triangle index pairs (i < j) of an ``n_legs × n_legs`` phase matrix, row by row: the order of its
    ``n_legs (n_legs − 1) / 2`` free entries. The arrays are shared (cached) and read-only."""
    if n_legs < 1:
        raise ValueError(f"a phase matrix needs at least one leg, got {n_legs}")
    i, j = np.triu_indices(n_legs, 1)
    i.flags.writeable = False
    j.flags.writeable = False
    return i, j


def legs_of_upper(m: int) -> int:
    """The number of legs ``n`` whose phase matrix has ``m = n (n − 1) / 2`` free upper entries."""
    n = int(round((1.0 + math.sqrt(1.0 + 8.0 * m)) / 2.0))
    if m < 0 or n * (n - 1) // 2 != m:
        raise ValueError(f"{m} upper entries are not n (n − 1) / 2 for any number of legs n")
    return n


#: Upper-triangle index pairs (i < j) of the quadruped's 4×4 phase matrix, in the order used for the 6 free
#: entries: (0,1), (0,2), (0,3), (1,2), (1,3), (2,3).
UPPER = np.triu_indices(GAIT_N_LEGS, 1)

#: Tolerance (rad) on the leading zero of a phase row ``φ_00``: the diagonal of a phase matrix is 0 by definition.
ROW_ZERO_TOL = 1e-6


@attrs.frozen
class GaitMatch:
    """Nearest canonical gait of one phase pattern.

    :ivar gait: name of the nearest canonical gait.
    :ivar distance: Euclidean norm of the per-leg circular differences to that gait (cycles).
    :ivar relative_phases: ``p_j = φ_0j / 2π mod 1`` of FL, FR, RL, RR (cycles, ``p_0 = 0``).
    :ivar all_distances: gait name → distance (cycles) for every canonical gait.
    """

    gait: str
    distance: float
    relative_phases: tuple[float, ...]
    all_distances: dict[str, float]

    def to_dict(self) -> dict:
        """JSON-ready form: ``gait``, ``distance``, ``relative_phases``, ``distances``."""
        return {
            "gait": self.gait,
            "distance": self.distance,
            "relative_phases": list(self.relative_phases),
            "distances": dict(self.all_distances),
        }


# ---------------------------------------------------------------------------------------------------------
# Phase conventions
# ---------------------------------------------------------------------------------------------------------


def wrap_phase(angle):
    """Wrap angles (rad) into ``(−π, π]``; vectorised."""
    a = np.asarray(angle, dtype=float)
    return math.pi - np.mod(math.pi - a, 2.0 * math.pi)


def skew_from_upper(upper) -> np.ndarray:
    """The skew-symmetric phase matrix (…, n, n) from its ``n (n − 1) / 2`` upper entries (…, m) in rad, in
    :func:`upper_indices` order (the quadruped: 6 entries → 4×4).

    The upper triangle is taken as given, the lower is its exact negation (``φ_ji = −φ_ij``), the diagonal 0.
    """
    u = np.asarray(upper, dtype=float)
    n = legs_of_upper(u.shape[-1])
    i, j = upper_indices(n)
    phi = np.zeros(u.shape[:-1] + (n, n))
    phi[..., i, j] = u
    phi[..., j, i] = -u
    return phi


def phase_matrix_from_relative_phases(relative_phases) -> np.ndarray:
    """Phase matrix (…, n, n) in rad whose phase lock puts leg ``j`` ``p_j`` cycles behind leg 0, from relative
    phases (…, n) of the ``n`` legs in leg order (the quadruped: FL, FR, RL, RR).

    ``φ_ij = wrap(2π (p_j − p_i))`` for ``i < j`` (in ``(−π, π]``) and ``φ_ji = −φ_ij``; hence
    ``φ_0j = wrap(2π p_j)`` and :func:`relative_phases` inverts this function.
    """
    p = np.asarray(relative_phases, dtype=float)
    if p.ndim < 1 or p.shape[-1] < 1:
        raise ValueError(f"relative phases need one entry per leg on the last axis, got shape {p.shape}")
    i, j = upper_indices(p.shape[-1])
    upper = wrap_phase(2.0 * math.pi * (p[..., j] - p[..., i]))
    return skew_from_upper(upper)


def canonical_phase_matrix(gait: str) -> np.ndarray:
    """The 4×4 phase matrix (rad) of a canonical gait (``walk``, ``trot``, ``pace``, ``bound``).

    Trot gives ``φ_0j = [0, π, π, 0]`` (the paper's Trot B row ``[0, −3.14, −3.14, 0.03]`` up to the ±π
    identification).
    """
    if gait not in CANONICAL_GAITS:
        raise FieldError("<input>", "gait", gait, f"one of {', '.join(GAIT_NAMES)}", "unknown gait")
    return phase_matrix_from_relative_phases(CANONICAL_GAITS[gait])


def initial_phases(init_gait: str, seed: int, n_legs: int = GAIT_N_LEGS) -> tuple[float, ...]:
    """Relative phases (cycles in [0, 1), first leg 0) of a start pattern ``init_gait`` (:data:`INIT_GAITS`): a
    canonical gait's, or for ``random`` one uniform draw per further leg from ``seed`` (the same seed, the same
    start)."""
    if init_gait == "random":
        rng = np.random.default_rng([int(seed), RANDOM_START_STREAM])
        return (0.0, *(float(x) for x in rng.uniform(0.0, 1.0, n_legs - 1)))
    if init_gait not in CANONICAL_GAITS:
        raise FieldError("<input>", "init_gait", init_gait, "one of " + ", ".join(INIT_GAITS), "unknown start pattern")
    return tuple(float(x) for x in CANONICAL_GAITS[init_gait])


def phase_row_from_matrix(phi) -> np.ndarray:
    """Leading row ``φ_0j`` (…, n) in rad of phase matrices (…, n, n)."""
    m = np.asarray(phi, dtype=float)
    if m.ndim < 2 or m.shape[-1] != m.shape[-2]:
        raise ValueError(f"a phase matrix must be square (n × n legs), got shape {m.shape}")
    return m[..., 0, :].copy()


def _as_row(phases, field: str = "phases", n_legs: int = GAIT_N_LEGS) -> np.ndarray:
    """A leading phase row (n_legs,) in rad from an n_legs × n_legs matrix, an n_legs-row (first entry 0) or an
    (n_legs − 1)-row (0 implied); the quadruped's 4 legs by default."""
    n = int(n_legs)
    try:
        a = np.asarray(phases, dtype=float)
    except (TypeError, ValueError):
        raise FieldError("<input>", field, phases, f"{n} numbers in rad (leading row φ_0j) or a {n}×{n} matrix",
                         "not numeric") from None
    if a.shape == (n, n):
        a = a[0]
    elif a.shape == (n - 1,):
        a = np.concatenate([[0.0], a])
    elif a.shape != (n,):
        others = ", ".join(f"φ_0{k}" for k in range(1, n))
        raise FieldError("<input>", field, phases, f"{n} numbers in rad (leading row φ_0j, first = 0), {n - 1} numbers "
                         f"({others}) or a {n}×{n} phase matrix", f"wrong shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise FieldError("<input>", field, phases, "finite numbers in rad", "not finite")
    if abs(a[0]) > ROW_ZERO_TOL:
        raise FieldError("<input>", f"{field}[0]", float(a[0]), "0 (φ_00, the diagonal of the phase matrix)",
                         "the leading row of a phase matrix starts with 0")
    return a


def relative_phases(phases, n_legs: int = GAIT_N_LEGS) -> np.ndarray:
    """Relative phases ``p_j = φ_0j / 2π mod 1`` (n_legs,) in cycles from a leading row (rad) or an
    n_legs × n_legs matrix (the quadruped's 4 legs by default)."""
    row = _as_row(phases, n_legs=n_legs)
    p = np.mod(row / (2.0 * math.pi), 1.0)
    p[p >= 1.0] = 0.0  # mod can return 1.0 for tiny negative inputs
    return p


# ---------------------------------------------------------------------------------------------------------
# Distance and classification
# ---------------------------------------------------------------------------------------------------------


def circular_differences(p, g) -> np.ndarray:
    """Per-leg circular distance ``min(|p − g| mod 1, 1 − |p − g| mod 1)`` in cycles (∈ [0, ½]); broadcasts."""
    a = np.mod(np.abs(np.asarray(p, dtype=float) - np.asarray(g, dtype=float)), 1.0)
    return np.minimum(a, 1.0 - a)


def gait_distances(p) -> np.ndarray:
    """Distance (cycles) of relative phases ``p`` (…, 4) to every canonical gait → (…, n_gaits).

    The distance is the Euclidean norm over the 4 legs of :func:`circular_differences`.
    """
    p = np.asarray(p, dtype=float)
    d = circular_differences(p[..., None, :], _GAIT_ARRAY)
    return np.sqrt(np.sum(d * d, axis=-1))


def classify(phases) -> GaitMatch:
    """Nearest canonical gait of a phase pattern.

    :param phases: the leading row ``φ_0j`` of a phase matrix in rad (4 numbers, first 0; or the 3 numbers
        ``φ_01, φ_02, φ_03``), or a whole 4×4 phase matrix (rad).
    :returns: a :class:`GaitMatch` (distances in cycles).
    :raises FieldError: for a malformed pattern.
    """
    p = relative_phases(phases)
    dist = gait_distances(p)
    best = int(np.argmin(dist))
    return GaitMatch(
        gait=GAIT_NAMES[best],
        distance=float(dist[best]),
        relative_phases=tuple(float(v) for v in p),
        all_distances={g: float(d) for g, d in zip(GAIT_NAMES, dist, strict=True)},
    )


def random_baseline_distance(n: int = 100_000, seed: int = 0) -> float:
    """Mean nearest-gait distance (cycles) of random phase matrices, by Monte Carlo.

    The 6 free entries of each skew-symmetric matrix are drawn uniformly in ``(−π, π]``; only the leading row
    ``φ_01, φ_02, φ_03`` enters the classification, so its relative phases are i.i.d. uniform on [0, 1).
    With the default ``n`` and ``seed`` this gives ≈ 0.321 (the paper quotes ≈ 0.25; see ``docs/gaits.md``).
    """
    if n < 1:
        raise FieldError("<input>", "n", n, "an integer ≥ 1", "too few samples")
    rng = np.random.default_rng(seed)
    legs = GAIT_N_LEGS
    upper = rng.uniform(-math.pi, math.pi, size=(n, legs * (legs - 1) // 2))
    row = np.concatenate([np.zeros((n, 1)), upper[:, :legs - 1]], axis=1)
    p = np.mod(row / (2.0 * math.pi), 1.0)
    return float(np.mean(np.min(gait_distances(p), axis=-1)))


# ---------------------------------------------------------------------------------------------------------
# From oscillator histories
# ---------------------------------------------------------------------------------------------------------


def time_averaged_phase_matrix(x, y) -> np.ndarray:
    """Time-averaged phase matrix (rad) from oscillator state histories.

    :param x: in-phase states, shape (T, L) or (T, n, L) (time first, the L legs last in leg order).
    :param y: quadrature states, same shape.
    :returns: (L, L) or (n, L, L): the circular mean over time of the pairwise phase differences
        ``θ_i − θ_j`` with ``θ = atan2(y, x)``, i.e. ``arg(mean_t exp(i(θ_i − θ_j)))``, wrapped into
        ``(−π, π]`` on the upper triangle; the lower triangle is its exact negation, the diagonal 0.
        This is the convention of the phase matrix ``φ_ij`` of the CPG.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim not in (2, 3) or x.shape[-1] < 1:
        raise ValueError(f"x and y must both have shape (T, legs) or (T, n, legs); got {x.shape} and {y.shape}")
    return time_averaged_phase_matrix_of_phases(np.arctan2(y, x))


def time_averaged_phase_matrix_of_phases(theta) -> np.ndarray:
    """:func:`time_averaged_phase_matrix` from leg phase histories ``theta`` (rad, shape (T, L) or (T, n, L), the L
    legs in leg order), as a controller reports them (:meth:`glamdring_core.env.controller.Controller.leg_phases`)."""
    theta = np.asarray(theta, dtype=float)
    if theta.ndim not in (2, 3) or theta.shape[-1] < 1:
        raise ValueError(f"theta must have shape (T, legs) or (T, n, legs); got {theta.shape}")
    i, j = upper_indices(theta.shape[-1])
    diff = theta[..., i] - theta[..., j]  # (T, [n,] 6)
    mean = np.mean(np.exp(1j * diff), axis=0)
    return skew_from_upper(wrap_phase(np.angle(mean)))


def phase_coherence(x, y) -> np.ndarray:
    """Resultant length ∈ [0, 1] of each pairwise phase difference over time (1 = perfectly locked).

    Same inputs as :func:`time_averaged_phase_matrix` (L legs); returns (m,) or (n, m), ``m = L (L − 1) / 2``, in
    :func:`upper_indices` order.
    """
    theta = np.arctan2(np.asarray(y, dtype=float), np.asarray(x, dtype=float))
    i, j = upper_indices(theta.shape[-1])
    return np.abs(np.mean(np.exp(1j * (theta[..., i] - theta[..., j])), axis=0))
