"""Reproductions of the paper's experiments (§ Experiments): ``ablation``, ``payload`` and ``gaits``.

Each experiment writes into its output directory ``DIR``: ``table.md`` (the Markdown tables, with the paper's
numbers side by side), ``<name>.csv`` (one row per measured design), ``<name>.json`` (every number, the options and
the paper's numbers) and ``<name>.png``. Every training is a sub-run in its own directory, so a rerun with the same
``DIR`` reuses every finished sub-run and only does what is missing:

* ``ablation``  — ``DIR/<spec>/s<seed>/glamdring`` (a whole synthesis, :func:`synthesize`),
  ``DIR/<spec>/s<seed>/go2_own_motor`` and ``.../go2_glamdring_motor`` (one fixed-geometry CPG training each);
* ``payload``   — ``DIR/train<P>pct/s<seed>`` (a synthesis' training stages at payload P % of nominal mass) and
  ``.../zeroshot/eval_<Q>pct.json`` (the zero-shot evaluation of every variant at Q %);
* ``gaits``     — trains the gait test's settings (:data:`~glamdring_core.experiments.paper.GAIT_SWEEP`: a spec
  sweep and start-pattern controls) into ``DIR/sweep/<setting>`` and classifies them with every synthesis, baseline
  and payload sub-run under ``DIR`` and the ``--include`` folders.

Definitions (also in ``docs/experiments.md``): mean ± std over seeds use the population std (``ddof = 0``);
a design "passes velocity+power" when it stays upright, its mean velocity lies in [v_min, v_max] and every actuator's
time-averaged power is ≤ P_max; it is "actuator-feasible" when in addition some catalogue motor per joint type covers
its logged operating points with the spec's margin (:func:`check_variant`), or, for the fixed-motor baselines, when the
fixed motors do (:func:`check_with_actuators`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from glamdring_core.base.errors import FieldError
from glamdring_core.experiments.ablation import ablation_cell, run_ablation
from glamdring_core.experiments.common import ExperimentOptions, ExperimentResult, experiment_spec
from glamdring_core.experiments.gaits import best_worst, collect_designs, run_gaits
from glamdring_core.experiments.paper import (
    ABLATION_SPECS,
    EVAL_PAYLOAD_FRACTIONS,
    METHODS,
    PAPER_ABLATION,
    PAPER_GAITS,
    PAPER_RANDOM_BASELINE,
    TRAIN_PAYLOAD_FRACTIONS,
)
from glamdring_core.experiments.payload import run_payload
from glamdring_core.extend import registry as plugins

__all__ = ["ABLATION_SPECS", "EVAL_PAYLOAD_FRACTIONS", "EXPERIMENTS", "METHODS", "PAPER_ABLATION", "PAPER_GAITS",
           "PAPER_RANDOM_BASELINE", "TRAIN_PAYLOAD_FRACTIONS", "ExperimentOptions", "ExperimentResult", "ablation_cell",
           "best_worst", "collect_designs", "experiment_spec", "run_ablation", "run_experiment", "run_gaits",
           "run_payload"]

EXPERIMENTS: dict[str, Callable[..., ExperimentResult]] = {"ablation": run_ablation, "payload": run_payload,
                                                           "gaits": run_gaits}


def run_experiment(name: str, opts: ExperimentOptions, include: Sequence[Path] = (),
                   specs: Sequence[str] = ()) -> ExperimentResult:
    """Run experiment ``name`` (``ablation``, ``payload`` or ``gaits``) into ``opts.out``, resuming its sub-runs;
    ``specs`` restricts the ablation to some of its bundled specs."""
    if name not in EXPERIMENTS:
        raise FieldError("<cli>", "NAME", name, "one of " + ", ".join(EXPERIMENTS), "unknown experiment")
    if include and name != "gaits":
        raise FieldError("<cli>", "--include", list(map(str, include)), "only with the gaits experiment",
                         "not used by " + name)
    plugins.registry("simulator").get(opts.backend)
    plugins.registry("executor").get(opts.executor)
    if opts.k is not None and name != "payload":
        raise FieldError("<cli>", "--k", opts.k, "only with the payload experiment", "not used by " + name)
    if specs and name != "ablation":
        raise FieldError("<cli>", "--spec", list(specs), "only with the ablation experiment", "not used by " + name)
    if name == "gaits":
        return run_gaits(opts, include)
    if specs:

        bad = [s for s in specs if s not in ABLATION_SPECS]
        if bad:
            raise FieldError("<cli>", "--spec", bad[0], "one of " + ", ".join(ABLATION_SPECS), "unknown ablation spec")
        return run_ablation(opts, tuple(dict.fromkeys(specs)))
    return EXPERIMENTS[name](opts)
