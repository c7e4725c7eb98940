"""The run directory: JSON files written atomically with NaN → null, read with clear errors, and the fingerprint
that refuses to resume a different run into the same ``--out``.

Every module that reads or writes a run directory's JSON goes through :func:`write_json` and :func:`read_json`;
the CLI's ``--json`` output uses the same :func:`clean_json`.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from glamdring_core.errors import BundleError, GlamdringError

if TYPE_CHECKING:
    from glamdring_core.spec import Spec

#: Name of the file holding a run directory's fingerprint.
FINGERPRINT_FILE = "fingerprint.json"


def clean_json(obj: Any) -> Any:
    """``obj`` as plain JSON data: numpy arrays and scalars to lists and numbers, tuples to lists, keys to strings,
    NaN and ±inf to None (JSON has no NaN; ``null`` reads back as "undefined")."""
    if isinstance(obj, dict):
        return {str(k): clean_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean_json(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return clean_json(obj.tolist())
    if isinstance(obj, np.generic):
        return clean_json(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: Path, data: Any) -> None:
    """Write JSON atomically (temp file in the same directory + rename) so a kill never leaves a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(clean_json(data), indent=2))
    os.replace(tmp, path)


def read_json(path: Path) -> Any:
    """Read a JSON file of a run directory; a missing, corrupt or truncated file raises :class:`BundleError`
    naming it."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise BundleError(f"{path}: missing") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise BundleError(f"{path}: corrupt or truncated JSON ({exc}); delete it to recompute that stage") from None


def fingerprint(spec: Spec, backend: str) -> str:
    """Hash of everything that determines the result (resolved spec, backend and the code version, see
    :func:`glamdring_core.provenance.code_version`), to refuse resuming a different run."""
    from glamdring_core.provenance import code_version

    blob = json.dumps({"spec": {k: v for k, v in spec.to_dict().items() if k != "source"}, "backend": backend,
                       "code": code_version()}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def check_run_dir(out: Path, spec: Spec, backend: str) -> None:
    """Refuse a run directory that holds a run of a different spec, backend or code (:class:`GlamdringError`); record
    the fingerprint in a fresh one."""
    path = Path(out) / FINGERPRINT_FILE
    fp = fingerprint(spec, backend)
    if path.exists():
        old = read_json(path).get("fingerprint")
        if old != fp:
            raise GlamdringError(f"{out}: this run directory holds a run of a different spec, backend or code "
                                 f"version (fingerprint {old} ≠ {fp}); use another --out or delete it")
    else:
        write_json(path, {"fingerprint": fp})
