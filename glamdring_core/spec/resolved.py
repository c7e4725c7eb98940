"""A validated spec written back as TOML (``spec.resolved.toml``, ``glamdring spec --resolved``): the TOML-shaped dict of its
explicitly set fields and its text, written by tomli-w.
"""

from __future__ import annotations

from typing import Any

import attrs
import tomli_w

from glamdring_core.spec.model import Spec


def spec_to_toml_dict(spec: Spec) -> dict[str, Any]:
    """The spec as a TOML-shaped dict (only explicitly set optional fields), the inverse of :func:`spec_from_dict`."""
    task = {k: v for k, v in attrs.asdict(spec.task).items() if v is not None and k != "nominal_mass"}
    search = {("K" if k == "k" else k): v for k, v in attrs.asdict(spec.search).items() if v is not None}
    training: dict[str, Any] = {"preset": spec.training.preset, "init": spec.training.init}
    if spec.training.randomize is not None:
        training["randomize"] = spec.training.randomize
    if spec.training.overrides:
        training["overrides"] = {k: list(v) if isinstance(v, tuple) else v for k, v in spec.training.overrides.items()}
    return {
        "task": task,
        "catalog": attrs.asdict(spec.catalog),
        "search": search,
        "body": attrs.asdict(spec.body),
        "controller": attrs.asdict(spec.controller),
        "robot": spec.robot.to_table(),
        "training": training,
    }



def _without_none(value: Any) -> Any:
    """``value`` with every ``None`` left out of its tables (TOML has no null: an unset field is an absent key)."""
    if isinstance(value, dict):
        return {k: _without_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_without_none(v) for v in value]
    return value



def dump_toml(data: dict[str, Any]) -> str:
    """TOML text of a spec-shaped dict (``spec.resolved.toml``, ``glamdring spec --resolved``), written by tomli-w;
    ``None`` values are left out."""
    return tomli_w.dumps(_without_none(data))
