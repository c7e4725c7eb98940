"""``result.json`` as typed objects: :class:`RunResult` and its :class:`DesignRecord`, :class:`DesignMetrics` and
:class:`GaitRecord`.

Synthesis builds a :class:`RunResult`; ``to_dict()`` is exactly the ``result.json`` document (keys and order), and
:meth:`RunResult.from_dict` / :meth:`RunResult.load` read one back with every top-level key shape-checked, so
``bundle``, ``report``, ``experiments`` and ``api`` all read the same typed object (a malformed file is a
:class:`~glamdring_core.base.errors.BundleError` naming it, never a ``KeyError``). The resolved ``spec``, the per-variant
rows, the refinement log and the training summaries stay plain JSON data (their layout is documented in
docs/synthesis.md § result bundle).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import attrs

from glamdring_core.base.atomic_io import read_json, refuse_symlinks
from glamdring_core.base.errors import BundleError, SpecError
from glamdring_core.base.schemas import RESULT, check
from glamdring_core.spec.loader import spec_from_resolved

RESULT_FILE = "result.json"


def _need(data: Any, key: str, kind: type | tuple[type, ...], source: str) -> Any:
    if not isinstance(data, dict) or key not in data:
        raise BundleError(f"{source}: missing key {key!r}")
    value = data[key]
    if not isinstance(value, kind):
        names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise BundleError(f"{source}: {key!r} must be {names}, got {type(value).__name__}")
    return value


def _number(data: Any, key: str, source: str, optional: bool = False) -> float | None:
    value = data.get(key) if isinstance(data, dict) else None
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BundleError(f"{source}: {key!r} must be a number, got {value!r}"[:300])
    return float(value)


def _check_design_in_bounds(design: Any, bounds: Any, source: str) -> None:
    """A feasible design's link lengths lie in the link box the result records (1 µm slack)."""
    if not design or not bounds:
        return
    for key in ("upper", "lower"):
        lo, hi = bounds[key]
        value = design["link_lengths"][key]
        if not lo - 1e-6 <= value <= hi + 1e-6:
            raise BundleError(f"{source}: design.link_lengths.{key} = {value} m lies outside the recorded bounds "
                              f"[{lo}, {hi}] m")


@attrs.frozen
class DesignRecord:
    """The selected design: link lengths (m), motor per joint type, their cost (USD), PD gains, stance, controller
    parameters (time-averaged)."""

    variant: int
    link_lengths: dict[str, float]
    """``upper``, ``lower`` in m."""
    actuators: dict[str, str]
    """Joint type → catalogue motor name, in the robot layout's joint-type order."""
    actuator_cost_usd: float
    pd: dict[str, Any]
    """``kp`` (N·m/rad) and ``kd`` (N·m·s/rad) per joint type."""
    stance: dict[str, float]
    """Joint type → stance angle (rad), in the layout's leg order, then ``height`` (m)."""
    cpg: dict[str, Any]
    policy_source: str | None = None
    """Whose policy drives it: ``group``, ``refined`` or ``init`` (:class:`glamdring_core.pipeline.context.Refined`)."""

    @classmethod
    def from_dict(cls, d: Any, source: str) -> DesignRecord:
        src = f"{source} design"
        links = _need(d, "link_lengths", dict, src)
        acts = _need(d, "actuators", dict, src)
        record = cls(variant=int(_need(d, "variant", int, src)),
                     link_lengths={"upper": _number(links, "upper", src) or 0.0,
                                   "lower": _number(links, "lower", src) or 0.0},
                     actuators={str(k): str(v) for k, v in acts.items()},
                     actuator_cost_usd=_number(d, "actuator_cost_usd", src) or 0.0,
                     pd=dict(_need(d, "pd", dict, src)), stance=dict(_need(d, "stance", dict, src)),
                     cpg=dict(_need(d, "cpg", dict, src)),
                     policy_source=d.get("policy_source") if isinstance(d.get("policy_source"), str) else None)
        for key in ("upper", "lower"):
            if not record.link_lengths[key] > 0:
                raise BundleError(f"{src}: link_lengths.{key} = {record.link_lengths[key]} must be > 0 m")
        return record

    def to_dict(self) -> dict[str, Any]:
        return {"variant": self.variant, "link_lengths": dict(self.link_lengths), "actuators": dict(self.actuators),
                "actuator_cost_usd": self.actuator_cost_usd, "pd": self.pd, "stance": self.stance, "cpg": self.cpg,
                "policy_source": self.policy_source}


