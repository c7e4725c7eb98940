"""Reading input files defensively: size- and type-checked before a byte is read, and short error texts.

Used for every file a user hands glamdring (spec, catalogue, operating points) and every file read back from a run
directory; it depends on nothing else in glamdring, so any module may use it.
"""

from __future__ import annotations

import errno
import os
import stat

#: Largest input file (spec, catalogue, actuator table) glamdring reads (bytes); real ones are a few kB.
MAX_INPUT_BYTES = 16 * 1024 * 1024


def read_limited(path: str | os.PathLike, limit: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes; a directory, a device (``/dev/zero``), a FIFO or a
    larger file raises :class:`OSError` (``strerror`` says which) before anything is read."""

    if "\x00" in os.fspath(path):  # os.stat would raise ValueError("embedded null byte")
        raise OSError(errno.EINVAL, "the path holds a NUL byte", repr(os.fspath(path))[1:-1])
    st = os.stat(path)
    if stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(errno.EISDIR, "is a directory", str(path))
    if not stat.S_ISREG(st.st_mode):
        raise OSError(errno.EINVAL, "not a regular file", str(path))
    if st.st_size > limit:
        raise OSError(errno.EFBIG, f"larger than {limit} bytes", str(path))
    with open(path, "rb") as fh:
        return fh.read(limit + 1)[:limit]


def short(text: str, limit: int = 300) -> str:
    """``text`` cut to ``limit`` characters (with "…"), for one-line error messages."""
    text = str(text)
    return text if len(text) <= limit else text[: limit - 1] + "…"
