"""Progress bars that fit where they go: live tqdm bars on a terminal, a plain line now and then in a log.

On a terminal (stderr is a TTY) a bar redraws in place. Written to a file or a pipe (a log, CI), every redraw of
a tqdm bar would be another carriage-return frame — a 9-minute synthesis wrote 0.8 MB of them — so there a bar
prints one newline-terminated line at most every :data:`LOG_INTERVAL_S` seconds, and its last state when it closes.
"""

from __future__ import annotations

import re
import sys
from typing import Any, TextIO

from tqdm.auto import tqdm

#: Seconds between two lines of one bar when stderr is not a terminal (a quick run: tens of lines per bar).
LOG_INTERVAL_S = 30.0

_CURSOR = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


class LineWriter:
    """A text stream for tqdm that turns its carriage-return frames into whole lines (cursor moves dropped)."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream

    def write(self, text: str) -> int:
        for frame in _CURSOR.sub("", text).replace("\r", "\n").split("\n"):
            if frame.strip():
                self.stream.write(frame.rstrip() + "\n")
        return len(text)

    def flush(self) -> None:
        self.stream.flush()


def is_terminal(stream: TextIO | None = None) -> bool:
    """Whether ``stream`` (default stderr) is an interactive terminal."""
    s = sys.stderr if stream is None else stream
    try:
        return bool(s.isatty())
    except (AttributeError, ValueError):
        return False


def progress_bar(**kwargs: Any):
    """A ``tqdm`` bar (same arguments) on stderr: live on a terminal, else a line every :data:`LOG_INTERVAL_S` s."""

    if is_terminal():
        return tqdm(**kwargs)

    class LogBar(tqdm):
        """A bar whose postfix changes and explicit refreshes wait for the next line instead of forcing one."""

        def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
            super().set_postfix_str(s, refresh=False)

        def set_postfix(self, ordered_dict=None, refresh: bool = True, **kw: Any) -> None:
            super().set_postfix(ordered_dict, refresh=False, **kw)

        def refresh(self, nolock: bool = False, lock_args=None):
            last = getattr(self, "last_print_t", None)
            if last is not None and self._time() - last < LOG_INTERVAL_S and self.n < (self.total or float("inf")):
                return None
            return super().refresh(nolock=nolock, lock_args=lock_args)

    kwargs.update(file=LineWriter(sys.stderr), mininterval=LOG_INTERVAL_S, maxinterval=LOG_INTERVAL_S,
                  dynamic_ncols=False, ncols=100, position=None)
    return LogBar(**kwargs)
