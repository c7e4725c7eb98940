"""A run directory's fingerprint: everything that determines a run's result (the resolved spec, the backend, the
catalogue's content, the code version), recorded in a fresh run directory and checked before a rerun resumes.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from glamdring_core.actuators.catalog import catalog_digest
from glamdring_core.base.atomic_io import read_json, write_json
from glamdring_core.base.errors import GlamdringError
from glamdring_core.base.provenance import code_version
from glamdring_core.base.schemas import FINGERPRINT
from glamdring_core.spec.model import Spec

#: Name of the file holding a run directory's fingerprint.
FINGERPRINT_FILE = "fingerprint.json"



def fingerprint_inputs(spec: Spec, backend: str) -> dict[str, Any]:
    """Everything that determines the result: the resolved spec, the backend, the catalogue's content and the code
    version (:func:`glamdring_core.base.provenance.code_version`)."""

    return json.loads(json.dumps({"spec": {k: v for k, v in spec.to_dict().items() if k != "source"},
                                  "backend": backend, "catalog": catalog_digest(spec.catalog.name),
                                  "code": code_version()}, sort_keys=True, default=str))



def fingerprint(spec: Spec, backend: str) -> str:
    """Hash of :func:`fingerprint_inputs`, to refuse resuming a different run."""
    blob = json.dumps(fingerprint_inputs(spec, backend), sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]



def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(d, dict):
        return {prefix: d}
    out: dict[str, Any] = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}.{k}" if prefix else str(k)))
    return out



def what_changed(old: dict[str, Any], new: dict[str, Any], catalog: str = "", limit: int = 6) -> str:
    """The differences between two :func:`fingerprint_inputs`, as ``spec.task.p_max 100 → 40; backend …``
    (``catalog``: the catalogue's name or path, named when its content changed)."""
    names = {"backend": "backend", "catalog": f"content of catalogue {catalog}".strip(), "code": "code version"}
    a, b = _flat(old), _flat(new)
    diffs = []
    for key in sorted(set(a) | set(b)):
        if a.get(key, "<unset>") != b.get(key, "<unset>"):
            label = names.get(key, key)
            diffs.append(f"{label} {a.get(key, '<unset>')} → {b.get(key, '<unset>')}")
    more = f"; and {len(diffs) - limit} more" if len(diffs) > limit else ""
    return "; ".join(diffs[:limit]) + more



def check_run_dir(out: Path, spec: Spec, backend: str) -> None:
    """Refuse a run directory that holds a run of a different spec, backend or code (:class:`GlamdringError`); record
    the fingerprint in a fresh one."""
    path = Path(out) / FINGERPRINT_FILE
    fp = fingerprint(spec, backend)
    inputs = fingerprint_inputs(spec, backend)
    if path.exists():

        recorded = read_json(path, FINGERPRINT)
        old = recorded["fingerprint"]
        if old != fp:
            before = recorded.get("inputs")
            changed = (what_changed(before, inputs, spec.catalog.name) if isinstance(before, dict)
                       else f"a spec, backend, catalogue content ({spec.catalog.name}) or code version; "
                            "this directory does not record which")
            raise GlamdringError(f"{out}: this run directory holds a run of a different spec, backend, catalogue "
                                 f"or code — changed: {changed} "
                                 f"(fingerprint {old} ≠ {fp}); use another --out or delete it")
    else:
        write_json(path, {"fingerprint": fp, "inputs": inputs})
