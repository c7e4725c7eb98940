"""SIGKILL of the parent alone: no process of the run is left (pool workers die with their parent)."""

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


def _stat(pid: int) -> list[str] | None:
    """The fields of ``/proc/PID/stat`` after the command name (index 0 = state, 19 = start time), or None."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None


def _started(pid: int) -> str | None:
    """The start time of ``pid`` (clock ticks since boot): with the pid, it names one process, never a later one that
    reuses the pid."""
    fields = _stat(pid)
    return fields[19] if fields else None


def _alive(pid: int) -> bool:
    fields = _stat(pid)
    return fields is not None and fields[0] != "Z"


def _record(pid: int, seen: dict[int, str]) -> None:
    """Add every living descendant of ``pid`` to ``seen`` (pid -> start time)."""
    for child in _children(pid):
        started = _started(child)
        if started is not None:
            seen.setdefault(child, started)


def _kill_recorded(seen: dict[int, str]) -> None:
    """SIGKILL each recorded process (and any descendant it still has) that is still the process recorded."""
    for pid in list(seen):
        _record(pid, seen)
    for pid, started in seen.items():
        if _started(pid) == started:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs /proc (Linux)")
@pytest.mark.timeout(240)  # the bound on the whole case (start-up and the workers' death): no wall-clock asserts
def test_killing_only_the_parent_leaves_no_worker(tmp_path):
    spec = tmp_path / "long.toml"
    spec.write_text('[search]\nK = 8\n[training]\npreset = "smoke"\n[training.overrides]\ntotal_timesteps = 400000\n')
    proc = subprocess.Popen([sys.executable, "-m", "glamdring_core.cli", "run", str(spec), "--out", str(tmp_path / "R"),
                             "--workers", "2", "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    seen: dict[int, str] = {}  # every process of the run seen while the parent lived: what `finally` kills
    try:
        workers: set[int] = set()
        while proc.poll() is None:
            _record(proc.pid, seen)
            workers = {w for w in _children(proc.pid) if w in seen}
            if len(workers) >= 2 and any((tmp_path / "R" / "groups").glob("g*/tb")):
                break
            time.sleep(0.2)
        assert proc.poll() is None and len(workers) >= 2, "the run ended before it started its workers"
        _record(proc.pid, seen)  # the last look while the parent lives
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        # the workers die by PR_SET_PDEATHSIG at once; the marker's timeout bounds this wait, not a wall-clock assert
        while any(_alive(w) and _started(w) == seen[w] for w in seen):
            time.sleep(0.1)
        assert [w for w in seen if _alive(w) and _started(w) == seen[w]] == []
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # the parent still leads its process group: the whole run at once
            proc.wait()
        _kill_recorded(seen)
