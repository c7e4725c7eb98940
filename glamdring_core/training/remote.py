"""Group trainings whose files travel back to the driver, for executors whose tasks may run on other machines
(``ships_results = True``: the Ray executor, locally or on a cluster; docs/distributed.md).

* To the worker travel the job and the bytes of the policy it starts from (a prior, :class:`Parcel`).
* On the worker, :class:`ShippedTask` runs the training in a private temporary directory of its own — never the
  run directory, which need not exist on the worker's machine — and returns a :class:`Shipped`: what the training
  returned plus the bytes of every file it wrote (``policy.safetensors``, ``policy.json``, ``policy.zip``,
  ``best.*``, ``checkpoint.*``, ``training.json``, ``training.png``, ``evaluation.json``, TensorBoard logs). While
  it trains it reports its env-steps and live velocity to the driver
  (:func:`~glamdring_core.extend.task_reports.report_progress`).
* On the driver, :func:`land` writes those files into ``groups/gNN/`` with the run directory's safe writes (atomic,
  never through a link, no path outside the group directory), ``evaluation.json`` last: a group is complete on
  disk exactly when its ``evaluation.json`` exists, as with the local executor, so an interrupted or failed
  synthesis resumes from its finished groups.
* :func:`run_shipped` is the synthesis stage's loop: finished groups are read from disk, the others run through the
  executor, each landed the moment it comes back, with one progress bar over all groups and one per group.

A task retried after its node died starts again from scratch in a fresh directory; training being deterministic for
a seed, the retry gives the same files as an uninterrupted run.
"""

from __future__ import annotations

import os
import platform
import tempfile
import threading
from collections.abc import Callable, Sequence
from pathlib import Path, PurePosixPath
from typing import Any

import attrs

from glamdring_core import __version__
from glamdring_core.base.atomic_io import read_json, write_bytes
from glamdring_core.base.errors import BundleError, GlamdringError
from glamdring_core.base.progress import progress_bar as tqdm
from glamdring_core.bundle.policy_meta import BEST_META, BEST_WEIGHTS, POLICY_META, POLICY_WEIGHTS
from glamdring_core.extend.task_reports import TaskFailed, report_progress
from glamdring_core.training.group_job import GroupJob

#: The file whose presence marks a finished group (written last when landing).
DONE_FILE = "evaluation.json"


@attrs.frozen
class Shipped:
    """What a group task sends back: ``value`` (the training function's return value), ``files`` (POSIX path
    relative to the group directory → content, bytes) and the worker's glamdring ``version``."""

    value: Any
    files: dict[str, bytes]
    version: str


def collect(root: Path) -> dict[str, bytes]:
    """Every regular file under ``root`` (links are skipped), by POSIX path relative to ``root``."""
    files: dict[str, bytes] = {}
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        dirnames.sort()
        for name in sorted(filenames):
            p = Path(dirpath) / name
            if p.is_file() and not p.is_symlink():
                files[p.relative_to(root).as_posix()] = p.read_bytes()
    return files


def _relative(name: str) -> PurePosixPath:
    """A shipped file name as a path inside the group directory; anything else is refused."""
    p = PurePosixPath(name)
    if not name or p.is_absolute() or any(part in ("", ".", "..") for part in p.parts) or "\\" in name:
        raise BundleError(f"a worker sent the file {name!r}, which is not a path inside its group directory")
    return p


def land(shipped: Shipped, out_dir: Path) -> None:
    """Write a task's files into ``out_dir`` (its group directory), :data:`DONE_FILE` last. A stale ``best.*``
    of an earlier, unfinished attempt that this training did not write is removed (as ``train_group`` does)."""
    names = [str(_relative(n)) for n in shipped.files]
    for stale in (BEST_WEIGHTS, BEST_META):
        if stale not in shipped.files:
            (out_dir / stale).unlink(missing_ok=True)
    for name in sorted(names, key=lambda n: (n == DONE_FILE, n)):
        write_bytes(out_dir / name, shipped.files[name])