@attrs.frozen
class DesignMetrics:
    """The selected design's evaluation after refinement (SI units; CoT dimensionless)."""

    velocity: float
    cot: float | None
    max_actuator_power: float
    payload_margin: float | None
    total_mass: float
    total_power: float
    upright: bool
    power_by_joint_type: dict[str, float]
    cot_mechanical: float | None = None
    """Mechanical CoT (positive joint power Σ max(τ·q̇, 0) / (m g v̄)), comparable with the paper's; ``cot`` is
    electrical (with copper loss), the one feasibility and the objectives use."""
    mechanical_power: float | None = None
    """Time-averaged positive mechanical joint power (W, all joints)."""
    payload_margin_sim: float | None = None
    """Extra payload (kg) up to which the design, simulated, still meets its spec (:mod:`glamdring_core.verify.payload_sim`);
    ``payload_margin`` is the quasi-static estimate. None in results written before it was measured."""

    @classmethod
    def from_dict(cls, d: Any, source: str) -> DesignMetrics:
        src = f"{source} metrics"
        if not isinstance(d, dict):
            raise BundleError(f"{src}: must be an object")
        return cls(velocity=_number(d, "velocity", src) or 0.0, cot=_number(d, "cot", src, optional=True),
                   max_actuator_power=_number(d, "max_actuator_power", src) or 0.0,
                   payload_margin=_number(d, "payload_margin", src, optional=True),
                   total_mass=_number(d, "total_mass", src) or 0.0, total_power=_number(d, "total_power", src) or 0.0,
                   upright=bool(_need(d, "upright", bool, src)),
                   power_by_joint_type=dict(d.get("power_by_joint_type") or {}),
                   cot_mechanical=_number(d, "cot_mechanical", src, optional=True),
                   mechanical_power=_number(d, "mechanical_power", src, optional=True),
                   payload_margin_sim=_number(d, "payload_margin_sim", src, optional=True))

    def to_dict(self) -> dict[str, Any]:
        return {"velocity": self.velocity, "cot": self.cot, "cot_mechanical": self.cot_mechanical,
                "mechanical_power": self.mechanical_power, "max_actuator_power": self.max_actuator_power,
                "payload_margin": self.payload_margin, "total_mass": self.total_mass, "total_power": self.total_power,
                "upright": self.upright, "power_by_joint_type": dict(self.power_by_joint_type),
                **({} if self.payload_margin_sim is None else {"payload_margin_sim": self.payload_margin_sim})}


@attrs.frozen
class GaitRecord:
    """The design's gait: its phase row φ_0j (rad), the nearest canonical gait, the distance and relative phases."""

    phases: list[float]
    nearest: str
    distance: float
    relative_phases: list[float]

    @classmethod
    def from_dict(cls, d: Any, source: str) -> GaitRecord:
        src = f"{source} gait"
        return cls(phases=[float(x) for x in _need(d, "phases", list, src)], nearest=str(_need(d, "nearest", str, src)),
                   distance=_number(d, "distance", src) or 0.0,
                   relative_phases=[float(x) for x in _need(d, "relative_phases", list, src)])

    def to_dict(self) -> dict[str, Any]:
        return {"phases": list(self.phases), "nearest": self.nearest, "distance": self.distance,
                "relative_phases": list(self.relative_phases)}


