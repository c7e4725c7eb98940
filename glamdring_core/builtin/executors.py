"""Built-in executors: ``local`` (a process pool on this machine) and ``ray`` (extra ``glamdring[ray]``).

An executor runs independent jobs (one PPO training per group): ``factory(workers)`` returns an object with
``map(fn, items) -> list`` that calls ``fn(item)`` for every item and returns the results in item order. ``fn`` and
the items must be picklable (module-level functions over attrs objects).

An executor whose tasks may run on other machines says so with ``ships_results = True``; the synthesis then runs
each group training in a private directory on its worker and gets the files back as bytes
(:mod:`glamdring_core.training.remote`), so nothing needs a shared filesystem. The Ray executor joins an existing cluster
(:class:`RaySettings`, docs/distributed.md), re-runs tasks whose node died and relays progress from the tasks.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import logging
import math
import multiprocessing as mp
import os
import re
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextvars import ContextVar
from typing import Any

import attrs

from glamdring_core.base.errors import GlamdringError
from glamdring_core.extend.hookspecs import hookimpl
from glamdring_core.extend.task_reports import TaskFailed, reporting_to


def die_with_parent(parent_pid: int, poll_seconds: float = 1.0) -> None:
    """Pool-worker initializer: the worker ends when the process that started it dies, even by SIGKILL, so no
    training keeps running (and writing) orphaned. Linux: ``PR_SET_PDEATHSIG`` = SIGKILL through ``prctl``;
    everywhere: a daemon thread that exits the worker once its parent pid is gone."""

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
        pool = ctx.Pool(processes=min(self.workers, len(items)), initializer=die_with_parent, initargs=(os.getpid(),))
        try:
            results = pool.map(fn, items, chunksize=1)
            pool.close()  # the workers exit by themselves and release what they hold (no leaked semaphores)
            return results
        except BaseException:
            pool.terminate()
            raise
        finally:
            pool.join()


# ------------------------------------------------------------------------------------------------------------------
# Ray: where the tasks run, and what they report while they run
# ------------------------------------------------------------------------------------------------------------------

#: The environment variable Ray itself reads for the cluster to join (``ray.init()``, ``ray job submit``).
RAY_ADDRESS_ENV = "RAY_ADDRESS"

_HOST = r"(?:[A-Za-z0-9](?:[A-Za-z0-9.-]{0,251}[A-Za-z0-9])?|\[[0-9A-Fa-f:.]+\])"
_ADDRESS = re.compile(rf"(?:ray://)?{_HOST}:(\d{{1,5}})")
_RESOURCE = re.compile(r"([A-Za-z_][A-Za-z0-9_.-]{0,63})(?:=(.+))?")
#: Resources Ray manages itself: CPUs come from ``cpus_per_task``; glamdring trains on CPUs only.
_BUILTIN_RESOURCES = {"CPU", "GPU", "memory", "object_store_memory"}
ADDRESS_ALLOWED = "auto, HOST:PORT (the head's GCS port, e.g. 127.0.0.1:6379) or ray://HOST:PORT (Ray Client)"


def is_ray_address(value: str) -> bool:
    """Whether ``value`` has the form of a Ray address: ``auto``, ``local``, ``HOST:PORT`` or ``ray://HOST:PORT``
    (port 1–65535). Says nothing about whether a cluster answers there (:func:`check_reachable`)."""
    v = value.strip()
    if v in ("auto", "local"):
        return True
    m = _ADDRESS.fullmatch(v)
    return m is not None and 1 <= int(m.group(1)) <= 65535


def parse_ray_address(value: str | None, source: str = "--ray-address") -> str | None:
    """``value`` as the address to join, stripped (None and ``""`` → None: not given; ``local`` = a Ray started on
    this machine); anything that is not a Ray address raises :class:`GlamdringError` naming ``source``."""
    if value is None or not value.strip():
        return None
    if not is_ray_address(value):
        raise GlamdringError(f"{source} = {value!r}: not a Ray address; allowed: {ADDRESS_ALLOWED}")
    return value.strip()


def parse_resource(text: str, source: str = "--ray-resource") -> tuple[str, float]:
    """``NAME`` or ``NAME=AMOUNT`` (a custom Ray resource each task needs; AMOUNT > 0, default 1)."""
    m = _RESOURCE.fullmatch(text.strip())
    amount = None
    if m is not None:
        try:
            amount = 1.0 if m.group(2) is None else float(m.group(2))
        except ValueError:
            amount = None
    if m is None or amount is None or not (math.isfinite(amount) and 0 < amount <= 1e6) or m.group(1) in _BUILTIN_RESOURCES:
        raise GlamdringError(f"{source} = {text!r}: allowed: NAME or NAME=AMOUNT with a custom resource name (not "
                             f"{', '.join(sorted(_BUILTIN_RESOURCES))}) and 0 < AMOUNT <= 1e6")
    return m.group(1), amount


def _first_line(exc: BaseException, limit: int = 200) -> str:
    text = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
    return text if len(text) <= limit else text[: limit - 1] + "…"


def check_reachable(address: str, timeout: float = 5.0) -> None:
    """Raise :class:`GlamdringError` at once when no cluster listens at ``address`` (``ray.init`` would retry
    for minutes); ``auto`` is looked up as Ray does ($RAY_ADDRESS, else the cluster ``ray start`` runs here).

    :param timeout: seconds to wait for the TCP connection to the head.
    """
    target: str | None = address
    if address == "auto":
        try:
            from ray._private.services import canonicalize_bootstrap_address  # deferred: ray (the optional extra)

            target = canonicalize_bootstrap_address("auto")
        except Exception as exc:
            target, why = None, _first_line(exc)
        else:
            why = "no address recorded"
        if target is None:
            raise GlamdringError(f"Ray: --ray-address auto found no running cluster on this machine ({why}); start "
                                 "one with `ray start --head` or give HOST:PORT")
    assert target is not None
    host, port = target.removeprefix("ray://").rsplit(":", 1)
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        raise GlamdringError(f"Ray: no cluster answers at {target} ({exc.strerror or type(exc).__name__}); is its "
                             f"head running (`ray start --head --port {port}`)?") from None


@attrs.frozen
class RaySettings:
    """Where the Ray executor runs its tasks, and what each task asks for."""

    address: str | None = attrs.field(default=None, converter=parse_ray_address)
    """Cluster to join: ``auto``, ``HOST:PORT`` or ``ray://HOST:PORT``; ``local`` = a Ray started on this machine
    for the run; None = ``$RAY_ADDRESS``, else ``local``."""
    cpus_per_task: float = 1.0
    """Logical CPUs Ray reserves for one group training; torch gets ``max(1, floor(cpus_per_task))`` threads."""
    resources: tuple[tuple[str, float], ...] = ()
    """Custom Ray resources (name, amount) every task needs, e.g. ``(("trainer", 1.0),)`` to keep the trainings
    on nodes started with ``--resources '{"trainer": 4}'``."""
    max_retries: int = 3
    """Times Ray re-runs a task whose worker process or node died (a task that raises is not re-run)."""

    def __attrs_post_init__(self) -> None:
        if not (math.isfinite(self.cpus_per_task) and 0 < self.cpus_per_task <= 1024):
            raise GlamdringError(f"ray cpus_per_task = {self.cpus_per_task!r}: allowed: a number in (0, 1024] CPUs")
        if not 0 <= self.max_retries <= 100:
            raise GlamdringError(f"ray max_retries = {self.max_retries!r}: allowed: an integer in [0, 100]")
        for name, amount in self.resources:
            parse_resource(f"{name}={amount}", "ray resource")


_SETTINGS: ContextVar[RaySettings | None] = ContextVar("glamdring_ray_settings", default=None)


@contextlib.contextmanager
def ray_settings(settings: RaySettings) -> Iterator[RaySettings]:
    """``with ray_settings(s): synthesize(..., executor="ray")``: every :class:`RayExecutor` made inside the block
    (by the synthesis, through the plugin registry's ``factory(workers)``) uses ``s``."""
    token = _SETTINGS.set(settings)
    try:
        yield settings
    finally:
        _SETTINGS.reset(token)


def _check_schedulable(ray: Any, settings: RaySettings, where: str) -> None:
    """Raise :class:`GlamdringError` when no live node offers what one task needs (Ray would wait for ever).
    A cluster that adds nodes on demand (an autoscaler with no worker yet) needs one such node up at the start."""
    demand = {"CPU": settings.cpus_per_task, **dict(settings.resources)}
    offers = [n.get("Resources", {}) for n in ray.nodes() if n.get("Alive")]
    if not any(all(o.get(k, 0.0) >= v for k, v in demand.items()) for o in offers):
        have = "; ".join(", ".join(f"{k}={o[k]:g}" for k in sorted(o) if k in demand or k == "CPU") or "nothing"
                         for o in offers) or "no live node"
        raise GlamdringError(f"Ray ({where}): no node offers what one group task needs "
                             f"({', '.join(f'{k}={v:g}' for k, v in demand.items())}); the nodes offer: {have}. "
                             "Lower --ray-cpus-per-task, or start workers with more --num-cpus / --resources")


def _task_error(exc: BaseException) -> str:
    """One line on why a task failed: the task's own exception, or the Ray error (worker or node died ...)."""
    cause = getattr(exc, "cause", None)
    if isinstance(cause, BaseException):
        return f"{type(cause).__name__}: {_first_line(cause)}"
    return f"{type(exc).__name__}: {_first_line(exc)}"


class ProgressBoard:
    """Ray actor of one ``map``: the fields each task last reported (task index → fields). It lives on the
    driver's node where possible, so losing a worker node loses no progress."""

    def __init__(self) -> None:
        self.latest: dict[int, dict[str, Any]] = {}

    def report(self, index: int, fields: dict[str, Any]) -> None:
        self.latest[index] = fields

    def snapshot(self) -> dict[int, dict[str, Any]]:
        return dict(self.latest)


def _progress_board(ray: Any) -> Any:
    options: dict[str, Any] = {"num_cpus": 0}
    try:
        from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy  # deferred: ray (the optional extra)

        options["scheduling_strategy"] = NodeAffinitySchedulingStrategy(ray.get_runtime_context().get_node_id(), soft=True)
    except Exception:  # a Ray Client driver has no node of its own: let Ray place the board
        pass
    return ray.remote(ProgressBoard).options(**options).remote()


def _snapshot(ray: Any, board: Any, timeout: float = 5.0) -> dict[int, dict[str, Any]] | None:
    try:
        return ray.get(board.snapshot.remote(), timeout=timeout)
    except Exception:  # the board's node went away, or it is slow: skip this update
        return None


def _send(board: Any, index: int, fields: dict[str, Any]) -> None:
    board.report.remote(index, fields)


def _ray_task(fn: Callable[[Any], Any], item: Any, index: int, board: Any) -> Any:
    """What every Ray task runs: ``fn(item)``, with :func:`report_progress` sending to ``board`` as task ``index``."""
    with reporting_to(None if board is None else functools.partial(_send, board, index)):
        return fn(item)


class RayExecutor:
    """Runs each job as a Ray task: on a Ray started for the run on this machine, or on an existing cluster
    (``pip install glamdring[ray]``; docs/distributed.md).

    :param workers: with a local Ray, the CPUs it gets (``workers × cpus_per_task``; None = every core); on a
        cluster, the most tasks in flight at once (None = as many as the cluster's resources admit).
    :param settings: where and how (:class:`RaySettings`); None = the ones :func:`ray_settings` set, else defaults.

    ``map`` also takes ``on_result(index, result)``, called on the driver as each task finishes (before a failure
    elsewhere is raised), and ``on_progress(snapshot)``, called about every ``poll_seconds`` with
    ``{index: fields}`` of what each task last sent through :func:`report_progress`. A task whose worker process
    or node dies is re-run up to ``settings.max_retries`` times; one that still fails (or raises) makes ``map``
    raise :class:`TaskFailed` once every other task has finished.
    """

    name = "ray"
    ships_results = True
    """Tasks may run on other machines: callers get their files back as bytes (:mod:`glamdring_core.training.remote`)."""

    def __init__(self, workers: int | None = None, settings: RaySettings | None = None) -> None:
        try:
            import ray  # noqa: F401  deferred: ray (the optional extra), checked for here
        except ImportError:
            raise GlamdringError("executor 'ray' needs the ray extra: pip install 'glamdring[ray]'") from None
        self.workers = workers
        self.settings = settings or _SETTINGS.get() or RaySettings()

    @property
    def threads_per_task(self) -> int:
        """torch intra-op threads for one task: its whole CPUs, at least 1."""
        return max(1, int(self.settings.cpus_per_task))

    def address(self) -> str | None:
        """The cluster this executor joins (``settings.address``, else ``$RAY_ADDRESS``), None for a local Ray."""
        address = self.settings.address or parse_ray_address(os.environ.get(RAY_ADDRESS_ENV), RAY_ADDRESS_ENV)
        return None if address == "local" else address

    @contextlib.contextmanager
    def _session(self) -> Iterator[Any]:
        """Ray, initialised for one ``map``: joined to the cluster or started locally, and shut down afterwards
        (a Ray the caller initialised is used as it is and left running)."""
        import ray  # deferred: ray (the optional extra)

        if ray.is_initialized():
            yield ray
            return
        address = self.address()
        try:
            if address is None:
                s = self.settings
                cpus = None if self.workers is None else math.ceil(self.workers * s.cpus_per_task)
                slots = self.workers or default_workers()  # a local Ray offers the custom resources for every slot
                ray.init(address="local", num_cpus=cpus, resources={k: v * slots for k, v in s.resources} or None,
                         include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
            else:
                check_reachable(address)
                ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
        except GlamdringError:
            raise
        except Exception as exc:  # ray raises ConnectionError, RuntimeError, ValueError ... for a bad cluster
            raise GlamdringError(f"Ray: cannot {'start a local Ray' if address is None else 'join the cluster at ' + address}"
                                 f" ({type(exc).__name__}: {_first_line(exc)})") from None
        try:
            _check_schedulable(ray, self.settings, address or "local")
            yield ray
        finally:
            ray.shutdown()

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any], on_result: Callable[[int, Any], None] | None = None,
            on_progress: Callable[[dict[int, dict[str, Any]]], None] | None = None,
            poll_seconds: float = 0.5) -> list[Any]:
        items = list(items)
        if not items:
            return []
        s = self.settings
        with self._session() as ray:
            board = _progress_board(ray) if on_progress is not None else None
            task = ray.remote(_ray_task).options(num_cpus=s.cpus_per_task, resources=dict(s.resources) or None,
                                                 max_retries=s.max_retries, retry_exceptions=False)
            cap = len(items) if self.address() is None or self.workers is None else self.workers
            queue = list(range(len(items)))
            running: dict[Any, int] = {}
            results: list[Any] = [None] * len(items)
            failures: list[tuple[int, str]] = []
            try:
                while queue or running:
                    while queue and len(running) < cap:
                        i = queue.pop(0)
                        running[task.remote(fn, items[i], i, board)] = i
                    ready, _ = ray.wait(list(running), num_returns=1, timeout=poll_seconds)
                    for ref in ready:
                        i = running.pop(ref)
                        try:
                            results[i] = ray.get(ref)
                        except Exception as exc:  # the task raised, or its worker/node died more than max_retries times
                            failures.append((i, _task_error(exc)))
                            continue
                        if on_result is not None:
                            on_result(i, results[i])
                    if board is not None and on_progress is not None:
                        snapshot = _snapshot(ray, board)
                        if snapshot is not None:
                            on_progress(snapshot)
            finally:
                for ref in running:  # an error on the driver (or ^C): stop what is still running
                    with contextlib.suppress(Exception):
                        ray.cancel(ref, force=True)
        if failures:
            i, why = failures[0]
            raise TaskFailed(i, why, s.max_retries, len(failures))
        return results


@hookimpl
def glamdring_register_executors(register):
    register("local", LocalExecutor)
    register("ray", RayExecutor)
