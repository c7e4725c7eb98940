"""The run directory: JSON files written atomically with NaN → null, read with clear errors, and the fingerprint
that refuses to resume a different run into the same ``--out``.

Every module that reads or writes a run directory's JSON goes through :func:`write_json` and :func:`read_json`;
the CLI's ``--json`` output uses the same :func:`clean_json`.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import math
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from glamdring_core.base.errors import BundleError, GlamdringError
from glamdring_core.base.inputs import short
from glamdring_core.base.schemas import check

if TYPE_CHECKING:
    pass


def clean_json(obj: Any) -> Any:
    """``obj`` as plain JSON data: numpy arrays and scalars to lists and numbers, tuples to lists, keys to strings,
    NaN and ±inf to None (JSON has no NaN; ``null`` reads back as "undefined")."""
    if isinstance(obj, dict):
        return {str(k): clean_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean_json(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return clean_json(obj.tolist())
    if isinstance(obj, np.generic):
        return clean_json(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def refuse_nul(path: str | Path, what: str = "path") -> None:
    """A path holding a NUL byte cannot name a file (the OS would raise ``ValueError``): :class:`BundleError`."""
    if "\x00" in str(path):
        raise BundleError(f"{str(path)!r}: the {what} holds a NUL byte")


def refuse_special(path: Path) -> None:
    """An existing write target that is not a regular file (a FIFO, device, socket or directory) would be replaced
    by the rename (``--out /dev/null`` as root would replace the system's /dev/null): :class:`BundleError`."""

    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    if not stat.S_ISREG(st.st_mode) and not stat.S_ISLNK(st.st_mode):
        kind = ("a directory" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode)
                else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
                else "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        raise BundleError(f"{path}: exists and is {kind}; glamdring only replaces regular files (choose another "
                          "path)")


def _refuse_link(path: Path) -> None:
    """A write target or its folder that is a symlink would send the write elsewhere: refuse it."""
    for p in (path, path.parent):
        if p.is_symlink():
            raise BundleError(f"{p}: is a symbolic link; glamdring never writes through links (remove it)")


def _file_mode() -> int:
    """The mode a plain ``open(…, "w")`` would give a new file: 0666 less the process umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """``with atomic_path(p) as tmp: write(tmp)``: the writer fills a fresh temp file in ``p``'s folder (created
    with O_EXCL, so a planted link cannot redirect it), which is renamed onto ``p`` only when the block succeeds. A
    kill never leaves a half-written ``p``, and ``p`` being a symlink (or inside a symlinked folder) is refused
    (:class:`BundleError`), so no write escapes through a link. The temp name keeps ``p``'s suffix, so writers that
    pick a format from it (matplotlib, imageio) still work."""
    refuse_nul(path)
    path = Path(path)
    refuse_special(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _refuse_link(path)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix or ".tmp")
    os.fchmod(fd, _file_mode())  # mkstemp makes 0600; a bundle's files get the usual umask-based mode
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        _refuse_link(path)
        refuse_special(path)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically, never through a link (see :func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: Path, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically, never through a link (see :func:`atomic_path`)."""
    write_bytes(path, text.encode("utf-8"))


def write_json(path: Path, data: Any) -> None:
    """Write JSON atomically (temp file in the same directory + rename) so a kill never leaves a half-written file;
    never through a link."""
    write_text(path, json.dumps(clean_json(data), indent=2))


def refuse_symlinks(root: Path) -> None:
    """Refuse a run directory that contains a symbolic link anywhere inside it (:class:`BundleError` naming it):
    reads and writes through a link would leave the directory."""
    root = Path(root)
    if root.is_symlink():
        raise BundleError(f"{root}: the run directory is a symbolic link; use the real path")
    if not root.is_dir():
        return
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            if p.is_symlink():
                raise BundleError(f"{p}: symbolic link inside the run directory; glamdring never reads or writes "
                                  "through links (remove it)")


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number (glamdring writes null for undefined values)")


#: Largest JSON file a run directory may hold (bytes): a policy's metadata or a K = 1024 result is far below it;
#: anything larger (or a device such as /dev/zero behind a name) is refused before it is read.
MAX_JSON_BYTES = 256 * 1024 * 1024


