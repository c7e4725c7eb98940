"""How an executor's tasks talk to the driver: a task reports progress (:func:`report_progress`), a failed task is a
:class:`TaskFailed`. Group trainings call these without knowing which executor runs them; an executor that
carries messages back installs its sender around each task (:func:`reporting_to`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any

from glamdring_core.base.errors import GlamdringError


class TaskFailed(GlamdringError):
    """A task of :meth:`RayExecutor.map` raised, or lost its worker more often than ``max_retries``.

    :param index: the failed item's position; :param reason: one line; :param retries: the retry budget;
    :param count: how many tasks of the map failed.
    """

    def __init__(self, index: int, reason: str, retries: int, count: int = 1) -> None:
        self.index, self.reason, self.retries, self.count = index, reason, retries, count
        more = f" ({count - 1} more task(s) failed too)" if count > 1 else ""
        super().__init__(f"Ray task {index} failed (retried up to {retries} times if its worker died): {reason}{more}")



_reporter: Callable[[dict[str, Any]], None] | None = None



def report_progress(**fields: Any) -> None:
    """From inside a task: send ``fields`` (small, picklable: numbers and strings) to the driver, which gets the
    latest fields of every task through ``map(..., on_progress=...)``. Does nothing outside a Ray task; never
    raises (progress is best effort)."""
    send = _reporter
    if send is not None:
        try:
            send(fields)
        except Exception:  # a lost progress message must not fail a training
            pass


@contextlib.contextmanager
def reporting_to(send: Callable[[dict[str, Any]], None] | None) -> Iterator[None]:
    """Within the block, :func:`report_progress` hands its fields to ``send`` (None: drops them)."""
    global _reporter
    _reporter = send
    try:
        yield
    finally:
        _reporter = None
