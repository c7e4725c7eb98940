"""Loading a saved result bundle without executing code from it.

Bundles are shared between people, so nothing here unpickles: the design comes from ``result.json``, the policy
from ``policy.safetensors`` + ``policy.json`` (see :func:`glamdring_core.training.policy_files.load_policy`). ``policy.zip`` (SB3's
own format, which contains pickles) is written for SB3 users but never loaded by glamdring.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.base.atomic_io import refuse_nul
from glamdring_core.base.errors import BundleError, GlamdringError
from glamdring_core.bundle import artefacts
from glamdring_core.bundle.manifest import verify_bundle
from glamdring_core.bundle.record import RunResult
from glamdring_core.env.observation import DEFAULT_CONTROLLER
from glamdring_core.robot.design import Body, Morphology, PDGains
from glamdring_core.robot.family import family_for
from glamdring_core.spec.loader import spec_from_resolved
from glamdring_core.spec.model import ControllerSpec, RobotSpec
from glamdring_core.spec.presets import PRESETS

#: The robot files (also content-checked by the readers that load a model: ``render``, :meth:`Controller.rollout`).
ROBOT_ARTEFACTS = ("robot.xml", "robot.urdf")
#: The artefacts every bundle reader verifies against ``manifest.json`` before it reads ``result.json``: the whole
#: published design (a bundle whose robot file was changed is refused by ``evaluate`` too, though it rebuilds the
#: robot from ``result.json``: the bundle is no longer the one the run wrote).
READ_ARTEFACTS = ("result.json", "design_robot.json", "policy.json", "policy.safetensors", "policy.onnx",
                  "front.json", *ROBOT_ARTEFACTS)


def verify(directory: str | Path, extra: tuple[str, ...] = ()) -> dict[str, Any] | None:
    """Verify a bundle's :data:`READ_ARTEFACTS` (and ``extra``) against its manifest
    (:func:`glamdring_core.bundle.manifest.verify_bundle`); returns the manifest, None for a bundle without one."""

    refuse_nul(directory, "run directory")
    d = Path(directory)
    if not d.is_dir():
        raise BundleError(f"{d}: no such run directory")
    manifest = verify_bundle(d, READ_ARTEFACTS + extra)
    # content checks too: a bundle without a manifest, or one re-signed after an edit, still cannot crash a reader
    joints = joint_layout(manifest)
    if (d / "robot.xml").exists():
        artefacts.check_mjcf(d / "robot.xml", joints)
    if (d / "robot.urdf").exists():
        artefacts.check_urdf(d / "robot.urdf", joints)
    return manifest


def joint_layout(manifest: dict[str, Any] | None) -> list[str] | None:
    """The joint names a bundle's manifest records (None: glamdring's own 12)."""
    joints = (manifest or {}).get("layout", {}).get("joints")
    return list(joints) if joints else None


def load_result(directory: str | Path) -> RunResult:
    """``result.json`` of a run directory as a shape-checked :class:`RunResult` (clear errors for a missing
    directory or a corrupt or malformed file), after the bundle's artefacts are verified against its manifest
    (:func:`verify`)."""
    verify(directory)
    return RunResult.load(directory)


def result_layout(result: RunResult, source: str = "result.json") -> Any:
    """The joint layout of a run's robot (its family's, rebuilt from ``result.json``'s ``robot`` table)."""
    return _design_family(result.spec, source).layout


def _design_family(spec: Mapping[str, Any], source: str) -> Any:
    """The robot family of a run's ``spec`` (``result.json``): its ``robot`` table (a run without one: the built-in
    quadruped), configured as the run was."""

    table = dict(spec.get("robot") or {})
    try:
        return family_for(RobotSpec(**table), str(spec.get("source") or source))
    except (TypeError, GlamdringError) as exc:
        raise BundleError(f"{source}: the run's robot ({table}) cannot be rebuilt: {exc}") from None


