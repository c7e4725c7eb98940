"""A new user's first commands: a spec template, bundled specs by name from any directory, ``run --json``, and a
log that stays small when stderr is not a terminal."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from glamdring_core.base.progress import LineWriter, progress_bar


def _glamdring(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """``glamdring ARGS`` in ``cwd`` as a user types it: a subprocess whose stderr is a pipe (not a terminal)."""
    env = {k: v for k, v in os.environ.items() if k != "GLAMDRING_DEBUG"}
    return subprocess.run([sys.executable, "-m", "glamdring_core.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)


def test_init_writes_a_spec_that_validates(cli, tmp_path):
    target = tmp_path / "S.toml"
    res = cli(["init", str(target)])
    assert res.exit_code == 0, res.output
    text = target.read_text()
    assert text.startswith("# A glamdring spec") and "[task]" in text and "v_min" in text
    assert cli(["validate", str(target)]).exit_code == 0
    again = cli(["init", str(target)])
    assert again.exit_code == 2 and "--force" in again.output
    assert cli(["init", str(target), "--force", "--from", "payload50"]).exit_code == 0
    assert "payload" in target.read_text()
    bad = cli(["init", str(tmp_path / "T.toml"), "--from", "nosuch"])
    assert bad.exit_code == 2 and "default" in bad.output


def test_unknown_spec_name_lists_the_bundled_ones(cli):
    res = cli(["validate", "nosuch"])
    assert res.exit_code == 2
    assert "nosuch" in res.output and "default" in res.output and "payload50" in res.output


def test_run_a_bundled_spec_by_name_with_json_and_a_small_log(tmp_path):
    """``glamdring run default --preset smoke --out D --json`` from a directory without ``specs/``: one JSON
    object on stdout; the progress on stderr (a pipe) is whole lines, no carriage-return frames."""
    assert not (tmp_path / "specs").exists()
    proc = _glamdring(["run", "default", "--preset", "smoke", "--out", "D", "--json", "--workers", "1"], tmp_path)
    assert proc.returncode in (0, 3), proc.stderr[-2000:]
    out = json.loads(proc.stdout)  # the whole of stdout is one JSON document
    assert {"status", "design", "metrics", "result"} <= set(out)
    result = json.loads(Path(out["result"]).read_text())
    assert out["status"] == result["status"] and out["metrics"] == result["metrics"]
    assert (proc.returncode == 0) == (out["status"] == "feasible")
    assert Path(out["result"]).resolve() == (tmp_path / "D" / "result.json").resolve()
    assert all(Path(p).is_file() for p in out["files"].values())
    assert "\r" not in proc.stderr
    assert len(proc.stderr.encode()) < 50_000


def test_progress_in_a_log_is_a_line_now_and_then(monkeypatch, capsys):
    import glamdring_core.base.progress as progress

    monkeypatch.setattr(progress, "is_terminal", lambda stream=None: False)
    bar = progress_bar(total=1000, desc="group 0", unit="step")
    for i in range(1000):
        bar.update(1)
        bar.set_postfix_str(f"v={i}")
        bar.refresh()
    bar.close()
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert "\r" not in err and 1 <= len(lines) <= 4  # the first state, the last, nothing per update
    assert "1000/1000" in lines[-1]


@pytest.mark.parametrize("text", ["\rgroup 0: 5%\rgroup 0: 6%", "\x1b[A\rgroup 1: 7%\n"])
def test_line_writer_turns_frames_into_lines(text):
    class Sink:
        def __init__(self) -> None:
            self.parts: list[str] = []

        def write(self, s: str) -> None:
            self.parts.append(s)

        def flush(self) -> None:
            pass

    sink = Sink()
    LineWriter(sink).write(text)  # type: ignore[arg-type]
    joined = "".join(sink.parts)
    assert "\r" not in joined and "\x1b" not in joined and joined.endswith("\n")


def test_every_option_has_help():
    import click

    from glamdring_core.cli import main

    missing = []

    def walk(cmd: click.Command, path: list[str]) -> None:
        if isinstance(cmd, click.Group):
            for name, sub in cmd.commands.items():
                walk(sub, [*path, name])
            return
        missing.extend(f"{' '.join(path)} {p.opts[0]}" for p in cmd.params
                       if isinstance(p, click.Option) and not p.hidden and not p.help)

    walk(main, ["glamdring"])
    assert not missing, missing


def test_debug_is_accepted_after_the_subcommand(cli):
    assert cli(["validate", "default", "--debug"]).exit_code == 0


def test_unknown_simulator_gets_a_did_you_mean(cli, feasible_bundle):
    res = cli(["evaluate", str(feasible_bundle), "--backend", "mujco"])
    assert res.exit_code == 2
    assert "did you mean 'mujoco'" in res.output and "pybullet" in res.output


def test_model_outside_the_admissible_box_says_so(cli, tmp_path):
    out = tmp_path / "m.xml"
    res = cli(["model", "default", "--upper", "0.9", "--lower", "0.3", "--out", str(out)])
    assert res.exit_code == 0 and out.is_file()
    assert "not admissible" in res.output and "l_upper = 0.9 m is outside" in res.output
    inside = cli(["model", "default", "--upper", "0.3", "--lower", "0.3", "--out", str(out)])
    assert inside.exit_code == 0 and "not admissible" not in inside.output


def test_a_refused_resume_says_what_changed(tmp_path):
    import attrs

    from glamdring_core.base.errors import GlamdringError
    from glamdring_core.spec.fingerprint import check_run_dir
    from glamdring_core.spec.loader import bundled_spec, load_spec

    spec = load_spec(bundled_spec("default"))
    check_run_dir(tmp_path, spec, "mujoco")
    check_run_dir(tmp_path, spec, "mujoco")  # the same run resumes
    other = attrs.evolve(spec, task=attrs.evolve(spec.task, p_max=40.0))
    with pytest.raises(GlamdringError) as err:
        check_run_dir(tmp_path, other, "pybullet")
    assert "spec.task.p_max 100.0 → 40.0" in str(err.value) and "backend mujoco → pybullet" in str(err.value)


def test_json_on_model_and_catalog_plot(cli, tmp_path):
    res = cli(["model", "default", "--upper", "0.3", "--lower", "0.3", "--out", str(tmp_path / "m.xml"), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert data["admissible"] is True and data["total_mass"] > 0 and Path(data["file"]).is_file()
    res = cli(["catalog", "plot", "--out", str(tmp_path / "c.png"), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert Path(data["plot"]).is_file() and len(data["actuators"]) == 11


def test_evaluate_runtime_option_and_its_old_name(cli, feasible_bundle):
    new = cli(["evaluate", str(feasible_bundle), "--runtime", "torch", "--seconds", "0.5", "--json"])
    old = cli(["evaluate", str(feasible_bundle), "--policy", "torch", "--seconds", "0.5", "--json"])
    assert new.exit_code == old.exit_code == 0
    assert json.loads(new.output)["metrics"] == json.loads(old.output)["metrics"]


def test_cpg_trace_takes_upper_and_lower_like_every_command(cli):
    new = cli(["cpg", "trace", "--upper", "0.3", "--lower", "0.25", "--seconds", "0.3", "--json"])
    old = cli(["cpg", "trace", "--l-upper", "0.3", "--l-lower", "0.25", "--seconds", "0.3", "--json"])
    assert new.exit_code == old.exit_code == 0
    assert json.loads(new.output) == json.loads(old.output)
    assert "--l-upper" not in cli(["cpg", "trace", "--help"]).output
