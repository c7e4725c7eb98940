"""Replicas of a design search's candidate bodies: selection that sees training noise.

One group training of a body is one draw from a wide distribution: two trainings of the same body with the same
motors can end at gaits of clearly different CoT, so one training cannot rank two bodies. With ``[search] replicas``
= R > 1 the design search trains each of its K // R candidate bodies R times, in groups that differ only in their
training seed. A body is ranked on the **median** of its replicas' scores — what a second training would
reproduce — with replicas that fail a check counted first (fewer failures rank higher), and its **best** replica is
the one refined and shipped. ``result.json`` reports every finalist's replicas so a user sees how sure the ranking is.
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import attrs


def replica_count(requested: int, k: int) -> int:
    """Replicas per body of a design search of ``k`` trained variants: the spec's ``replicas``, at most ``k``."""
    return max(1, min(int(requested), int(k)))


@attrs.frozen
class BodyReplicas:
    """The replicas of one body as judged so far: each replica's variant and objective score (None: it fails a
    check). Scores are in the objective's own units and direction."""

    body: int
    """The body's key (its first replica's variant index)."""
    scores: Mapping[int, float | None]
    """Variant index → its score, None where that replica is infeasible."""

    @property
    def failures(self) -> int:
        return sum(s is None for s in self.scores.values())

    def median(self) -> float | None:
        """Median score of the feasible replicas (None when none is feasible)."""
        ok = [s for s in self.scores.values() if s is not None]
        return float(statistics.median(ok)) if ok else None

    def best(self, sign: float) -> int | None:
        """The variant of the best feasible replica (ties: lower variant index), None when none is feasible."""
        ok = [(sign * s, v) for v, s in self.scores.items() if s is not None]
        return min(ok)[1] if ok else None

    def rank_key(self, sign: float) -> tuple[int, float, int]:
        """Sort key, best first: fewer failing replicas, then the better median, then the body's index."""
        med = self.median()
        return (self.failures, float("inf") if med is None else sign * med, self.body)


def bodies_of(variants: Iterable[Any], scores: Mapping[int, float | None]) -> list[BodyReplicas]:
    """Group ``scores`` (variant index → score or None) by body (``Variant.body_key``), in first-replica order."""
    by_body: dict[int, dict[int, float | None]] = {}
    for v in variants:
        if v.index in scores:
            by_body.setdefault(v.body_key, {})[v.index] = scores[v.index]
    return [BodyReplicas(b, s) for b, s in by_body.items()]


def replica_scores(variants: Sequence[Any], as_built: Sequence[Any],
                   refined: Sequence[tuple[Any, float | None]]) -> dict[int, float | None]:
    """Every replica's score (None: infeasible) as built (``AsBuilt`` of the motor revisit), with each refined
    finalist's score (``(Refined, score)``) in place of its own."""
    scores = {a.variant: (a.score if a.feasible else None) for a in as_built}
    for rf, s in refined:
        scores[rf.variant] = s if rf.feasible else None
    return scores


def has_replicas(variants: Iterable[Any]) -> bool:
    """Whether any variant is a replica of a body (``Variant.body`` set): the design search ranks by body then."""
    return any(v.body is not None for v in variants)


def rank_bodies(bodies: Sequence[BodyReplicas], sign: float) -> list[BodyReplicas]:
    """Bodies best first (:meth:`BodyReplicas.rank_key`)."""
    return sorted(bodies, key=lambda b: b.rank_key(sign))


def replica_records(body: BodyReplicas, metrics: Mapping[int, Any], sources: Mapping[int, str]) -> dict[str, Any]:
    """``result.json`` ``finalists[].replicas`` and their spread: per replica its variant, feasibility, CoT, velocity,
    score and policy source (``as built``: the group policy zero-shot as built, ``refined``/``group``/``init``: the
    refined replica's kept policy), and min / median / max of the feasible replicas' CoT."""
    reps = []
    for v, s in sorted(body.scores.items()):
        m = metrics[v]
        reps.append({"variant": v, "feasible": s is not None, "cot": m.cot, "velocity": m.velocity, "score": s,
                     "policy_source": sources.get(v, "as built")})
    cots = sorted(r["cot"] for r in reps if r["feasible"] and r["cot"] is not None)
    spread = ({"cot_min": cots[0], "cot_median": float(statistics.median(cots)), "cot_max": cots[-1],
               "cot_max_over_min": cots[-1] / cots[0] if cots[0] > 0 else None} if cots else {})
    return {"replicas": reps, "replica_spread": {"n": len(reps), "feasible": len(cots), **spread}}
