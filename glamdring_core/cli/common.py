"""Shared CLI helpers: turning domain errors into clean messages and exit codes, JSON output."""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable
from typing import Any

import click

from glamdring_core.errors import GlamdringError
from glamdring_core.rundir import clean_json

EXIT_BAD_INPUT = 2
EXIT_INFEASIBLE = 3


def fail(exc: BaseException, code: int = EXIT_BAD_INPUT) -> None:
    """Print ``exc`` as one line on stderr and exit with ``code`` (2 = bad input)."""
    click.echo(f"error: {exc}", err=True)
    sys.exit(code)


def handle_errors(fn: Callable) -> Callable:
    """Decorator: any :class:`GlamdringError` raised by the command becomes a message and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except GlamdringError as exc:
            fail(exc)

    return wrapper


def echo_json(obj: Any) -> None:
    """Print one JSON document to stdout (NaN/inf written as null)."""
    click.echo(json.dumps(clean_json(obj), indent=2))