def _watch(directory: Path, job: GroupJob, stop: threading.Event, every: float) -> None:
    """Report the training's progress from the files it writes (``training.json`` after every PPO update)."""
    total = int(job.cfg.total_timesteps)
    host = platform.node()
    while True:
        steps, velocity = 0, None
        try:
            log = read_json(directory / "training.json")
            steps = int(log["timesteps"][-1]) if log["timesteps"] else 0
            velocity = next((v for v in reversed(log["velocity"]) if v is not None), None)
        except (BundleError, KeyError, TypeError, ValueError, IndexError):
            pass
        phase = "evaluating" if (directory / "policy.json").exists() else "training"
        report_progress(group=job.group, steps=steps, total=total, velocity=velocity, phase=phase, host=host)
        if stop.wait(every):
            return


#: The files of a policy directory a training starts from (``GroupJob.init_dir``: a prior).
INIT_FILES = (POLICY_WEIGHTS, POLICY_META)


@attrs.frozen
class Parcel:
    """What travels to the worker: the job, and the bytes of the policy it starts from (``job.init_dir``'s
    :data:`INIT_FILES`; empty without one), so a prior need not lie at the same path on the worker."""

    job: GroupJob
    init_files: dict[str, bytes] = attrs.field(factory=dict)

    @classmethod
    def of(cls, job: GroupJob) -> Parcel:
        if job.init_dir is None:
            return cls(job)
        return cls(job, {name: (Path(job.init_dir) / name).read_bytes() for name in INIT_FILES})


def _init_here(parcel: Parcel, private: Path) -> str | None:
    """The ``init_dir`` to train from on this worker: the job's own when it holds the same files here (a shared
    filesystem, or this machine), else a private copy of the shipped files."""
    init = parcel.job.init_dir
    if init is None:
        return None
    same = all((Path(init) / n).is_file() and (Path(init) / n).read_bytes() == b for n, b in parcel.init_files.items())
    if same:
        return init
    for name, data in parcel.init_files.items():
        write_bytes(private / name, data)
    return str(private)


@attrs.frozen
class ShippedTask:
    """``ShippedTask(fn)(parcel)``: run ``fn`` on ``parcel.job`` redirected to a private temporary directory (and to
    the shipped initial policy, if any) and ship back the files it wrote.

    :param fn: the group training (module level, picklable), e.g. ``synthesis.train_and_evaluate``.
    :param torch_threads: torch intra-op threads for the training (from the executor's CPUs per task); None keeps
        the job's ``cfg.torch_threads``.
    :param report_seconds: seconds between progress reports.
    """

    fn: Callable[[GroupJob], Any]
    torch_threads: int | None = None
    report_seconds: float = 1.0

    def __call__(self, parcel: Parcel) -> Shipped:
        job = parcel.job
        cfg = job.cfg if self.torch_threads is None else attrs.evolve(job.cfg, torch_threads=self.torch_threads)
        with tempfile.TemporaryDirectory(prefix=f"glamdring-g{job.group:02d}-") as tmp:
            private = Path(tmp) / "group"
            private.mkdir()
            local = attrs.evolve(job, out_dir=str(private), progress=False, cfg=cfg)
            if parcel.init_files:
                local = attrs.evolve(local, init_dir=_init_here(parcel, Path(tmp) / "init"))
            stop = threading.Event()
            watcher = threading.Thread(target=_watch, args=(private, job, stop, self.report_seconds),
                                       name="glamdring-progress", daemon=True)
            watcher.start()
            try:
                value = self.fn(local)
            finally:
                stop.set()
                watcher.join()
            return Shipped(value, collect(private), __version__)


