"""JSON Schemas of the files in a run directory, checked on every read (:func:`glamdring_core.base.atomic_io.read_json`).

A run directory is data a user may have copied, edited or received from someone else, so nothing read back from
it is trusted: each file has a schema here (types, required keys, sizes and physical ranges), and a file that does
not match is a :class:`~glamdring_core.base.errors.BundleError` naming the file, the JSON path and the problem — never a
``KeyError`` or a traceback deep in the pipeline. Ranges are generous physical limits (legs up to 5 m, a policy up
to :data:`glamdring_core.base.limits.MAX_LAYERS` × :data:`glamdring_core.base.limits.MAX_LAYER_SIZE` units), not the ranges a
particular spec allows; the spec a bundle carries is re-validated with the spec file's own ranges
(:meth:`glamdring_core.bundle.record.RunResult.from_dict`).

Validation uses ``jsonschema`` (Draft 2020-12).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import jsonschema

from glamdring_core.base.errors import BundleError
from glamdring_core.base.layout import JointLayout
from glamdring_core.base.limits import MAX_LAYER_SIZE, MAX_LAYERS

#: Longest link a bundle may describe (m): far above any admissible box (≈ 0.1–0.6 m).
MAX_LINK = 5.0

_NUM: dict[str, Any] = {"type": "number"}
_NUM_OR_NULL: dict[str, Any] = {"type": ["number", "null"]}
_NONNEG: dict[str, Any] = {"type": "number", "minimum": 0}
_LINK: dict[str, Any] = {"type": "number", "exclusiveMinimum": 0, "maximum": MAX_LINK}
_INDEX: dict[str, Any] = {"type": "integer", "minimum": 0, "maximum": 1_000_000}


def joint_table_schema(layout: JointLayout | None = None) -> dict[str, Any]:
    """A joint type → gain table (``kp`` N·m/rad or ``kd`` N·m·s/rad), each in [0, 1e6]: every joint type of
    ``layout``, or (None) at least one joint type of any name."""
    gain = {"type": "number", "minimum": 0, "maximum": 1e6}
    if layout is None:
        return {"type": "object", "minProperties": 1, "additionalProperties": gain}
    return {"type": "object", "required": list(layout.joint_types), "properties": {j: dict(gain) for j in layout.joint_types}}


def stance_schema(layout: JointLayout | None = None) -> dict[str, Any]:
    """A stance pose: joint type → angle in [−3.2, 3.2] rad for every joint type of a leg of ``layout`` (None: any
    joint types, at least one), and ``height`` (hip → foot, m) in (0, 2 × :data:`MAX_LINK`]."""
    angle = {"type": "number", "minimum": -3.2, "maximum": 3.2}
    height = {"type": "number", "exclusiveMinimum": 0, "maximum": 2 * MAX_LINK}
    if layout is None:
        return {"type": "object", "required": ["height"], "minProperties": 2, "properties": {"height": height},
                "additionalProperties": angle}
    return {"type": "object", "required": [*layout.joint_types, "height"],
            "properties": {**{j: dict(angle) for j in layout.joint_types}, "height": height}}


def actuators_schema(layout: JointLayout | None = None) -> dict[str, Any]:
    """A joint type → catalogue motor name table: every joint type of ``layout`` (None: at least one of any name),
    names of at most 200 characters."""
    name = {"type": "string", "maxLength": 200}
    if layout is None:
        return {"type": "object", "minProperties": 1, "additionalProperties": name}
    return {"type": "object", "required": list(layout.joint_types), "additionalProperties": name}


_JOINT_TABLE: dict[str, Any] = joint_table_schema()

BOUNDS: dict[str, Any] = {
    "type": "object", "required": ["upper", "lower"],
    "properties": {k: {"type": "array", "items": _LINK, "minItems": 2, "maxItems": 2} for k in ("upper", "lower")},
}
"""``bounds.json``: the admissible link box ``{"upper": [lo, hi], "lower": [lo, hi]}`` (m)."""

STANCE: dict[str, Any] = stance_schema()
"""A stance pose of any robot (:func:`stance_schema` without a layout): the family that reads it checks its joints."""

VARIANT: dict[str, Any] = {
    "type": "object", "required": ["index", "l_upper", "l_lower", "group", "kp", "kd", "stance"],
    "properties": {"index": _INDEX, "group": _INDEX, "l_upper": _LINK, "l_lower": _LINK, "kp": _JOINT_TABLE,
                   "kd": _JOINT_TABLE, "stance": STANCE,
                   "actuators": {"oneOf": [{"type": "null"}, actuators_schema()]}, "body": _INDEX},
}
VARIANTS: dict[str, Any] = {"type": "array", "items": VARIANT, "minItems": 1, "maxItems": 1024}
"""``variants.json``: one entry per sampled variant (at least one; K ≤ 1024)."""

_POINTS: dict[str, Any] = {"type": "array", "maxItems": 100_000,
                           "items": {"type": "array", "items": _NONNEG, "minItems": 2, "maxItems": 2}}

METRICS: dict[str, Any] = {
    "type": "object",
    "required": ["velocity", "upright", "upright_fraction", "first_fall_time", "actuator_power", "max_actuator_power",
                 "total_power", "cot", "total_mass", "operating_points", "cpg", "phases", "seconds"],
    "additionalProperties": False,
    "properties": {
        "velocity": {"type": "number", "minimum": -100, "maximum": 100},
        "upright": {"type": "boolean"},
        "upright_fraction": {"type": "number", "minimum": 0, "maximum": 1},
        "first_fall_time": _NUM_OR_NULL,
        "actuator_power": {"type": "array", "items": _NONNEG, "minItems": 12, "maxItems": 12},
        "max_actuator_power": _NONNEG,
        "total_power": _NONNEG,
        "cot": _NUM_OR_NULL,
        "total_mass": {"type": "number", "exclusiveMinimum": 0, "maximum": 1e4},
        "operating_points": {"type": "object", "additionalProperties": _POINTS},
        "cpg": {"type": "object"},
        "phases": {"type": "array", "items": _NUM, "maxItems": 64},
        "seconds": _NONNEG,
        "mechanical_power": _NONNEG,
        "cot_mechanical": _NUM_OR_NULL,
        "joint_stats": {"oneOf": [{"type": "null"}, {
            "type": "object", "required": ["tau_sq", "mech_pos", "mech"], "additionalProperties": False,
            "properties": {"tau_sq": {"type": "array", "items": _NONNEG, "minItems": 12, "maxItems": 12},
                           "mech_pos": {"type": "array", "items": _NONNEG, "minItems": 12, "maxItems": 12},
                           "mech": {"type": "array", "items": _NUM, "minItems": 12, "maxItems": 12}}}]},
    },
}
"""One variant's evaluation (:class:`glamdring_core.evaluation.rollouts.VariantMetrics`)."""
SCREEN: dict[str, Any] = {
    "type": "array", "maxItems": 4096,
    "items": {"type": "object", "required": ["upper", "lower", "actuators", "metrics"],
              "properties": {"upper": _LINK, "lower": _LINK, "index": _INDEX, "metrics": METRICS,
                             "actuators": actuators_schema()}},
}
"""``screen.json`` / ``screen_rebuilt.json``: one screened body each, its motors and zero-shot evaluation."""

