"""Run-directory integrity: the lock, the catalogue content in the fingerprint, nothing written by a refused run,
and validate checking the catalogue as run does."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from glamdring_core.base.atomic_io import LOCK_FILE, RunLock
from glamdring_core.base.errors import GlamdringError
from glamdring_core.spec.loader import bundled_spec
from tests.helpers import exit_matches_status

DEFAULT_CATALOG = Path(__file__).resolve().parents[1] / "catalogs" / "default.toml"


@pytest.mark.timeout(120)  # a run that waited for the lock would wait for ever: the holder never lets go
def test_a_second_run_on_a_locked_directory_exits_2_at_once_naming_the_lock(cli, tmp_path, monkeypatch):
    import fcntl

    flags: list[int] = []  # every flock the run makes: a non-blocking try (LOCK_NB) is what "at once" means
    real_flock = fcntl.flock

    def flock(fd: int, operation: int) -> None:
        flags.append(operation)
        real_flock(fd, operation)

    monkeypatch.setattr(fcntl, "flock", flock)
    out = tmp_path / "R"
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from pathlib import Path; from glamdring_core.base.atomic_io import RunLock\n"
        f"l = RunLock(Path({str(out)!r})); l.__enter__(); print('locked', flush=True); time.sleep(3600)\n")],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        res = cli(["run", str(bundled_spec("default")), "--preset", "smoke", "--out", str(out), "--quiet"])
        assert holder.poll() is None  # refused while the lock was still held: the run did not wait for it
        assert flags and all(op & fcntl.LOCK_NB for op in flags if not op & fcntl.LOCK_UN), flags
        assert res.exit_code == 2 and LOCK_FILE in res.output and str(holder.pid) in res.output
        assert not (out / "spec.resolved.toml").exists()
    finally:
        holder.kill()
        holder.wait()
    with RunLock(out):  # the kernel dropped the dead owner's lock: no stale lock
        pass


def test_lock_is_exclusive_in_process(tmp_path):
    with RunLock(tmp_path):
        with pytest.raises(GlamdringError, match="in use by another run"):
            RunLock(tmp_path).__enter__()


@pytest.mark.timeout(300)
def test_editing_a_catalogue_by_path_refuses_the_resume_and_keeps_the_metadata(cli, tmp_path):
    catalog = tmp_path / "mine.toml"
    catalog.write_text(DEFAULT_CATALOG.read_text())
    spec = tmp_path / "spec.toml"
    spec.write_text(f'[catalog]\nname = "{catalog}"\n[search]\nK = 4\n[training]\npreset = "smoke"\n')
    out = tmp_path / "R"
    res = cli(["run", str(spec), "--out", str(out), "--workers", "1", "--quiet"])
    exit_matches_status(res.exit_code, out)  # the default task at the smoke budget: either answer, told consistently
    before = {n: (out / n).read_bytes() for n in ("spec.resolved.toml", "run_options.json")}
    import re

    catalog.write_text(re.sub(r"(?m)^cost = .*$", "cost = 999.0", DEFAULT_CATALOG.read_text(), count=1))
    res = cli(["run", str(spec), "--out", str(out), "--workers", "1", "--quiet"])
    assert res.exit_code == 2 and str(catalog) in res.output and "catalogue" in res.output
    assert {n: (out / n).read_bytes() for n in before} == before


@pytest.mark.parametrize("text, needle", [
    (None, "not found"),
    ("[[actuators]\nname = 1", "TOML"),
    ("KT0", "kt"),
])
def test_validate_checks_the_catalogue(cli, tmp_path, text, needle):
    catalog = tmp_path / "cat.toml"
    if text == "KT0":
        import re

        catalog.write_text(re.sub(r"(?m)^kt = .*$", "kt = 0.0", DEFAULT_CATALOG.read_text(), count=1))
    elif text is not None:
        catalog.write_text(text)
    spec = tmp_path / "spec.toml"
    spec.write_text(f'[catalog]\nname = "{catalog}"\n')
    res = cli(["validate", str(spec)])
    assert res.exit_code == 2, res.output
    assert needle.lower() in res.output.lower() and "Traceback" not in res.output
