"""A saved bundle evaluated again with the trainer's tools: its policy loaded (the shipped ONNX actor or the
safetensors weights in torch), re-evaluated in any engine (``glamdring evaluate``) and traced for ``gait.png``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from glamdring_core.base.errors import ArgumentError, BundleError
from glamdring_core.base.limits import check_api
from glamdring_core.bundle.load import design_robot, evaluation_options, load_result
from glamdring_core.bundle.onnx_actor import OnnxActor
from glamdring_core.bundle.policy_meta import read_policy_meta
from glamdring_core.env.reward import Band
from glamdring_core.evaluation.rollouts import evaluate_variants, evaluate_with_trace
from glamdring_core.judge.feasibility import payload_margin
from glamdring_core.training.policy_files import load_policy


def load_bundle_policy(d: Path, policy_format: str = "onnx") -> tuple[Any, dict[str, Any]]:
    """(actor with ``predict``, ``policy.json``) of a bundle: ``policy.onnx`` through onnxruntime, or the safetensors
    weights in torch."""

    if policy_format == "torch" or not (d / "policy.onnx").exists():

        return load_policy(d)
    if policy_format != "onnx":
        raise BundleError(f"--policy {policy_format}: allowed onnx or torch")

    meta = read_policy_meta(d)
    return OnnxActor(d / "policy.onnx", meta["obs_dim"], meta["action_dim"]), meta



def gait_trace(directory: str | Path, seconds: float = 3.0) -> tuple[Any, dict[str, Any]]:
    """(metrics, trace) of a short traced evaluation of the saved design, for ``gait.png``."""

    d = Path(directory)
    result = load_result(d)
    robot = design_robot(result, None, str(d / "result.json"))
    policy, meta = load_policy(d)
    t = result.spec["task"]
    options = evaluation_options(d, result, meta, "mujoco", seconds)
    metrics, trace = evaluate_with_trace([robot], policy, Band(t["v_min"], t["v_max"], t["p_max"]), **options)
    return metrics[0], trace



def evaluate_bundle(directory: str | Path, backend: str = "mujoco", payload: float | None = None,
                    seconds: float | None = None, policy_format: str = "onnx") -> dict[str, Any]:
    """Re-evaluate a saved design in any backend; returns the same ``metrics`` keys as ``result.json``.

    :param policy_format: ``onnx`` (default) evaluates the shipped ``policy.onnx`` — the very actor
        :class:`glamdring_core.bundle.deploy.Controller` runs, so its rollout reproduces this evaluation —, ``torch``
        the safetensors weights in torch, as synthesis evaluated them (float32 differences of ~1e-7 between the
        two make long rollouts drift apart by a few per cent; docs/deploy.md).
    """

    if payload is not None:
        payload = check_api("evaluate", "payload", payload)
    if seconds is not None:
        seconds = check_api("evaluate", "seconds", seconds)
    if policy_format not in ("onnx", "torch"):
        raise ArgumentError("policy_format", policy_format, "onnx or torch")
    d = Path(directory)
    result = load_result(d)
    robot = design_robot(result, payload, str(d / "result.json"))
    policy, meta = load_bundle_policy(d, policy_format)
    spec = result.spec
    t = spec["task"]
    m = evaluate_variants([robot], policy, Band(t["v_min"], t["v_max"], t["p_max"]),
                          **evaluation_options(d, result, meta, backend, seconds))[0]
    return {
        "backend": backend,
        "policy": "torch" if not hasattr(policy, "session") else "onnx",
        "payload_mass": robot.payload_mass,
        "metrics": {"velocity": m.velocity, "cot": m.cot, "cot_mechanical": m.cot_mechanical,
                    "mechanical_power": m.mechanical_power, "max_actuator_power": m.max_actuator_power,
                    "payload_margin": payload_margin(m, robot.actuators, spec["catalog"]["margin"]),
                    "total_mass": m.total_mass, "upright": m.upright, "first_fall_time": m.first_fall_time,
                    "total_power": m.total_power, "power_by_joint_type": m.power_by_joint_type()},
        "gait": {"phases": m.phases},
    }