FRONT: dict[str, Any] = {
    "type": "array", "maxItems": 2_000_000,
    "items": {"type": "object",
              "required": ["upper", "lower", "actuators", "velocity", "cot", "cot_mechanical", "max_actuator_power",
                           "payload_margin", "cost_usd", "feasible"],
              "properties": {"upper": _LINK, "lower": _LINK, "velocity": {"type": "number"}, "cot": _NUM_OR_NULL,
                             "cost_usd": _NONNEG, "feasible": {"type": "boolean"}, "pareto": {"type": "boolean"}}},
}
"""``front.json``: every screened body × motor set that meets the spec."""

EVALUATION: dict[str, Any] = {"type": "array", "items": METRICS, "minItems": 1, "maxItems": 1024}
"""``groups/gNN/evaluation.json`` and ``evaluations.json``: one :data:`METRICS` per variant."""

FINGERPRINT: dict[str, Any] = {"type": "object", "required": ["fingerprint"],
                               "properties": {"fingerprint": {"type": "string", "maxLength": 64}}}


def policy_meta_schema() -> dict[str, Any]:
    """``policy.json`` (and ``best.json``, ``checkpoint.json``): sizes checked before any network is built."""

    return {
        "type": "object", "required": ["obs_dim", "action_dim", "net_arch"],
        "properties": {
            "obs_dim": {"type": "integer", "minimum": 1, "maximum": 4096},
            "action_dim": {"type": "integer", "minimum": 1, "maximum": 256},
            "net_arch": {"type": "array", "minItems": 1, "maxItems": MAX_LAYERS,
                         "items": {"type": "integer", "minimum": 1, "maximum": MAX_LAYER_SIZE}},
            "log_std_init": {"type": "number", "minimum": -20, "maximum": 5},
            "action_mode": {"enum": ["increment", "target"]},
            "num_timesteps": {"type": "integer", "minimum": 0, "maximum": MAX_TIMESTEPS},
            "total_timesteps": {"type": "integer", "minimum": 1, "maximum": MAX_TIMESTEPS},
            "learning_rate": {"type": "number", "exclusiveMinimum": 0, "maximum": 1},
            "return_rms": {"type": "object", "required": ["mean", "var", "count"],
                           "properties": {"mean": {"type": "number", "minimum": -1e12, "maximum": 1e12},
                                          "var": {"type": "number", "minimum": 0, "maximum": 1e24},
                                          "count": {"type": "number", "minimum": 0, "maximum": 1e15}}},
            "observation_bounds": {"type": "array", "minItems": 2, "maxItems": 2,
                                   "items": {"type": "array", "items": _LINK, "minItems": 2, "maxItems": 2}},
            "controller": {"type": "string", "maxLength": 200},
        },
    }


