"""Checkpoint selection: which of a group training's policies becomes the group's result.

PPO's last policy is not its best: the return is noisy from update to update and a policy that walked can
forget it. Every ``TrainingConfig.select_every`` updates the current policy is evaluated on every variant of the
group exactly as the final evaluation does (deterministic, ``settle_seconds`` + ``eval_seconds``), and kept when
its :class:`SelectionScore` is better than the best so far. The score is lexicographic, feasibility first:

1. variants that pass every feasibility check against the catalogue (upright, mean velocity inside
   [v_min, v_max], per-actuator power ≤ P_max, a motor covering every operating point with the margin);
2. variants upright for the whole evaluation;
3. the design objective over the feasible variants: the mean of the objective's score, signed so that larger is
   better (−CoT for ``cot``); with no feasible variant, the mean velocity of the upright ones (progress towards
   the band).

Because the final evaluation is the same deterministic rollout, the selected checkpoint's score is exactly
what the synthesis then sees.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import attrs
import numpy as np

from glamdring_core.extend import registry as plugins
from glamdring_core.judge.feasibility import check_variant
from glamdring_core.judge.ranking import objective_metrics


@attrs.frozen(order=True)
class SelectionScore:
    """Lexicographic checkpoint score (larger is better)."""

    feasible: int
    upright: int
    objective: float

    def to_list(self) -> list[float]:
        return [self.feasible, self.upright, self.objective]


def score_checkpoint(metrics: Sequence[Any], v_min: float, v_max: float, p_max: float, catalog: Any,
                     margin: float, objective: str, thermal: bool = True) -> SelectionScore:
    """The :class:`SelectionScore` of one evaluation (a list of ``VariantMetrics``) of a group's policy
    (``thermal``: whether feasibility includes the continuous-duty check)."""

    obj = plugins.registry("objective").get(objective)
    sign = 1.0 if obj.direction == "max" else -1.0
    feasible, scores = 0, []
    for m in metrics:
        verdict = check_variant(m, v_min, v_max, p_max, catalog, margin, thermal=thermal)
        if not verdict.feasible:
            continue
        feasible += 1
        s = obj.score(objective_metrics(m, verdict, catalog, margin, v_min, v_max))
        if s is not None:
            scores.append(sign * s)
    upright = [m for m in metrics if m.upright]
    if scores:
        value = float(np.mean(scores))
    else:
        value = float(np.mean([min(m.velocity, v_max) for m in upright])) if upright else 0.0
    return SelectionScore(feasible, len(upright), value)
