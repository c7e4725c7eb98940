"""Where a result came from: package versions, the command line, the code revision, the machine.

:func:`provenance` is recorded in ``result.json["provenance"]`` and ``report.md``; :func:`code_version` (the package
version plus the git revision when running from a checkout) is part of the run-directory fingerprint, so a run
directory is never resumed by different code.
"""

from __future__ import annotations

import functools
import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

from glamdring_core import __version__

#: Distributions whose versions are recorded (import name in parentheses where it differs).
RECORDED_PACKAGES = ("glamdring", "mujoco", "pybullet", "torch", "stable_baselines3", "gymnasium", "numpy", "scipy",
                     "onnxruntime")

_DIST_NAMES = {"stable_baselines3": "stable-baselines3"}


def package_version(name: str) -> str | None:
    """Installed version of a distribution (None when not installed)."""
    try:
        return metadata.version(_DIST_NAMES.get(name, name))
    except metadata.PackageNotFoundError:
        return None


@functools.cache
def git_revision() -> str | None:
    """The commit of the glamdring checkout this code runs from (None outside a git checkout or without git),
    with ``+dirty`` when tracked files differ from it."""
    root = Path(__file__).resolve().parents[1]
    if not (root / ".git").exists():
        return None
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return rev + ("+dirty" if dirty else "") if rev else None


def code_version() -> str:
    """``glamdring <version>`` plus `` @ <git revision>`` when known: what the fingerprint ties a run directory to."""

    rev = git_revision()
    return f"glamdring {__version__}" + (f" @ {rev}" if rev else "")


def provenance(wall_seconds: float | None = None) -> dict[str, Any]:
    """Versions, command line, revision, Python, platform, CPU count (and the run's wall time in s)."""

    versions = {name: package_version(name) for name in RECORDED_PACKAGES}
    versions["glamdring"] = versions.get("glamdring") or __version__
    return {
        "versions": versions,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv and sys.argv[0] else None,
        "revision": git_revision(),
        "wall_seconds": wall_seconds,
    }