#: Most env-steps a policy file may record (ten times the largest budget a spec or ``pretrain`` allows).
MAX_TIMESTEPS = 10 * 10**9

_PAIR: dict[str, Any] = {"type": "array", "minItems": 2, "maxItems": 2}
PRIOR: dict[str, Any] = {
    "type": "object", "required": ["ranges", "steps", "seed"],
    "properties": {
        "steps": {"type": "integer", "minimum": 1, "maximum": 10**9},
        "seed": {"type": "integer", "minimum": 0, "maximum": 2**32 - 1},
        "wall_seconds": _NUM_OR_NULL,
        "ranges": {
            "type": "object",
            "required": ["upper", "lower", "payload", "v_min", "v_max", "p_max", "body", "catalog", "catalog_digest",
                         "controller", "action_mode", "net_arch", "physics_dt", "control_dt"],
            "properties": {
                "upper": {**_PAIR, "items": _LINK}, "lower": {**_PAIR, "items": _LINK},
                "payload": {**_PAIR, "items": {"type": "number", "minimum": 0, "maximum": 1000}},
                "v_min": {"type": "number", "minimum": 0, "maximum": 100},
                "v_max": {"type": "number", "minimum": 0, "maximum": 100},
                "p_max": {"type": "number", "exclusiveMinimum": 0, "maximum": 1e6},
                "body": {"type": "object", "maxProperties": 16,
                         "additionalProperties": {"type": "number", "minimum": 0, "maximum": 1e4}},
                "catalog": {"type": "string", "maxLength": 4096},
                "catalog_digest": {"type": "string", "maxLength": 64},
                "controller": {"type": "string", "maxLength": 200},
                "action_mode": {"enum": ["increment", "target"]},
                "net_arch": {"type": "array", "minItems": 1, "maxItems": 4,
                             "items": {"type": "integer", "minimum": 1, "maximum": 1024}},
                "physics_dt": {"type": "number", "minimum": 0.0001, "maximum": 0.05},
                "control_dt": {"type": "number", "minimum": 0.0001, "maximum": 0.1},
            },
        },
    },
}
"""``prior.json`` of a pretrain output: what the prior covers (:class:`glamdring_core.training.prior.PriorRanges`), its
budget and seed, every value typed and ranged (the spec's own training-override ranges for the periods)."""

PRETRAIN_SETTINGS: dict[str, Any] = {
    "type": "object", "required": ["steps", "seed", "spec"],
    "properties": {"steps": {"type": "integer", "minimum": 1, "maximum": 10**9},
                   "seed": {"type": "integer", "minimum": 0, "maximum": 2**32 - 1}, "spec": {"type": "object"}},
}
"""``pretrain.json``: the settings a pretrain output was started with (a rerun with others is refused)."""


DESIGN_ROBOT: dict[str, Any] = {"type": "object", "required": ["variant", "actuators"],
                                "properties": {"variant": _INDEX, "actuators": {"type": "object"}}}

CANDIDATE: dict[str, Any] = {"type": "object", "required": ["variant", "actuators"],
                             "properties": {"variant": _INDEX,
                                            "actuators": {"type": "object",
                                                          "additionalProperties": {"type": "string"}}}}
"""``refine/<key>/candidate.json``: which variant and motors a refine directory holds."""

TRAINING_LOG: dict[str, Any] = {"type": "object", "properties": {"timesteps": {"type": "array", "items": _NUM},
                                                                 "per_variant": {"type": "array"}}}
"""``groups/gNN/training.json``: the learning diagnostics (rows of numbers per PPO update)."""

RESULT_DESIGN: dict[str, Any] = {
    "type": "object",
    "required": ["variant", "link_lengths", "actuators", "pd", "stance", "cpg"],
    "properties": {
        "variant": _INDEX,
        "link_lengths": {"type": "object", "required": ["upper", "lower"],
                         "properties": {"upper": _LINK, "lower": _LINK}},
        "actuators": actuators_schema(),
        "actuator_cost_usd": _NONNEG,
        "pd": {"type": "object", "required": ["kp", "kd"], "properties": {"kp": _JOINT_TABLE, "kd": _JOINT_TABLE}},
        "stance": STANCE,
        "cpg": {"type": "object"},
    },
}
"""``result.json`` ``design`` (when feasible)."""

