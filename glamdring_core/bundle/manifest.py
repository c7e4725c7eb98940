"""The bundle manifest, ``manifest.json``: every artefact of a result bundle or a prior with its size and SHA-256.

A run (:func:`glamdring_core.pipeline.bundle_writer.write_bundle`) and ``glamdring pretrain`` write it last; every reader of a
bundle or a prior (``evaluate``, ``render``, ``report``, ``map --policy``, ``train``, ``--init``,
:meth:`glamdring_core.bundle.deploy.Controller.from_bundle`, the gym env's ``from_bundle``) calls :func:`verify_bundle` on
the files it is about to read, *before* reading them. A changed, missing or unlisted artefact is a
:class:`ManifestError` naming the file — never a parser's exception from deep inside onnxruntime or MuJoCo.

Format (``"format": "glamdring-manifest"``, ``"version": 1``)::

    {"format": "glamdring-manifest", "version": 1,
     "files": [{"path": "policy.onnx", "size": 4711, "sha256": "<64 hex>"}, …],   # paths relative to the bundle
     "layout": {"joints": ["FL_hip_roll", …], "obs_dim": 55, "action_dim": 8},    # what the readers check
     "prior": null | {"directory": "…", "files": [{"path", "size", "sha256"}, …]}}  # the prior the run started from

A bundle written before glamdring recorded manifests (no ``manifest.json``) is still read, with a one-line
:class:`ManifestWarning` (``glamdring manifest DIR --update`` records one); its files then get only the content
checks (schemas, robot-file and ONNX structure, :mod:`glamdring_core.bundle.artefacts`), which every read runs anyway. The
hash cannot stop a user who re-signs an edited bundle on purpose; the content checks make sure such a bundle still
cannot crash the reader.
"""

from __future__ import annotations

import hashlib
import stat
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from glamdring_core.base.atomic_io import read_json, regular_stat, write_json
from glamdring_core.base.errors import BundleError
from glamdring_core.bundle.artefacts import mjcf_joints

MANIFEST_FILE = "manifest.json"
FORMAT = "glamdring-manifest"
VERSION = 1
#: Artefacts at a bundle's root, listed when present (plots and report.md are regenerated outputs, not inputs).
ROOT_ARTEFACTS = ("result.json", "design_robot.json", "robot.xml", "robot.urdf", "policy.safetensors", "policy.json",
                  "policy.zip", "policy.onnx", "prior.json", "front.json")
#: Artefacts inside a run's group (``groups/gNN/``) and refine (``refine/<key>/``) folders.
SUB_ARTEFACTS = ("policy.safetensors", "policy.json", "candidate.json")
#: Largest artefact hashed (bytes): the largest file a bundle may hold (the policy weights' limit).
MAX_ARTEFACT_BYTES = 256 * 1024 * 1024

_ENTRY: dict[str, Any] = {
    "type": "object", "required": ["path", "size", "sha256"], "additionalProperties": False,
    "properties": {"path": {"type": "string", "minLength": 1, "maxLength": 200, "pattern": r"^[A-Za-z0-9_.\-/]+$"},
                   "size": {"type": "integer", "minimum": 0, "maximum": MAX_ARTEFACT_BYTES},
                   "sha256": {"type": "string", "pattern": "^[0-9a-f]{64}$"}},
}
SCHEMA: dict[str, Any] = {
    "type": "object", "required": ["format", "version", "files"],
    "properties": {
        "format": {"const": FORMAT},
        "version": {"const": VERSION},
        "files": {"type": "array", "items": _ENTRY, "maxItems": 10_000},
        "layout": {"type": "object", "properties": {
            "joints": {"type": "array", "items": {"type": "string", "maxLength": 64}, "maxItems": 64},
            "obs_dim": {"type": "integer", "minimum": 1, "maximum": 4096},
            "action_dim": {"type": "integer", "minimum": 1, "maximum": 256}}},
        "prior": {"oneOf": [{"type": "null"}, {"type": "object", "required": ["directory", "files"],
                                               "properties": {"directory": {"type": "string", "maxLength": 4096},
                                                              "files": {"type": "array", "items": _ENTRY,
                                                                        "maxItems": 100}}}]},
    },
}
"""``manifest.json``: entries relative to the bundle (no ``..``, no absolute paths, no duplicates)."""


