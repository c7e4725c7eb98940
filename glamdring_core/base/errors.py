"""Domain errors. The CLI turns every :class:`GlamdringError` into a clean message (exit code 2).

A :class:`FieldError` always names the file, the field (``table.key``), the offending value and what is
allowed, so a user can fix the input without reading a traceback.
"""

from __future__ import annotations

import difflib
from typing import Any


class GlamdringError(Exception):
    """Base class of every error glamdring reports to the user as a message, not a traceback. The message is one
    line (whitespace runs, newlines included, fold to one space), the line the CLI prints after ``error:``."""

    def __init__(self, *args: Any) -> None:
        if len(args) == 1 and isinstance(args[0], str):
            args = (printable(" ".join(args[0].split())),)
        super().__init__(*args)


def printable(text: str) -> str:
    """``text`` with control characters (a NUL byte in a path, an escape sequence) written as escapes, so an error
    line never carries them to the terminal."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class FieldError(GlamdringError):
    """A bad value in an input file.

    :param file: the file the value came from (or ``"<cli>"`` / ``"<spec>"`` for values not from a file).
    :param field: dotted field name, e.g. ``task.v_min`` or ``actuators[3].gear_ratio``.
    :param value: the offending value (``None`` when the field is missing).
    :param allowed: what would have been accepted, e.g. ``"a number in [0, 10] m/s"``.
    :param problem: a short description of what is wrong (default ``"invalid value"``).
    """

    def __init__(self, file: str, field: str, value: Any, allowed: str, problem: str = "invalid value") -> None:
        self.file = str(file)
        self.field = field
        self.value = value
        self.allowed = allowed
        self.problem = problem
        super().__init__(f"{_cut(self.file, 240)}: {_cut(field)} = {_cut(repr(value))}: {problem}; allowed: {_cut(allowed)}")


def _cut(text: str, limit: int = 120) -> str:
    """One field of an error message, at most ``limit`` characters (a 20k-key table stays one short line)."""
    text = str(text).replace("\n", " ")
    return text if len(text) <= limit else text[: limit - 1] + "…"


class SpecError(FieldError):
    """A bad synthesis specification (spec TOML file or CLI override)."""


class CatalogError(FieldError):
    """A bad actuator catalogue file."""


class PluginError(GlamdringError):
    """A plugin problem: duplicate registration, unknown name, misspelled hook."""


class UnknownPluginError(PluginError):
    """A name that no plugin registered; the message lists the available names."""

    def __init__(self, kind: str, name: str, available: list[str]) -> None:

        self.kind, self.name, self.available = kind, name, available
        avail = ", ".join(sorted(available)) or "(none)"
        close = difflib.get_close_matches(str(name), list(available), n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        super().__init__(f"unknown {kind} {name!r}{hint}; available: {avail}")


class DuplicatePluginError(PluginError):
    """Two plugins registered the same name for one kind; the message names both plugins."""

    def __init__(self, kind: str, name: str, first: str, second: str) -> None:
        self.kind, self.name, self.first, self.second = kind, name, first, second
        super().__init__(
            f"duplicate {kind} name {name!r}: registered by plugin {first!r} and by plugin {second!r}"
        )


class BundleError(GlamdringError):
    """A missing, corrupt or unsafe file in a run directory or result bundle (the message names the file)."""


class ArgumentError(GlamdringError, ValueError):
    """A bad command-line option or API argument (also a :class:`ValueError`, what Python callers expect of a bad
    argument): the message names the option or argument, the value and what is allowed, the same line the CLI
    prints."""

    def __init__(self, name: str, value: Any, allowed: str, problem: str = "invalid value") -> None:
        self.name, self.value, self.allowed, self.problem = name, value, allowed, problem
        super().__init__(f"{_cut(name)} = {_cut(repr(value))}: {problem}; allowed: {_cut(allowed)}")
