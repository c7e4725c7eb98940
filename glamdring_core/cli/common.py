"""Shared CLI helpers: turning domain errors into clean messages and exit codes, JSON output."""

from __future__ import annotations

import functools
import json
import os
import sys
import warnings
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import click

from glamdring_core.base.atomic_io import clean_json
from glamdring_core.base.errors import GlamdringError
from glamdring_core.bundle.manifest import ManifestWarning
from glamdring_core.cli.options import OptionError
from glamdring_core.spec.loader import bundled_spec

EXIT_BAD_INPUT = 2
EXIT_INFEASIBLE = 3
#: Longest error line printed (characters); the full text is one ``--debug`` away.
MAX_ERROR_CHARS = 400
#: Environment variable that, like ``glamdring --debug``, shows the traceback of an unexpected error.
DEBUG_ENV = "GLAMDRING_DEBUG"


def one_line(exc: BaseException) -> str:
    """``exc`` as one short line: newlines folded, long values cut to :data:`MAX_ERROR_CHARS`."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= MAX_ERROR_CHARS else text[: MAX_ERROR_CHARS - 1] + "…"


def fail(exc: BaseException, code: int = EXIT_BAD_INPUT) -> None:
    """Print ``exc`` as one line on stderr and exit with ``code`` (2 = bad input)."""
    click.echo(f"error: {one_line(exc)}", err=True)
    sys.exit(code)


def describe_os_error(exc: BaseException) -> str:
    """A one-line message for an error from outside glamdring's own checks (file system, memory, recursion,
    undecodable or malformed input)."""

    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        return f"{where}{exc.strerror or exc}"
    if isinstance(exc, RecursionError):
        return "input nested too deeply"
    if isinstance(exc, MemoryError):
        return "out of memory (an input asks for more than this machine has)"
    if isinstance(exc, UnicodeDecodeError):
        return f"input is not UTF-8 text ({exc.reason} at byte {exc.start})"
    if isinstance(exc, json.JSONDecodeError):
        return f"malformed JSON ({exc.msg} at line {exc.lineno} column {exc.colno})"
    return str(exc)


class GlamdringGroup(click.Group):
    """The ``glamdring`` command group: the one error path of every command. A :class:`GlamdringError`, and any
    file-system, memory, recursion, decoding or malformed-JSON error that reaches the CLI, is printed as one short
    line with exit 2 — no traceback unless ``glamdring --debug`` (or ``GLAMDRING_DEBUG=1``)."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        head = args[: args.index("--")] if "--" in args else args
        if "--debug" in head[1:]:  # ``glamdring run SPEC --debug`` means ``glamdring --debug run SPEC``
            i = head.index("--debug", 1)
            args = ["--debug", *args[:i], *args[i + 1:]]
        try:
            return super().parse_args(ctx, args)
        except click.UsageError as exc:
            usage_error(exc)
            raise

    def invoke(self, ctx: click.Context) -> Any:

        one_line_warnings()
        try:
            return super().invoke(ctx)
        except click.UsageError as exc:  # a bad option or argument: one line, like every other bad input
            usage_error(exc)
        except click.ClickException as exc:
            fail(GlamdringError(exc.format_message()), exc.exit_code)
        except GlamdringError as exc:
            if debugging():
                raise
            fail(exc)
        except (OSError, RecursionError, MemoryError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            if debugging():
                raise
            fail(GlamdringError(describe_os_error(exc)))


def usage_error(exc: click.UsageError) -> None:
    """Print a click usage error (unknown option, missing argument, bad value) as one line, exit 2; a bad numeric
    option is exactly the API's :class:`~glamdring_core.base.errors.ArgumentError` line."""

    if isinstance(exc, OptionError):
        fail(GlamdringError(exc.message), EXIT_BAD_INPUT)
    where = exc.ctx.command_path if exc.ctx is not None else "glamdring"
    fail(GlamdringError(f"{exc.format_message()} (see `{where} --help`)"), EXIT_BAD_INPUT)


def one_line_warnings() -> None:
    """Show glamdring's own warnings (e.g. a bundle without a manifest) as one ``warning: …`` line on stderr."""


    previous = warnings.showwarning
    if getattr(previous, "_glamdring", False):
        return

    def show(message: Any, category: Any, filename: str, lineno: int, file: Any = None, line: Any = None) -> None:
        if issubclass(category, ManifestWarning):
            click.echo(f"warning: {one_line(message)}", err=True)
        else:
            previous(message, category, filename, lineno, file, line)

    show._glamdring = True  # type: ignore[attr-defined]
    warnings.showwarning = show


def debugging() -> bool:
    """Whether ``glamdring --debug`` (or ``GLAMDRING_DEBUG=1``) asked for tracebacks."""

    ctx = click.get_current_context(silent=True)
    root = ctx.find_root() if ctx else None
    return bool((root and root.obj and root.obj.get("debug")) or os.environ.get(DEBUG_ENV))


def handle_errors(fn: Callable) -> Callable:
    """Decorator: any :class:`GlamdringError` raised by the command becomes a message and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except GlamdringError as exc:
            if debugging():
                raise
            fail(exc)

    return wrapper


def nonempty_path(ctx: click.Context, param: click.Parameter, value: str | None) -> str | None:
    """Click callback for path options: ``--out ""`` would mean the current directory; refuse it (exit 2)."""
    if value is not None and not value.strip():
        raise click.BadParameter("must name a file or directory, not ''")
    return value


def echo_json(obj: Any) -> None:
    """Print one JSON document to stdout (NaN/inf written as null)."""
    click.echo(json.dumps(clean_json(obj), indent=2))


def bundled_spec_names() -> list[str]:
    """Names of the spec files shipped with the package (``glamdring run NAME`` works from any directory)."""

    return sorted(p.name[:-5] for p in resources.files("glamdring_specs").iterdir() if p.name.endswith(".toml"))


def spec_file(ctx: click.Context, param: click.Parameter, value: str | None) -> str | None:
    """Click callback for a SPEC argument: an existing file as given, else the bundled spec of that name
    (``default``, ``payload50``, …); neither is refused naming both (exit 2)."""

    if value is None:
        return None
    nonempty_path(ctx, param, value)
    p = Path(value)
    if p.exists() or p.is_symlink() or p.suffix or len(p.parts) > 1:
        return value
    names = bundled_spec_names()
    if value in names:

        return str(bundled_spec(value))
    raise click.BadParameter(f"{value!r} is neither a spec file nor a bundled spec name ({', '.join(names)}); "
                             "glamdring init SPEC.toml writes a template")


def spec_files(ctx: click.Context, param: click.Parameter, value: tuple[str, ...]) -> tuple[str, ...]:
    """:func:`spec_file` for a SPEC... argument: each spec file or bundled spec name resolved."""
    return tuple(str(spec_file(ctx, param, v)) for v in value)