@attrs.frozen
class RunResult:
    """One synthesis' ``result.json``. ``design``, ``metrics`` and ``gait`` are None when infeasible."""

    status: str
    """``feasible`` or ``infeasible``."""
    spec: dict[str, Any]
    """The resolved spec (:meth:`glamdring_core.spec.loader.Spec.to_dict`)."""
    objective: str
    backend: str
    bounds: dict[str, Any] | None
    """The admissible link box ``{"upper": [lo, hi], "lower": [lo, hi]}`` (m); None when it is empty."""
    summary: str
    design: DesignRecord | None
    metrics: DesignMetrics | None
    gait: GaitRecord | None
    refinement: list[dict[str, Any]]
    variants: list[dict[str, Any]]
    """One row per sampled variant: index, group, link lengths, PD, stance, metrics, envelope points, gait,
    feasibility, reasons, motors, rank."""
    training: list[dict[str, Any]]
    """Per group: the learning diagnostics over the last 20 % of training and the selected checkpoint."""
    reasons: list[str]
    wall_seconds: float
    provenance: dict[str, Any] | None = None
    """Versions (glamdring, mujoco, torch, stable_baselines3, numpy, …), command line, git revision, Python,
    platform, CPU count and wall time (:func:`glamdring_core.base.provenance.provenance`)."""
    init: dict[str, Any] | None = None
    """How the group policies started: ``mode`` (``prior`` | ``scratch``), ``source`` (the prior's directory),
    ``steps`` (its pretraining steps) and ``note`` (why)."""
    screen: dict[str, Any] | None = None
    """The design search's screen (None without one): ``n`` bodies, how many meet the spec with some motor set,
    ``wall_seconds``, how many were ``rebuilt`` as built, and the first-pass ``estimate_error``."""
    finalists: list[dict[str, Any]] | None = None
    """The design search's finalists, as built after Refine: variant, link lengths, motors, policy source, verdict,
    metrics, motor cost and objective score (None without a screen)."""
    choice: str | None = None
    """One sentence: why the design won (design search), None otherwise."""
    robustness: dict[str, Any] | None = None
    """The chosen design's randomised evaluation (:func:`glamdring_core.verify.robustness.randomized_evaluation`:
    ``success_rate``, ``velocity_p10``, ``power_p90``, ``ranges``, …), None without one."""
    payload_margin_search: dict[str, Any] | None = None
    """How ``metrics.payload_margin_sim`` was found (:class:`glamdring_core.verify.payload_sim.SimulatedMargin`)."""
    robustness_gate: dict[str, Any] | None = None
    """Robust feasibility (``[task] robustness``): ``required`` fraction, ``episodes`` and every refined design
    ``checked`` (variant, success_rate, passed); None when the spec does not ask for it."""
    pipeline: dict[str, Any] | None = None
    """The paper's pipeline (``[search] pipeline = "paper"``): ``mode`` and every remaining ``departures`` entry
    (``what``, ``paper``, ``ours``, ``docs``); None for glamdring's own pipeline."""
    engines: dict[str, Any] | None = None
    """One verdict across engines (``[task] engines``, :class:`glamdring_core.verify.engines.EngineGate`): the
    ``required`` engines, the chosen design's ``velocity``, ``cot`` and ``feasible`` in each (keyed by engine),
    ``agree`` and every design ``checked``; None when only the run's engine is required."""
    thermal: list[dict[str, Any]] | None = None
    """Per actuator of the chosen design: RMS torque against the rated one and the two-node winding temperature
    (:func:`glamdring_core.actuators.thermal.thermal_margins`, continuous duty), None without one."""

    @property
    def feasible(self) -> bool:
        return self.status == "feasible"

    def to_dict(self) -> dict[str, Any]:
        """The ``result.json`` document."""
        return {
            "status": self.status, "spec": self.spec, "objective": self.objective, "backend": self.backend,
            "bounds": self.bounds, "summary": self.summary,
            "design": None if self.design is None else self.design.to_dict(),
            "metrics": None if self.metrics is None else self.metrics.to_dict(),
            "gait": None if self.gait is None else self.gait.to_dict(),
            "refinement": self.refinement, "variants": self.variants, "training": self.training,
            "wall_seconds": self.wall_seconds, "reasons": self.reasons, "provenance": self.provenance,
            "init": self.init, "screen": self.screen, "finalists": self.finalists, "choice": self.choice,
            **({} if self.robustness is None else {"robustness": self.robustness}),
            **({} if self.payload_margin_search is None else {"payload_margin_search": self.payload_margin_search}),
            **({} if self.thermal is None else {"thermal": self.thermal}),
            **({} if self.robustness_gate is None else {"robustness_gate": self.robustness_gate}),
            **({} if self.engines is None else {"engines": self.engines}),
            **({} if self.pipeline is None else {"pipeline": self.pipeline}),
        }

    @classmethod
    def from_dict(cls, data: Any, source: str = RESULT_FILE) -> RunResult:
        """Shape-check a parsed ``result.json`` (:class:`BundleError` naming ``source`` and the key)."""
        if not isinstance(data, dict):
            raise BundleError(f"{source}: must be a JSON object, got {type(data).__name__}")

        check(data, RESULT, source)
        try:
            spec_from_resolved(data["spec"], source)
        except SpecError as exc:
            raise BundleError(f"{source}: the spec it holds is invalid: {exc.field.removeprefix('training.overrides.')}"
                              f" = {exc.value!r}: {exc.problem}; allowed: {exc.allowed}"[:400]) from None
        status = _need(data, "status", str, source)
        if status not in ("feasible", "infeasible"):
            raise BundleError(f"{source}: status {status!r} must be 'feasible' or 'infeasible'"[:300])
        spec = _need(data, "spec", dict, source)
        for table in ("task", "catalog", "search", "body", "training"):
            _need(spec, table, dict, f"{source} spec")
        feasible = status == "feasible"
        design = data.get("design")
        if feasible and design is None:
            raise BundleError(f"{source}: a feasible result without a design")
        bounds = data.get("bounds")
        if bounds is not None and not isinstance(bounds, dict):
            raise BundleError(f"{source}: 'bounds' must be an object or null")
        if feasible and bounds is None:
            raise BundleError(f"{source}: a feasible result without the link bounds its design was drawn from")
        _check_design_in_bounds(design if feasible else None, bounds, source)
        return cls(
            status=status, spec=spec, objective=str(data.get("objective", spec["task"].get("objective", ""))),
            backend=str(data.get("backend", "mujoco")), bounds=bounds, summary=str(data.get("summary", "")),
            design=DesignRecord.from_dict(design, source) if feasible else None,
            metrics=DesignMetrics.from_dict(data.get("metrics"), source) if feasible else None,
            gait=GaitRecord.from_dict(data.get("gait"), source) if feasible else None,
            refinement=list(_need(data, "refinement", list, source)),
            variants=list(_need(data, "variants", list, source)),
            training=list(data.get("training") or []),
            reasons=[str(r) for r in data.get("reasons") or []],
            wall_seconds=_number(data, "wall_seconds", source, optional=True) or 0.0,
            provenance=data.get("provenance") if isinstance(data.get("provenance"), dict) else None,
            init=data.get("init") if isinstance(data.get("init"), dict) else None,
            screen=data.get("screen") if isinstance(data.get("screen"), dict) else None,
            finalists=data.get("finalists") if isinstance(data.get("finalists"), list) else None,
            choice=data.get("choice") if isinstance(data.get("choice"), str) else None,
            robustness=data.get("robustness") if isinstance(data.get("robustness"), dict) else None,
            payload_margin_search=(data.get("payload_margin_search")
                                   if isinstance(data.get("payload_margin_search"), dict) else None),
            thermal=data.get("thermal") if isinstance(data.get("thermal"), list) else None,
            robustness_gate=data.get("robustness_gate") if isinstance(data.get("robustness_gate"), dict) else None,
            engines=data.get("engines") if isinstance(data.get("engines"), dict) else None,
            pipeline=data.get("pipeline") if isinstance(data.get("pipeline"), dict) else None,
        )

    @classmethod
    def load(cls, directory: str | Path) -> RunResult:
        """``DIR/result.json`` of a run directory (clear errors for a missing directory or a corrupt file)."""

        d = Path(directory)
        if not d.is_dir():
            raise BundleError(f"{d}: not a run directory")
        refuse_symlinks(d)
        return cls.from_dict(read_json(d / RESULT_FILE), str(d / RESULT_FILE))