VARIANT_ROW: dict[str, Any] = {
    "type": "object",
    "required": ["index", "group", "link_lengths", "metrics", "envelope_points", "gait", "feasible", "reasons",
                 "actuators"],
    "properties": {
        "index": _INDEX, "group": _INDEX,
        "link_lengths": {"type": "object", "required": ["upper", "lower"],
                         "properties": {"upper": _LINK, "lower": _LINK}},
        "metrics": {"type": "object", "required": ["velocity", "upright", "max_actuator_power"],
                    "properties": {"velocity": {"type": "number", "minimum": -100, "maximum": 100},
                                   "upright": {"type": "boolean"}, "max_actuator_power": _NONNEG,
                                   "cot": _NUM_OR_NULL, "total_mass": {"type": "number", "exclusiveMinimum": 0}}},
        "envelope_points": {"type": "object", "additionalProperties": _POINTS},
        "gait": {"type": "object", "required": ["phases"],
                 "properties": {"phases": {"type": "array", "items": _NUM, "maxItems": 64}}},
        "feasible": {"type": "boolean"},
        "reasons": {"type": "array", "items": {"type": "string"}},
        "actuators": {"type": "object", "additionalProperties": {"type": ["string", "null"]}},
        "rank": {"type": ["integer", "null"], "minimum": 0},
    },
}
"""One row of ``result.json`` ``variants``."""

REFINE_ENTRY: dict[str, Any] = {
    "type": "object",
    "required": ["variant", "actuators", "feasible", "reasons", "metrics"],
    "properties": {"variant": _INDEX, "rank": _INDEX, "feasible": {"type": "boolean"},
                   "fine_tuned": {"type": "boolean"},
                   "actuators": {"type": "object", "additionalProperties": {"type": "string"}},
                   "reasons": {"type": "array", "items": {"type": "object", "required": ["message"]}},
                   "metrics": METRICS, "zero_shot_metrics": METRICS},
}
"""One entry of ``result.json`` ``refinement`` (and ``refine.json``)."""

def _table(numbers: tuple[str, ...], strings: tuple[str, ...] = (), integers: tuple[str, ...] = ()) -> dict[str, Any]:
    props = {k: _NUM for k in numbers} | {k: {"type": "string"} for k in strings} | {
        k: {"type": "integer"} for k in integers}
    return {"type": "object", "required": [*numbers, *strings, *integers], "properties": props}


RESOLVED_SPEC: dict[str, Any] = {
    "type": "object", "required": ["task", "catalog", "search", "body", "training"],
    "properties": {
        "task": _table(("v_min", "v_max", "p_max", "payload_mass"), ("objective",)),
        "catalog": _table(("margin",), ("name",)),
        "search": _table((), ("sampler",), ("K", "group_size", "seed")),
        "body": _table(("length", "width", "height", "mass", "nominal_mass")),
        "training": _table(("eval_seconds", "settle_seconds", "physics_dt", "control_dt", "episode_seconds"),
                           ("preset", "action_mode"), ("total_timesteps", "n_envs")),
        "controller": _table((), ("name",)),
    },
}
"""The resolved spec a ``result.json`` carries: every key the readers use, with its type (the ranges are checked by
re-validating it as a spec, :func:`glamdring_core.spec.loader.spec_from_resolved`)."""

RESULT: dict[str, Any] = {
    "type": "object",
    "required": ["status", "spec", "refinement", "variants"],
    "properties": {
        "status": {"enum": ["feasible", "infeasible"]},
        "spec": RESOLVED_SPEC,
        "bounds": {"oneOf": [{"type": "null"}, BOUNDS]},
        "design": {"oneOf": [{"type": "null"}, RESULT_DESIGN]},
        "refinement": {"type": "array", "items": REFINE_ENTRY, "maxItems": 1024},
        "variants": {"type": "array", "items": VARIANT_ROW, "maxItems": 1024},
        "training": {"type": ["array", "null"]},
        "reasons": {"type": ["array", "null"], "items": {"type": "string"}},
        "wall_seconds": _NUM_OR_NULL,
    },
}
"""``result.json``: the parts every reader needs (the typed :class:`~glamdring_core.bundle.record.RunResult`
checks the rest)."""


def check(data: Any, schema: dict[str, Any], path: str | Path) -> None:
    """Raise :class:`BundleError` naming ``path`` and the first mismatch when ``data`` does not match ``schema``."""

    validator = jsonschema.Draft202012Validator(schema)
    try:
        error = jsonschema.exceptions.best_match(validator.iter_errors(data))
    except RecursionError:
        raise BundleError(f"{path}: nested too deeply") from None
    if error is None:
        return
    where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in error.absolute_path) or "<root>"
    message = error.message if len(error.message) <= 160 else error.message[:159] + "…"
    raise BundleError(f"{path}: {where.lstrip('.')}: {message}")