class ManifestError(BundleError):
    """An artefact that differs from the bundle's ``manifest.json`` (changed, missing or not listed), or a bad
    manifest; the message names the file."""


class ManifestWarning(UserWarning):
    """A bundle without ``manifest.json`` (written before glamdring recorded one): read with content checks only."""


def sha256_file(path: Path) -> tuple[int, str]:
    """(size in bytes, hex SHA-256) of a regular file of at most :data:`MAX_ARTEFACT_BYTES` (:class:`BundleError`
    for a link, a non-regular or an oversized file)."""

    path = Path(path)
    st = regular_stat(path)
    if not stat.S_ISREG(st.st_mode):
        raise BundleError(f"{path}: not a regular file")
    if st.st_size > MAX_ARTEFACT_BYTES:
        raise BundleError(f"{path}: {st.st_size} bytes, larger than any bundle artefact ({MAX_ARTEFACT_BYTES} bytes)")
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as fh:
        while chunk := fh.read(1 << 20):
            h.update(chunk)
            size += len(chunk)
    return size, h.hexdigest()


def entry(root: Path, rel: str) -> dict[str, Any]:
    """The manifest entry ``{"path", "size", "sha256"}`` of ``root/rel``."""
    size, digest = sha256_file(Path(root) / rel)
    return {"path": rel, "size": size, "sha256": digest}


def artefacts(root: Path) -> list[str]:
    """The artefacts present in a run directory or prior (relative paths, sorted): :data:`ROOT_ARTEFACTS` and
    :data:`SUB_ARTEFACTS` of every ``groups/*/`` and ``refine/*/`` folder."""
    root = Path(root)
    found = [name for name in ROOT_ARTEFACTS if (root / name).is_file()]
    for sub in ("groups", "refine"):
        base = root / sub
        if not base.is_dir() or base.is_symlink():
            continue
        for folder in sorted(base.iterdir()):
            if folder.is_dir() and not folder.is_symlink():
                found += [f"{sub}/{folder.name}/{n}" for n in SUB_ARTEFACTS if (folder / n).is_file()]
    return sorted(found)


def layout_of(root: Path) -> dict[str, Any]:
    """What the readers check besides the hashes: the robot's joint names (``robot.xml``) and the policy's input and
    output sizes (``policy.json``), for those files the bundle holds."""

    root = Path(root)
    layout: dict[str, Any] = {}
    if (root / "robot.xml").is_file():
        layout["joints"] = mjcf_joints(root / "robot.xml")
    if (root / "policy.json").is_file():
        meta = read_json(root / "policy.json", {"type": "object"})
        for key in ("obs_dim", "action_dim"):
            if isinstance(meta.get(key), int):
                layout[key] = meta[key]
    return layout


def write_manifest(root: Path, prior_dir: Path | None = None) -> Path:
    """Write ``root/manifest.json`` listing every artefact of ``root`` (:func:`artefacts`), its layout and, when the
    run started from a prior, that prior's artefacts; returns its path. Called last, after every artefact is
    written."""

    root = Path(root)
    prior = None
    if prior_dir is not None:
        p = Path(prior_dir)
        prior = {"directory": str(p.resolve()), "files": [entry(p, rel) for rel in artefacts(p)]}
    doc = {"format": FORMAT, "version": VERSION, "files": [entry(root, rel) for rel in artefacts(root)],
           "layout": layout_of(root), "prior": prior}
    write_json(root / MANIFEST_FILE, doc)
    return root / MANIFEST_FILE


def write_bundle_manifest(out: Path, init: Any = None) -> Path:
    """The run's manifest (:func:`write_manifest`); ``init`` is the run's :class:`glamdring_core.training.prior.InitChoice`."""
    prior = getattr(init, "prior", None)
    return write_manifest(out, None if prior is None else prior.directory)