class GroupBars:
    """The driver's progress display for remote group trainings: one bar over every group's env-steps and one
    per group with its live velocity (fed by :meth:`update` from the tasks' reports)."""

    def __init__(self, jobs: Sequence[GroupJob]) -> None:

        self.jobs = list(jobs)
        self.overall = tqdm(total=sum(int(j.cfg.total_timesteps) for j in self.jobs), desc=f"{len(self.jobs)} groups",
                            unit="step", unit_scale=True, position=0, dynamic_ncols=True)
        self.bars = [tqdm(total=int(j.cfg.total_timesteps), desc=f"group {j.group}", unit="step", unit_scale=True,
                          position=k + 1, leave=False, dynamic_ncols=True) for k, j in enumerate(self.jobs)]
        self.finished: set[int] = set()

    def update(self, snapshot: dict[int, dict[str, Any]]) -> None:
        for k, fields in snapshot.items():
            if k in self.finished or not 0 <= k < len(self.bars):
                continue
            bar = self.bars[k]
            bar.n = min(int(fields.get("steps", 0)), int(bar.total))
            v = fields.get("velocity")
            bar.set_postfix_str(f"{fields.get('phase', '')} on {fields.get('host', '?')}"
                                + ("" if v is None else f" v={v:.2f} m/s"), refresh=False)
            bar.refresh()
        self._overall()

    def done(self, k: int) -> None:
        self.finished.add(k)
        self.bars[k].n = int(self.bars[k].total)
        self.bars[k].set_postfix_str("done")
        self._overall()

    def _overall(self) -> None:
        self.overall.n = sum(int(b.n) for b in self.bars)
        self.overall.set_postfix_str(f"{len(self.finished)}/{len(self.bars)} done", refresh=False)
        self.overall.refresh()

    def close(self) -> None:
        for bar in self.bars:
            bar.close()
        self.overall.close()


def run_shipped(executor: Any, fn: Callable[[GroupJob], Any], jobs: Sequence[GroupJob], progress: bool) -> list[Any]:
    """``fn(job)`` for every job, in job order: finished groups (their :data:`DONE_FILE` exists) are read from disk,
    the others run through ``executor`` as :class:`ShippedTask` and are landed in their ``out_dir`` as they finish.

    A group that fails (after the executor's retries) raises a one-line :class:`GlamdringError` once the other
    groups have finished and landed, so rerunning the same command resumes from them.
    """
    jobs = list(jobs)
    results: dict[int, Any] = {}
    todo: list[int] = []
    for i, job in enumerate(jobs):
        done = Path(job.out_dir) / DONE_FILE
        if done.exists():
            results[i] = read_json(done)
        else:
            todo.append(i)
    if not todo:
        return [results[i] for i in range(len(jobs))]
    bars = GroupBars([jobs[i] for i in todo]) if progress else None

    def landed(k: int, shipped: Shipped) -> None:
        job = jobs[todo[k]]
        if shipped.version != __version__:
            raise GlamdringError(f"group g{job.group:02d} was trained by glamdring {shipped.version} on a worker, the "
                                 f"driver runs {__version__}: install the same version on every node")
        land(shipped, Path(job.out_dir))
        if bars is not None:
            bars.done(k)

    task = ShippedTask(fn, torch_threads=getattr(executor, "threads_per_task", None))
    try:
        shipped = executor.map(task, [Parcel.of(jobs[i]) for i in todo], on_result=landed,
                               on_progress=None if bars is None else bars.update)
    except TaskFailed as exc:
        job = jobs[todo[exc.index]]
        finished = sum((Path(j.out_dir) / DONE_FILE).exists() for j in jobs)
        more = f" ({exc.count - 1} more group(s) failed)" if exc.count > 1 else ""
        name = getattr(executor, "name", "remote")
        raise GlamdringError(f"group g{job.group:02d} failed on the {name} executor (worker deaths are "
                             f"retried up to {exc.retries} times): {exc.reason}{more}; {finished} of {len(jobs)} "
                             f"groups are finished in {Path(job.out_dir).parent}, rerun the same command to resume "
                             "from them") from None
    finally:
        if bars is not None:
            bars.close()
    for k, s in zip(todo, shipped, strict=True):
        results[k] = s.value
    return [results[i] for i in range(len(jobs))]
