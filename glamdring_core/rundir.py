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


def catalog_digest(name_or_path: str) -> str:
    """Hash of a catalogue's *content* (every actuator's every field), so editing a catalogue file referenced by
    path changes the fingerprint although its name did not."""
    import attrs

    from glamdring_core.actuators import load_catalog

    cat = load_catalog(name_or_path)
    blob = json.dumps([attrs.asdict(a) for a in cat], sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def fingerprint(spec: Spec, backend: str) -> str:
    """Hash of everything that determines the result (resolved spec, backend, the catalogue's content and the code
    version, see :func:`glamdring_core.provenance.code_version`), to refuse resuming a different run."""
    from glamdring_core.provenance import code_version

    blob = json.dumps({"spec": {k: v for k, v in spec.to_dict().items() if k != "source"}, "backend": backend,
                       "catalog": catalog_digest(spec.catalog.name), "code": code_version()},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def check_run_dir(out: Path, spec: Spec, backend: str) -> None:
    """Refuse a run directory that holds a run of a different spec, backend or code (:class:`GlamdringError`); record
    the fingerprint in a fresh one."""
    path = Path(out) / FINGERPRINT_FILE
    fp = fingerprint(spec, backend)
    if path.exists():
        old = read_json(path).get("fingerprint")
        if old != fp:
            raise GlamdringError(f"{out}: this run directory holds a run of a different spec, backend, catalogue "
                                 f"content ({spec.catalog.name}) or code version (fingerprint {old} ≠ {fp}); use "
                                 "another --out or delete it")
    else:
        write_json(path, {"fingerprint": fp})


#: Name of the lock file that marks a run directory as in use.
LOCK_FILE = ".lock"


class RunLock:
    """An exclusive lock on a run directory for the life of a run (``with RunLock(out): …``).

    ``fcntl.flock`` on ``DIR/.lock``, which holds the owner's pid: a second run on the same directory fails at once
    with a :class:`GlamdringError` naming the lock and its owner; the kernel drops the lock when the owner exits or
    is killed, so a stale lock file never blocks a rerun.
    """

    def __init__(self, out: Path) -> None:
        self.path = Path(out) / LOCK_FILE
        self._fh: Any = None

    def __enter__(self) -> RunLock:
        import fcntl

        self.path.parent.mkdir(parents=True, exist_ok=True)
        fh = open(self.path, "a+")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            owner = fh.read().strip() or "unknown"
            fh.close()
            raise GlamdringError(f"{self.path}: this run directory is in use by another run (pid {owner}); wait for "
                                 "it to finish or use another --out") from None
        fh.seek(0)
        fh.truncate()
        fh.write(str(os.getpid()))
        fh.flush()
        self._fh = fh
        return self

    def __exit__(self, *exc: object) -> None:
        import fcntl

        if self._fh is not None:
            fcntl.flock(self._fh.fileno(), fcntl.LOCK_UN)
            self._fh.close()
            self._fh = None
