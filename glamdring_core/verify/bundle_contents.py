"""A bundle's contents checked whole before its manifest is written anew (``glamdring manifest DIR --update``):
JSON schemas, the policy weights loaded into their network, the robot files and the ONNX actor's shapes.
"""

from __future__ import annotations

from pathlib import Path

from glamdring_core.base.atomic_io import read_json, write_json
from glamdring_core.base.errors import BundleError
from glamdring_core.base.schemas import PRIOR
from glamdring_core.bundle import artefacts as artefact_checks
from glamdring_core.bundle.manifest import FORMAT, MANIFEST_FILE, VERSION, artefacts, entry, layout_of, read_manifest
from glamdring_core.bundle.policy_meta import read_policy_meta
from glamdring_core.bundle.record import RunResult
from glamdring_core.training.policy_files import load_policy


def check_contents(root: str | Path) -> None:
    """The content checks every reader runs, on all of a bundle's artefacts at once (before :func:`resign`): JSON
    schemas of ``result.json``/``policy.json``/``prior.json``, finite policy weights, robot files
    (:func:`glamdring_core.bundle.artefacts.check_mjcf`, :func:`~glamdring_core.bundle.artefacts.check_urdf`) and the ONNX actor's
    shapes."""

    root = Path(root)
    if not root.is_dir():
        raise BundleError(f"{root}: no such directory")
    if (root / "result.json").is_file():

        RunResult.load(root)
    if (root / "prior.json").is_file():

        read_json(root / "prior.json", PRIOR)
    meta = None
    if (root / "policy.json").is_file():
        meta = read_policy_meta(root)
        if (root / "policy.safetensors").is_file():
            load_policy(root)
    if (root / "robot.xml").is_file():
        artefact_checks.check_mjcf(root / "robot.xml")
    if (root / "robot.urdf").is_file():
        artefact_checks.check_urdf(root / "robot.urdf")
    if (root / "policy.onnx").is_file():
        if meta is None:
            raise BundleError(f"{root / 'policy.onnx'}: no policy.json beside it to record its input and output sizes")
        artefact_checks.check_onnx(root / "policy.onnx", meta["obs_dim"], meta["action_dim"])



def resign(root: str | Path) -> list[str]:
    """Write ``root/manifest.json`` anew after :func:`check_contents` passes (``glamdring manifest DIR --update``),
    keeping the recorded prior; returns the paths listed."""

    root = Path(root)
    check_contents(root)
    try:
        old = read_manifest(root)
    except BundleError:
        old = None
    paths = artefacts(root)
    doc = {"format": FORMAT, "version": VERSION, "files": [entry(root, rel) for rel in paths],
           "layout": layout_of(root), "prior": (old or {}).get("prior")}
    write_json(root / MANIFEST_FILE, doc)
    return paths