def regular_stat(path: Path) -> os.stat_result:
    """``path``'s stat, refusing a symbolic link or a missing file (:class:`BundleError` naming it); the caller
    checks the file type and size it needs."""
    if path.is_symlink():
        raise BundleError(f"{path}: is a symbolic link; glamdring never reads through links (remove it)")
    try:
        return path.stat()
    except FileNotFoundError:
        raise BundleError(f"{path}: missing") from None


def read_json(path: Path, schema: dict[str, Any] | None = None) -> Any:
    """Read a JSON file of a run directory, shape-checked against ``schema`` (a JSON Schema, see
    :mod:`glamdring_core.base.schemas`) when given. A missing, linked, non-regular, oversized, corrupt, truncated,
    too deeply nested or wrongly shaped file raises :class:`BundleError` naming it."""
    refuse_nul(path)
    path = Path(path)
    if path.is_symlink():
        raise BundleError(f"{path}: is a symbolic link; glamdring never reads through links (remove it)")
    try:
        st = path.stat()
    except FileNotFoundError:
        raise BundleError(f"{path}: missing") from None
    except OSError as exc:
        raise BundleError(f"{path}: cannot read ({exc.strerror})") from None

    if not stat.S_ISREG(st.st_mode):
        raise BundleError(f"{path}: not a regular file")
    if st.st_size > MAX_JSON_BYTES:
        raise BundleError(f"{path}: {st.st_size} bytes, larger than any glamdring file ({MAX_JSON_BYTES} bytes)")
    try:
        data = json.loads(path.read_bytes().decode("utf-8"), parse_constant=_no_constant)
    except OSError as exc:
        raise BundleError(f"{path}: cannot read ({exc.strerror})") from None
    except (ValueError, RecursionError) as exc:  # JSONDecodeError, UnicodeDecodeError, NaN/Infinity
        why = "nested too deeply" if isinstance(exc, RecursionError) else short(str(exc), 120)
        raise BundleError(f"{path}: corrupt or truncated JSON ({why}); delete it to recompute that stage") from None
    if schema is not None:

        check(data, schema, path)
    return data


def check_out_path(out: str | Path) -> Path:
    """A usable ``--out``: not empty, not a file, not a symbolic link, and with no link inside it
    (:class:`BundleError` otherwise)."""
    if not str(out).strip():
        raise BundleError("--out '': must name a run directory")
    refuse_nul(out, "--out")
    p = Path(out)
    if p.exists() and not p.is_dir():
        raise BundleError(f"{p}: --out must be a directory, not a file")
    refuse_symlinks(p)
    return p


#: Name of the lock file that marks a run directory as in use.
LOCK_FILE = ".lock"


class RunLock:
    """An exclusive lock on a run directory for the life of a run (``with RunLock(out): …``).

    ``fcntl.flock`` on ``DIR/.lock``, which holds the owner's pid: a second run on the same directory fails at once
    with a :class:`GlamdringError` naming the lock and its owner; the kernel drops the lock when the owner exits or
    is killed, so a stale lock file never blocks a rerun.
    """

    def __init__(self, out: Path) -> None:
        self.path = Path(out) / LOCK_FILE
        self._fh: Any = None

    def __enter__(self) -> RunLock:

        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:  # O_NOFOLLOW: a planted link named .lock cannot make the pid land outside the run directory
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
        except OSError as exc:
            raise BundleError(f"{self.path}: cannot open the run lock ({exc.strerror}; a link or not a file?)") from None
        fh = os.fdopen(fd, "r+")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            owner = fh.read().strip() or "unknown"
            fh.close()
            raise GlamdringError(f"{self.path}: this run directory is in use by another run (pid {owner}); wait for "
                                 "it to finish or use another --out") from None
        fh.seek(0)
        fh.truncate()
        fh.write(str(os.getpid()))
        fh.flush()
        self._fh = fh
        return self

    def __exit__(self, *exc: object) -> None:

        if self._fh is not None:
            fcntl.flock(self._fh.fileno(), fcntl.LOCK_UN)
            self._fh.close()
            self._fh = None
