"""Which method a run follows: ``[search] pipeline`` (``glamdring run --pipeline``).

``"glamdring"`` (the default): the design search and the CPU recipe, every setting as the spec and its preset say.
``"paper"``: Algorithm 1 as the paper writes it — K Latin-hypercube bodies in groups of 4, TunePD, the Hopf CPG from
trot, bounded increments that accumulate, training from scratch, post-hoc envelope feasibility, the cheapest covering
motor per joint type, Refine with the chosen motors in the paper's order — so the spec's settings that would change
it are fixed here (:data:`PAPER_SEARCH`, :data:`PAPER_TRAINING`): a spec that sets a search setting or the action
mode to anything else is refused (exit 2) rather than silently overridden. An explicit ``[training.overrides]`` of
the exploration schedule is kept — the action stays an increment that accumulates — and listed as a departure. The
pipeline also skips what the paper does not do (the thermal check, the second engine); what still differs from the
paper is listed by :func:`paper_departures` and recorded in ``result.json`` ``pipeline``.
"""

from __future__ import annotations

from typing import Any

import attrs

from glamdring_core.base.errors import SpecError
from glamdring_core.spec.presets import CPU_RECIPE, TrainingConfig

PIPELINES: tuple[str, ...] = ("glamdring", "paper")
"""The methods ``[search] pipeline`` names."""

PAPER_SEARCH: dict[str, Any] = {"screen": 0, "assignment": "cheapest", "reselect": False, "replicas": 1}
"""``[search]`` in the paper's pipeline: no screen (K sampled bodies trained on the strongest motor), the cheapest
covering motor per joint type, Refine in the training-time order, every variant a distinct body."""

_DEFAULTS = {f.name: f.default for f in attrs.fields(TrainingConfig)}
PAPER_TRAINING: dict[str, Any] = {k: _DEFAULTS[k] for k in CPU_RECIPE}
"""``[training.overrides]`` in the paper's pipeline: the CPU recipe's settings back at the paper-faithful
:class:`~glamdring_core.spec.presets.TrainingConfig` defaults (bounded increments, the paper's exploration, no
annealing)."""

PAPER_INIT = "scratch"
"""``[training] init`` in the paper's pipeline: the paper trains every group from scratch."""


def _refuse(file: str, field: str, value: Any, paper: Any) -> None:
    raise SpecError(file, field, value, f"{paper!r} (or unset) with search.pipeline = \"paper\"",
                    "conflicts with the paper's pipeline, which fixes it")


def apply_pipeline(file: str, tables: dict[str, dict[str, Any]]) -> None:
    """Fix the paper's settings in the parsed spec ``tables`` (in place) when ``search.pipeline`` is ``"paper"``;
    :class:`SpecError` when the spec sets one of them, or ``task.robustness``, to anything else."""
    search = tables.setdefault("search", {})
    if search.get("pipeline", "glamdring") != "paper":
        return
    for key, paper in PAPER_SEARCH.items():
        if key in search and search[key] != paper:
            _refuse(file, f"search.{key}", search[key], paper)
        search[key] = paper
    task = tables.get("task", {})
    if task.get("robustness"):
        _refuse(file, "task.robustness", task["robustness"], 0.0)
    training = tables.setdefault("training", {})
    if training.get("init", PAPER_INIT) != PAPER_INIT:
        _refuse(file, "training.init", training["init"], PAPER_INIT)
    training["init"] = PAPER_INIT
    overrides = training.setdefault("overrides", {})
    if overrides.get("action_mode", "increment") != "increment":
        _refuse(file, "training.overrides.action_mode", overrides["action_mode"], "increment")
    for key, paper in PAPER_TRAINING.items():
        overrides.setdefault(key, paper)  # an explicit exploration schedule stays: a listed departure


def choose_pipeline(data: dict[str, Any], pipeline: str) -> None:
    """``--pipeline`` on a spec's TOML-shaped ``data`` (in place): the command line beats the spec, so for the
    paper's pipeline the settings it fixes are dropped from the spec (the spec's CPU recipe overrides too) and fixed
    again by :func:`apply_pipeline` when ``data`` is validated."""
    data.setdefault("search", {})["pipeline"] = pipeline
    if pipeline != "paper":
        return
    for key in PAPER_SEARCH:
        data["search"].pop(key, None)
    data.get("task", {}).pop("robustness", None)
    training = data.setdefault("training", {})
    training.pop("init", None)
    training["overrides"] = {k: v for k, v in training.get("overrides", {}).items() if k not in PAPER_TRAINING}


def paper_departures(spec: Any, backend: str) -> list[dict[str, str]]:
    """What a run of the paper's pipeline still does differently from the paper (``result.json`` ``pipeline``
    ``departures``): ``what`` differs, ``paper``, ``ours`` and the ``docs`` page that explains it."""
    cfg = spec.training_config
    out = [
        {"what": "simulator", "paper": "Isaac Lab (PhysX, GPU)", "ours": backend, "docs": "docs/simulators.md"},
        {"what": "power", "paper": "actuator power (its definition is not given)",
         "ours": "electrical power per actuator, τ·ω/η + I²·R, braking not recovered", "docs": "docs/actuators.md"},
        {"what": "reward", "paper": "velocity tracking, power penalty and constraint terms",
         "ours": "the paper's terms plus alive, tilt, yaw-rate and lateral-velocity terms with chosen weights",
         "docs": "docs/env.md"},
        {"what": "CPG start frequency", "paper": "ω = 5 rad/s", "ours": "ω = 10 rad/s (a trot that already steps)",
         "docs": "docs/cpg.md"},
        {"what": "TunePD, stance and checkpoint selection", "paper": "not specified",
         "ours": "the rules chosen in docs/synthesis.md", "docs": "docs/synthesis.md"},
    ]
    if spec.training.preset != "paper":
        out.append({"what": "budget", "paper": "20,000,000 PPO steps per group (the paper preset)",
                    "ours": f"{cfg.total_timesteps:,} steps per group ({spec.training.preset} preset)",
                    "docs": "docs/experiments.md"})
    if spec.k != 32:
        out.append({"what": "K", "paper": "32 variants", "ours": f"{spec.k} variants", "docs": "docs/synthesis.md"})
    for key, paper in PAPER_TRAINING.items():
        if getattr(cfg, key) != paper:
            out.append({"what": f"training.overrides.{key}", "paper": repr(paper), "ours": repr(getattr(cfg, key)),
                        "docs": "docs/env.md"})
    return out
