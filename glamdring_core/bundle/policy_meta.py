"""A policy's files on disk as any reader sees them, without torch: their names and the metadata (``policy.json``:
observation and action sizes, network shape, action mode) checked before any network is built.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from glamdring_core.base.atomic_io import read_json
from glamdring_core.base.errors import BundleError
from glamdring_core.base.schemas import policy_meta_schema

POLICY_WEIGHTS = "policy.safetensors"



POLICY_META = "policy.json"



CHECKPOINT_WEIGHTS = "checkpoint.safetensors"



CHECKPOINT_META = "checkpoint.json"



BEST_WEIGHTS = "best.safetensors"



BEST_META = "best.json"



def read_policy_meta(directory: Path, meta_name: str = POLICY_META) -> dict[str, Any]:
    """Read policy metadata JSON, shape- and size-checked (:func:`glamdring_core.base.schemas.policy_meta_schema`) before
    any network is built; :class:`BundleError` naming the file when missing, corrupt or out of range."""

    path = directory / meta_name
    if not path.exists() and not path.is_symlink():
        raise BundleError(f"{path}: missing policy metadata")
    return read_json(path, policy_meta_schema())



#: Largest policy weights file read (bytes): the largest allowed MLP (4 × 1024, actor and critic) is ≈ 70 MB.
MAX_WEIGHTS_BYTES = 256 * 1024 * 1024