def read_manifest(root: Path) -> dict[str, Any] | None:
    """``root/manifest.json`` checked against :data:`SCHEMA` (paths relative, inside the bundle, unique), or None
    when the bundle has none."""

    path = Path(root) / MANIFEST_FILE
    if not path.exists() and not path.is_symlink():
        return None
    try:
        doc = read_json(path, SCHEMA)
    except ManifestError:
        raise
    except BundleError as exc:
        raise ManifestError(str(exc)) from None
    seen: set[str] = set()
    for e in doc["files"]:
        rel = e["path"]
        parts = rel.split("/")
        if rel.startswith("/") or any(p in ("", ".", "..") for p in parts):
            raise ManifestError(f"{path}: entry {rel!r}: must be a plain path inside the bundle")
        if rel in seen:
            raise ManifestError(f"{path}: entry {rel!r} listed twice")
        seen.add(rel)
    return doc


_warned: set[str] = set()


def _legacy(root: Path) -> None:
    key = str(Path(root).resolve())
    if key not in _warned:
        _warned.add(key)
        warnings.warn(f"{root}: no {MANIFEST_FILE} (a bundle written before glamdring recorded one): its files get "
                      "content checks only; `glamdring manifest DIR --update` records one", ManifestWarning,
                      stacklevel=3)


def verify_bundle(root: str | Path, paths: Iterable[str], *, missing_ok: bool = False) -> dict[str, Any] | None:
    """Check the artefacts ``paths`` (relative to ``root``) that a reader is about to read against
    ``root/manifest.json``; returns the manifest (None for a bundle without one, after a :class:`ManifestWarning`).

    Each path must be a regular file (no link) whose size and SHA-256 equal its entry. A listed file that is gone
    is refused unless ``missing_ok``; a file present but not listed (an artefact planted after the run) is refused;
    a path neither listed nor present is left to the reader (optional files such as ``policy.onnx``).
    :class:`ManifestError` naming the file otherwise.
    """
    root = Path(root)
    doc = read_manifest(root)
    if doc is None:
        _legacy(root)
        return None
    listed = {e["path"]: e for e in doc["files"]}
    for rel in paths:
        p = root / rel
        if p.is_symlink():
            raise ManifestError(f"{p}: is a symbolic link; glamdring never reads through links (remove it)")
        e = listed.get(rel)
        if e is None:
            if p.exists():
                raise ManifestError(f"{p}: not listed in {root / MANIFEST_FILE} (an artefact added after the run "
                                    "wrote its manifest); remove it")
            continue
        if not p.exists():
            if missing_ok:
                continue
            raise ManifestError(f"{p}: missing (listed in {root / MANIFEST_FILE})")
        size, digest = sha256_file(p)
        if size != e["size"] or digest != e["sha256"]:
            raise ManifestError(f"{p}: changed since the bundle was written (size {size} vs {e['size']} bytes, "
                                f"sha256 {digest[:12]}… vs {e['sha256'][:12]}… in {MANIFEST_FILE}); restore it, or "
                                "re-sign an intended edit with `glamdring manifest DIR --update`")
    return doc


def check_all(root: str | Path) -> list[str]:
    """Verify every artefact of a bundle against its manifest (``glamdring manifest DIR``): each listed file, and no
    artefact that the manifest does not list. Returns the paths checked; :class:`ManifestError` otherwise (and for
    a bundle without a manifest)."""
    root = Path(root)
    doc = read_manifest(root)
    if doc is None:
        raise ManifestError(f"{root}: no {MANIFEST_FILE} (a bundle written before glamdring recorded one); "
                            "`glamdring manifest DIR --update` records one")
    paths = sorted({e["path"] for e in doc["files"]} | set(artefacts(root)))
    verify_bundle(root, paths)
    return paths


def refresh(root: str | Path, paths: Iterable[str]) -> None:
    """Re-record ``paths`` (relative) in an existing ``root/manifest.json`` after glamdring itself rewrote them
    (``glamdring train`` retraining a group); a bundle without a manifest is left without one."""

    root = Path(root)
    doc = read_manifest(root)
    if doc is None:
        return
    listed = {e["path"]: e for e in doc["files"]}
    for rel in paths:
        if (root / rel).is_file():
            listed[rel] = entry(root, rel)
        else:
            listed.pop(rel, None)
    doc["files"] = [listed[k] for k in sorted(listed)]
    write_json(root / MANIFEST_FILE, doc)
