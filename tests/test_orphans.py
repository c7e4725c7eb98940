"""SIGKILL of the parent alone: within 5 s no process of the run is left (pool workers die with their parent)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest


def _children(pid: int) -> set[int]:
    """Every descendant pid of ``pid`` (from /proc)."""
    found: set[int] = set()
    frontier = [pid]
    while frontier:
        p = frontier.pop()
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                kids = {int(k) for k in (task / "children").read_text().split()}
            except OSError:
                continue
            frontier += list(kids - found)
            found |= kids
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs /proc (Linux)")
@pytest.mark.timeout(240)
def test_killing_only_the_parent_leaves_no_worker(tmp_path):
    spec = tmp_path / "long.toml"
    spec.write_text('[search]\nK = 8\n[training]\npreset = "smoke"\n[training.overrides]\ntotal_timesteps = 400000\n')
    proc = subprocess.Popen([sys.executable, "-m", "glamdring_core.cli", "run", str(spec), "--out", str(tmp_path / "R"),
                             "--workers", "2", "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        workers: set[int] = set()
        while time.monotonic() < deadline and proc.poll() is None:
            workers = _children(proc.pid)
            if len(workers) >= 2 and any((tmp_path / "R" / "groups").glob("g*/tb")):
                break
            time.sleep(0.2)
        assert proc.poll() is None and len(workers) >= 2, "the run never started its workers"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        t0 = time.monotonic()
        while time.monotonic() - t0 < 5.0 and any(_alive(w) for w in workers):
            time.sleep(0.1)
        left = [w for w in workers if _alive(w)]
        assert left == [], f"processes of the run still alive 5 s after the parent's SIGKILL: {left}"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        for w in _children(proc.pid):
            try:
                os.kill(w, signal.SIGKILL)
            except OSError:
                pass
