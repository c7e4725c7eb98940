"""The numeric option type of every ``glamdring`` command: finite, inside its documented range
(:data:`glamdring_core.base.limits.CLI`), one line otherwise."""

from __future__ import annotations

from typing import Any

import click

from glamdring_core.base.errors import ArgumentError
from glamdring_core.base.limits import CLI, Range


class OptionError(click.BadParameter):
    """A bad numeric option: click's usage error (exit 2 under any click group) whose text is exactly the one line of
    the :class:`~glamdring_core.base.errors.ArgumentError` the API raises for the same value."""

    def format_message(self) -> str:
        return self.message


class Bounded(click.ParamType):
    """A click type for one numeric option: the value must parse as a number, be finite (click's ``FloatRange``
    lets NaN through) and lie inside ``rng``; otherwise :class:`OptionError` (one line
    ``error: --seconds = nan: not a finite number; allowed: a number in [0.5, 600] s``, exit 2)."""

    def __init__(self, rng: Range, option: str) -> None:
        self.rng, self.option = rng, option
        self.name = "integer" if rng.integer else "float"

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return "INTEGER" if self.rng.integer else "FLOAT"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:

        try:
            if isinstance(value, str):
                text = value.strip()
                try:
                    value = int(text) if self.rng.integer and text.lstrip("+-").isdigit() else float(text)
                except ValueError:
                    raise ArgumentError(self.option, text, self.rng.describe(), "not a number") from None
            return self.rng.check(value, self.option)
        except ArgumentError as exc:
            raise OptionError(str(exc), ctx, param) from exc

    def __repr__(self) -> str:
        return f"Bounded({self.rng.describe()})"


def bounded(key: str) -> Bounded:
    """The option type of ``key`` (``"command --option"`` in :data:`glamdring_core.base.limits.CLI`)."""
    return Bounded(CLI[key], key.rsplit(" ", 1)[-1])
