"""Built-in executors: ``local`` (a process pool on this machine) and ``ray`` (extra ``glamdring[ray]``).

An executor runs independent jobs (one PPO training per group): ``factory(workers)`` returns an object with
``map(fn, items) -> list`` that calls ``fn(item)`` for every item and returns the results in item order. ``fn`` and
the items must be picklable (module-level functions over attrs objects).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Sequence
from typing import Any

from glamdring_core.errors import GlamdringError
from glamdring_core.hookspecs import hookimpl


def die_with_parent(parent_pid: int, poll_seconds: float = 1.0) -> None:
    """Pool-worker initializer: the worker ends when the process that started it dies, even by SIGKILL, so no
    training keeps running (and writing) orphaned. Linux: ``PR_SET_PDEATHSIG`` = SIGKILL through ``prctl``;
    everywhere: a daemon thread that exits the worker once its parent pid is gone."""
    import ctypes
    import signal
    import threading
    import time

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent_pid:  # the parent died before the prctl took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(poll_seconds)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="glamdring-parent-watch", daemon=True).start()


def default_workers() -> int:
    """Default worker count: the machine's cores."""
    return max(1, os.cpu_count() or 1)


class LocalExecutor:
    """Runs jobs in ``workers`` worker processes (in-process when ``workers == 1`` or one job)."""

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or default_workers()

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> list[Any]:
        items = list(items)
        if self.workers <= 1 or len(items) <= 1:
            return [fn(item) for item in items]
        ctx = mp.get_context("spawn")  # fork + torch threads is unsafe; spawn gives clean workers
        with ctx.Pool(processes=min(self.workers, len(items)), initializer=die_with_parent,
                      initargs=(os.getpid(),)) as pool:
            return pool.map(fn, items, chunksize=1)


class RayExecutor:
    """Runs each job as a Ray task, so a cluster can take the K/g_s trainings (``pip install glamdring[ray]``)."""

    name = "ray"

    def __init__(self, workers: int | None = None) -> None:
        try:
            import ray  # noqa: F401
        except ImportError:
            raise GlamdringError("executor 'ray' needs the ray extra: pip install 'glamdring[ray]'") from None
        self.workers = workers

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> list[Any]:
        import ray

        started = False
        if not ray.is_initialized():
            ray.init(num_cpus=self.workers, include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
            started = True
        try:
            remote = ray.remote(num_cpus=1)(fn)
            return ray.get([remote.remote(item) for item in items])
        finally:
            if started:
                ray.shutdown()


@hookimpl
def glamdring_register_executors(register):
    register("local", LocalExecutor)
    register("ray", RayExecutor)