def design_robot(result: RunResult, payload: float | None = None, source: str = "result.json"):
    """The selected design's :class:`RobotDescription` rebuilt from ``result.json`` (catalogue motors by name)."""

    design = result.design
    if not result.feasible or design is None:
        raise BundleError(f"{source}: the run is infeasible; there is no design to evaluate")
    try:
        spec = result.spec
        catalog = load_catalog(spec["catalog"]["name"])
        family = _design_family(spec, source)
        acts = {j: catalog.get(design.actuators[j]) for j in family.joint_types}
        b = spec["body"]
        st = design.stance
        return family.build(Morphology(design.link_lengths["upper"], design.link_lengths["lower"]),
                            Body(b["length"], b["width"], b["height"], b["mass"]), acts,
                            spec["task"]["payload_mass"] if payload is None else payload,
                            PDGains(kp=dict(design.pd["kp"]), kd=dict(design.pd["kd"])),
                            (*family.layout.leg_values(st), st["height"]))
    except (KeyError, TypeError) as exc:
        raise BundleError(f"{source}: malformed design ({exc!r})") from None


def observation_bounds(result: RunResult, meta: dict[str, Any], source: str | Path) -> tuple:
    """The link box a bundle's policy normalises its link-length observation over (m): ``policy.json``'s
    ``observation_bounds`` (the prior's box when the run started from a prior), else the run's admissible box."""
    obs = meta.get("observation_bounds")
    if obs is not None:
        try:
            (a, b), (c, d) = obs
            box = ((float(a), float(b)), (float(c), float(d)))
        except (TypeError, ValueError) as exc:
            raise BundleError(f"{source}: policy.json observation_bounds malformed ({exc})") from None
        if not all(0 < lo < hi <= 5.0 for lo, hi in box):
            raise BundleError(f"{source}: policy.json observation_bounds {obs} must be [lo, hi] with 0 < lo < hi ≤ 5 m")
        return box
    if result.bounds is None:
        raise BundleError(f"{source}: no link bounds recorded")
    return (tuple(result.bounds["upper"]), tuple(result.bounds["lower"]))


def bundle_controller(result: RunResult, meta: dict[str, Any]) -> str:
    """The controller family a bundle's policy drives: the spec's ``[controller] name``, else ``policy.json``'s
    ``controller`` (bundles written before specs recorded it), else
    :data:`glamdring_core.env.observation.DEFAULT_CONTROLLER`. ``glamdring evaluate``, the deploy controller and the
    gymnasium env all read it here."""

    return str((result.spec.get("controller") or {}).get("name") or meta.get("controller") or DEFAULT_CONTROLLER)


def evaluation_options(d: Path, result: RunResult, meta: dict[str, Any], backend: str = "mujoco",
                       seconds: float | None = None) -> dict[str, Any]:
    """The evaluation settings a bundle was evaluated with (spec training fields, policy action mode, controller):
    the keyword options of :func:`glamdring_core.evaluation.rollouts.evaluate_variants`, which ``glamdring evaluate`` and
    :meth:`glamdring_core.bundle.deploy.Controller.from_bundle` both take from here."""

    tr = result.spec["training"]
    return {"eval_seconds": float(seconds or tr.get("eval_seconds", PRESETS["quick"].eval_seconds)),
            "settle_seconds": float(tr.get("settle_seconds", 1.0)), "backend": backend,
            "bounds": observation_bounds(result, meta, d), "seed": 0,
            "physics_dt": float(tr.get("physics_dt", 0.005)), "control_dt": float(tr.get("control_dt", 0.01)),
            "action_mode": str(meta.get("action_mode", "increment")), "controller": bundle_controller(result, meta),
            "init_phases": bundle_initial_phases(result), **_judged_on(result)}


def _judged_on(result: RunResult) -> dict[str, Any]:
    """The ``terrain`` and ``excursion_seconds`` options of the bundle's spec (validated when ``result.json`` was
    loaded; a spec written before these fields gets their defaults: flat ground, every sample)."""

    spec = spec_from_resolved(result.spec, "result.json")
    return {"terrain": spec.task.ground, "excursion_seconds": spec.catalog.excursion_seconds}


def bundle_initial_phases(result: RunResult) -> tuple[float, ...] | None:
    """The start pattern of the bundle's controller (its spec's ``[controller] init_gait`` and search seed), or
    None for the controller's own (trot, and every bundle whose spec does not say)."""

    gait = str((result.spec.get("controller") or {}).get("init_gait", "trot"))
    return ControllerSpec(init_gait=gait).initial_phases(int(result.spec["search"]["seed"]))


