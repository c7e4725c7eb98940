"""Zero-shot evaluation of many bodies under one policy: the design screen of synthesis and ``glamdring map``.

:func:`screen_points` spreads N admissible bodies over the link box (a scrambled Sobol sequence, seeded, inadmissible
points skipped); :func:`evaluate_robots` rolls a policy out deterministically on a list of robot descriptions,
batched (one vectorised env per chunk) and across the local executor's worker processes. Synthesis screens with its
init policy (``[search] screen``); ``glamdring map`` evaluates a grid.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import qmc

from glamdring_core.evaluation.rollouts import VariantMetrics, evaluate_variants
from glamdring_core.extend import registry as plugins
from glamdring_core.robot.design import LinkBounds, Morphology
from glamdring_core.training.policy_files import load_policy
from glamdring_core.training.ppo import set_torch_threads

#: Robots per vectorised evaluation env: large enough that the policy's batched forward pass and the fused physics
#: step dominate, small enough that chunks spread over the workers and report progress.
CHUNK = 64
#: Largest screen a spec may ask for (``[search] screen``): 4096 bodies take minutes to evaluate on 2 cores.
MAX_SCREEN = 4096


def screen_points(bounds: LinkBounds, n: int, seed: int, rules: Any) -> list[Morphology]:
    """``n`` admissible bodies spread over ``bounds``: the first ``n`` admissible points of a scrambled 2-D Sobol
    sequence seeded with ``seed`` (low discrepancy: any prefix covers the box evenly; a different seed shifts it)."""

    if n <= 0:
        return []
    sobol = qmc.Sobol(d=2, scramble=True, rng=np.random.default_rng([int(seed), 0x5C4E]))
    lo, span = bounds.lo, bounds.hi - bounds.lo
    found: list[Morphology] = []
    m = int(2 ** np.ceil(np.log2(max(2 * n, 2))))
    for _ in range(8):  # the box is never less than 1/2⁷ admissible for the default rules; stop regardless
        pts = lo + sobol.random(m) * span
        ok = rules.mask(pts[:, 0], pts[:, 1])
        found += [Morphology(float(u), float(ll)) for (u, ll), good in zip(pts, ok, strict=True) if good]
        if len(found) >= n:
            return found[:n]
    return found


def evaluate_chunk(args: tuple) -> list[dict[str, Any]]:
    """Worker entry point (picklable): evaluate ``robots`` under the policy in ``policy_dir`` (None: the CPG's
    initial parameters, no policy)."""
    robots, policy_dir, band, options = args

    set_torch_threads(1)
    if policy_dir is None:
        return [m.to_dict() for m in evaluate_variants(list(robots), None, band, zero_action=True, **options)]
    policy, _ = load_policy(Path(policy_dir))
    return [m.to_dict() for m in evaluate_variants(list(robots), policy, band, **options)]


def evaluate_robots(robots: Sequence[Any], policy_dir: str | Path | None, band: Any, options: dict[str, Any],
                    workers: int | None = None, log: Callable[[str], None] | None = None) -> list[Any]:
    """Deterministic evaluations (:class:`~glamdring_core.evaluation.rollouts.VariantMetrics`, in order) of ``robots`` under
    the policy in ``policy_dir``, in chunks of :data:`CHUNK` over the local executor's workers. ``options`` are
    :func:`~glamdring_core.evaluation.rollouts.evaluate_variants` keyword options."""

    if not robots:
        return []
    executor = plugins.registry("executor").get("local")(workers)
    n_chunks = max(executor.workers, -(-len(robots) // CHUNK))
    n_chunks = min(n_chunks, len(robots))
    chunks = [tuple(robots[c::n_chunks]) for c in range(n_chunks)]
    src = None if policy_dir is None else str(policy_dir)
    results = executor.map(evaluate_chunk, [(c, src, band, options) for c in chunks])
    metrics: list[Any] = [None] * len(robots)
    for c, res in enumerate(results):
        for j, m in enumerate(res):
            metrics[c + j * n_chunks] = VariantMetrics.from_dict(m)
    if log:
        log(f"evaluated {len(robots)} bodies zero-shot")
    return metrics
