"""The bundle manifest and the content checks of bundle and prior artefacts (docs/reliability.md § bundle manifest),
the bounded numeric options and API arguments, and the path rules (one plain test per known bad case; the fuzz
tests are in tests/test_fuzz_artefacts.py)."""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from glamdring_core.base.errors import ArgumentError, BundleError, GlamdringError
from glamdring_core.bundle.manifest import MANIFEST_FILE, ManifestError, ManifestWarning
from glamdring_core.cli import main

REPO = Path(__file__).resolve().parents[1]
SPEC = str(REPO / "specs" / "default.toml")


def run_cli(args: list[str]) -> tuple[int, str]:
    res = CliRunner().invoke(main, args, catch_exceptions=False)
    return res.exit_code, res.stderr


def assert_one_line_error(code: int, err: str, *needles: str) -> str:
    assert code == 2, err
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1 and len(lines[0]) <= 420, err
    assert "Traceback" not in err and "Usage:" not in err, err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


@pytest.fixture
def bundle(feasible_bundle, tmp_path) -> Path:
    d = tmp_path / "bundle"
    shutil.copytree(feasible_bundle, d)
    return d


@pytest.fixture
def legacy(bundle) -> Path:
    """A bundle as written before manifests: content checks only."""
    (bundle / MANIFEST_FILE).unlink()
    return bundle


@pytest.fixture
def prior(tmp_path) -> Path:
    from glamdring_core.training.prior import shipped_prior_dir

    d = tmp_path / "prior"
    shutil.copytree(shipped_prior_dir(), d)
    return d


def flip_byte(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))


# ------------------------------------------------------------------------------------------------------------------
# the manifest
# ------------------------------------------------------------------------------------------------------------------


def test_a_run_writes_a_manifest_of_every_artefact(feasible_bundle):
    doc = json.loads((feasible_bundle / MANIFEST_FILE).read_text())
    paths = {e["path"] for e in doc["files"]}
    for name in ("result.json", "robot.xml", "robot.urdf", "policy.onnx", "policy.safetensors", "policy.json",
                 "policy.zip", "groups/g00/policy.safetensors", "groups/g00/policy.json"):
        assert name in paths, name
    for e in doc["files"]:
        data = (feasible_bundle / e["path"]).read_bytes()
        assert e["size"] == len(data) and e["sha256"] == hashlib.sha256(data).hexdigest()
    assert len(doc["layout"]["joints"]) == 12 and doc["layout"]["obs_dim"] > 0
    assert doc["prior"] is None or doc["prior"]["files"]
    code, _ = run_cli(["manifest", str(feasible_bundle)])
    assert code == 0


@pytest.mark.timeout(60, func_only=True)  # every reader refuses before it simulates or renders anything
@pytest.mark.parametrize("name", ["policy.onnx", "robot.xml", "result.json", "policy.safetensors"])
def test_one_changed_byte_is_refused_by_every_reader(bundle, tmp_path, name):
    from glamdring_core.bundle.deploy import Controller
    from glamdring_core.gym_env import CPGQuadrupedEnv

    flip_byte(bundle / name)
    for cmd in (["evaluate", str(bundle)], ["render", str(bundle), "--out", str(tmp_path / "g.gif")],
                ["report", str(bundle)], ["manifest", str(bundle)]):
        assert_one_line_error(*run_cli(cmd), name, "changed")
    assert not (tmp_path / "g.gif").exists()
    for fn in (Controller.from_bundle, CPGQuadrupedEnv.from_bundle):
        with pytest.raises(ManifestError, match=re.escape(name)):
            fn(bundle)


def test_missing_and_unlisted_artefacts_are_refused(bundle):
    (bundle / "policy.onnx").unlink()
    assert_one_line_error(*run_cli(["evaluate", str(bundle)]), "policy.onnx", "missing")
    shutil.copy(bundle / "policy.json", bundle / "policy.json.bak")
    (bundle / "groups" / "g07").mkdir()
    (bundle / "groups" / "g07" / "policy.json").write_text("{}")
    assert_one_line_error(*run_cli(["manifest", str(bundle), "--json"]), "not listed")


def test_a_bad_manifest_is_one_line(bundle):
    for text in ("[]", '{"format": "glamdring-manifest", "version": 1, "files": [{"path": "../x", "size": 1, '
                       '"sha256": "' + "0" * 64 + '"}]}', "{not json"):
        (bundle / MANIFEST_FILE).write_text(text)
        assert_one_line_error(*run_cli(["evaluate", str(bundle)]), MANIFEST_FILE)


@pytest.mark.timeout(120)
def test_a_bundle_without_manifest_is_read_with_a_warning(legacy):
    res = CliRunner().invoke(main, ["evaluate", str(legacy), "--seconds", "0.5", "--json"], catch_exceptions=False)
    assert res.exit_code == 0, res.stderr
    warnings = [ln for ln in res.stderr.splitlines() if ln.startswith("warning:")]
    assert len(warnings) == 1 and MANIFEST_FILE in warnings[0]
    assert_one_line_error(*run_cli(["manifest", str(legacy)]), MANIFEST_FILE)


def test_resign_records_an_intended_edit_but_never_a_bad_file(bundle):
    flip_byte(bundle / "report.md")  # not an artefact: no effect
    text = (bundle / "robot.xml").read_text()
    (bundle / "robot.xml").write_text(text.replace("<worldbody>", "<worldbody>\n<!-- my edit -->"))
    assert run_cli(["manifest", str(bundle)])[0] == 2
    assert run_cli(["manifest", str(bundle), "--update"])[0] == 0
    assert run_cli(["manifest", str(bundle)])[0] == 0
    (bundle / "robot.xml").write_text(text.replace("<worldbody>", '<include file="/etc/passwd"/><worldbody>'))
    assert_one_line_error(*run_cli(["manifest", str(bundle), "--update"]), "robot.xml", "include")


# ------------------------------------------------------------------------------------------------------------------
# content checks: what a re-signed or manifest-less bundle can still not do
# ------------------------------------------------------------------------------------------------------------------


def _foreign_onnx(path: Path) -> None:
    import torch

    torch.onnx.export(torch.nn.Linear(10, 3), (torch.zeros(1, 10),), str(path), input_names=["obs"],
                      output_names=["action"], dynamic_axes={"obs": {0: "b"}, "action": {0: "b"}}, dynamo=False)


def _replace(path: Path, old: str, new: str) -> None:
    path.write_text(path.read_text().replace(old, new))


CONTENT_TAMPERS = {
    "truncated onnx": ("policy.onnx", lambda p: p.write_bytes(p.read_bytes()[:1000]), "not a valid ONNX"),
    "random onnx": ("policy.onnx", lambda p: p.write_bytes(os.urandom(4096)), "not a valid ONNX"),
    "foreign onnx": ("policy.onnx", _foreign_onnx, "shape"),
    "include": ("robot.xml", lambda p: _replace(p, "<worldbody>", '<include file="/etc/passwd"/><worldbody>'),
                "include"),
    "outside mesh": ("robot.xml", lambda p: _replace(p, "<worldbody>", '<asset><mesh name="m" file="/x.stl"/>'
                                                                       "</asset><worldbody>"), "file"),
    "other robot": ("robot.xml", lambda p: p.write_text('<mujoco><worldbody><body><freejoint/><joint name="a"/>'
                                                        '<geom size="0.1"/></body></worldbody></mujoco>'), "joints"),
    "truncated xml": ("robot.xml", lambda p: p.write_bytes(p.read_bytes()[:500]), "XML"),
    "entity": ("robot.xml", lambda p: p.write_text('<!DOCTYPE m [<!ENTITY x "y">]><mujoco/>'), "ENTITY"),
    "urdf mesh": ("robot.urdf", lambda p: _replace(p, "</robot>", '<link name="z"><visual><geometry><mesh '
                                                                  'filename="/etc/passwd"/></geometry></visual>'
                                                                  "</link></robot>"), "file"),
}


@pytest.mark.timeout(60, func_only=True)  # every reader refuses before it simulates or renders anything
@pytest.mark.parametrize("case", list(CONTENT_TAMPERS))
def test_content_checks_refuse_what_glamdring_never_writes(legacy, tmp_path, case):
    from glamdring_core.bundle.deploy import Controller

    name, edit, needle = CONTENT_TAMPERS[case]
    edit(legacy / name)
    assert_one_line_error(*run_cli(["evaluate", str(legacy), "--seconds", "0.5"]), name, needle)
    assert_one_line_error(*run_cli(["render", str(legacy), "--out", str(tmp_path / "g.gif")]), name, needle)
    assert_one_line_error(*run_cli(["manifest", str(legacy), "--update"]), name, needle)
    with pytest.raises(BundleError, match=re.escape(name)):
        Controller.from_bundle(legacy)
    assert not (legacy / MANIFEST_FILE).exists()


def test_rollout_checks_the_robot_file_it_is_given(feasible_bundle, tmp_path):
    from glamdring_core.bundle.deploy import Controller

    ctrl = Controller.from_bundle(feasible_bundle)
    bad = tmp_path / "robot.xml"
    bad.write_text((feasible_bundle / "robot.xml").read_text().replace("<worldbody>", '<include file="/etc/passwd"/>'
                                                                                      "<worldbody>"))
    with pytest.raises(BundleError, match="include"):
        ctrl.rollout(bad, seconds=0.1)


# ------------------------------------------------------------------------------------------------------------------
# priors and checkpoints
# ------------------------------------------------------------------------------------------------------------------


def test_the_shipped_prior_matches_its_manifest():
    from glamdring_core.bundle.manifest import check_all
    from glamdring_core.training.prior import load_prior, shipped_prior_dir

    assert set(check_all(shipped_prior_dir())) == {"prior.json", "policy.json", "policy.safetensors"}
    load_prior(shipped_prior_dir())


def _edit(path: Path, fn) -> None:
    data = json.loads(path.read_text())
    fn(data)
    path.write_text(json.dumps(data))


PRIOR_TAMPERS = {
    "steps many": ("prior.json", lambda d: d.__setitem__("steps", "many"), "steps"),
    "steps null": ("prior.json", lambda d: d.__setitem__("steps", None), "steps"),
    "bogus action mode": ("prior.json", lambda d: d["ranges"].__setitem__("action_mode", "bogus"), "action_mode"),
    "empty": ("prior.json", lambda d: d.clear(), "ranges"),
    "reversed box": ("prior.json", lambda d: d["ranges"].__setitem__("upper", [0.4, 0.1]), "upper"),
    "net_arch": ("prior.json", lambda d: d["ranges"].__setitem__("net_arch", [7]), "net_arch"),
}


@pytest.mark.parametrize("signed", [True, False])
@pytest.mark.parametrize("case", list(PRIOR_TAMPERS))
def test_tampered_priors_are_refused_by_init_and_map(prior, tmp_path, case, signed):
    from glamdring_core.training.prior import load_prior

    name, fn, needle = PRIOR_TAMPERS[case]
    _edit(prior / name, fn)
    if not signed:
        (prior / MANIFEST_FILE).unlink()
    with pytest.raises(BundleError, match=re.escape(name)):
        load_prior(prior)
    needles = (name, "changed") if signed else (name, needle)
    assert_one_line_error(*run_cli(["map", SPEC, "--policy", str(prior), "--grid", "2", "--out",
                                    str(tmp_path / "map")]), *needles)
    assert not (tmp_path / "map").exists()


def test_nan_weights_are_refused(prior):
    from safetensors.torch import load_file, save_file

    from glamdring_core.training.prior import load_prior

    state = load_file(str(prior / "policy.safetensors"))
    state[next(iter(state))].view(-1)[0] = math.nan
    save_file(state, str(prior / "policy.safetensors"))
    (prior / MANIFEST_FILE).unlink()
    with pytest.warns(ManifestWarning, match=MANIFEST_FILE), pytest.raises(BundleError, match="NaN"):
        load_prior(prior)


def _resumable(tmp_path: Path, prior: Path, checkpoint_edit) -> Path:
    """A pretrain --out that holds only a checkpoint (the shipped prior's weights) with ``checkpoint_edit``."""
    from glamdring_core.base.atomic_io import clean_json
    from glamdring_core.training.prior import prior_spec

    out = tmp_path / "pre"
    out.mkdir()
    (out / "pretrain.json").write_text(json.dumps(clean_json({"steps": 8192, "seed": 0,
                                                              "spec": prior_spec().to_dict()["training"]})))
    shutil.copy(prior / "policy.safetensors", out / "checkpoint.safetensors")
    meta = json.loads((prior / "policy.json").read_text())
    checkpoint_edit(meta)
    (out / "checkpoint.json").write_text(json.dumps(meta))
    return out


@pytest.mark.parametrize("edit,needle", [
    (lambda m: m.__setitem__("num_timesteps", 10**12), "num_timesteps"),
    (lambda m: m.__setitem__("num_timesteps", 10**6), "num_timesteps"),
    (lambda m: m.__setitem__("return_rms", {"mean": "x", "var": 1.0, "count": 1.0}), "return_rms"),
    (lambda m: m.__setitem__("action_mode", "bogus"), "action_mode"),
])
def test_pretrain_resume_refuses_a_bad_checkpoint(prior, tmp_path, edit, needle):
    out = _resumable(tmp_path, prior, edit)
    assert_one_line_error(*run_cli(["pretrain", "--out", str(out), "--steps", "8192", "--quiet", "--coverage-grid",
                                    "0"]), "checkpoint.json", needle)


def test_pretrain_resume_refuses_an_empty_prior_json(prior, tmp_path):
    out = _resumable(tmp_path, prior, lambda m: None)
    (out / "prior.json").write_text("{}")
    assert_one_line_error(*run_cli(["pretrain", "--out", str(out), "--steps", "8192", "--quiet"]), "prior.json")


# ------------------------------------------------------------------------------------------------------------------
# numeric options, API arguments, usage errors
# ------------------------------------------------------------------------------------------------------------------

NUMERIC_CASES = [
    (["model", SPEC, "--upper", "1e200", "--lower", "0.3"], "--upper"),
    (["model", SPEC, "--upper", "0.3", "--lower", "-1e200"], "--lower"),
    (["crosscheck", SPEC, "--upper", "0.3", "--lower", "1e200"], "--lower"),
    (["crosscheck", SPEC, "--upper", "0.3", "--lower", "0.3", "--seconds", "0"], "--seconds"),
    (["crosscheck", SPEC, "--upper", "0.3", "--lower", "0.3", "--seconds", "nan"], "--seconds"),
    (["crosscheck", SPEC, "--upper", "0.3", "--lower", "0.3", "--seconds", "-1"], "--seconds"),
    (["crosscheck", SPEC, "--upper", "0.3", "--lower", "0.3", "--seconds", "1e9"], "--seconds"),
    (["cpg", "trace", "--upper", "1e200"], "--upper"),
    (["cpg", "trace", "--seed", "-1"], "--seed"),
    (["cpg", "trace", "--seconds", "inf"], "--seconds"),
    (["cpg", "trace", "--every", "0"], "--every"),
    (["cpg", "trace", "--omega", "abc"], "--omega"),
    (["catalog", "assign", "x.json", "--margin", "nan"], "--margin"),
    (["sample", SPEC, "--k", "1.5"], "--k"),
    (["map", SPEC, "--out", "m", "--grid", "1e9"], "--grid"),
    (["pretrain", "--out", "p", "--steps", "-5"], "--steps"),
    (["run", SPEC, "--ray-cpus-per-task", "nan"], "--ray-cpus-per-task"),
    (["train", SPEC, "--group", "-1"], "--group"),
]


@pytest.mark.parametrize("args,flag", NUMERIC_CASES, ids=lambda a: " ".join(a) if isinstance(a, list) else a)
def test_numeric_flags_are_bounded(args, flag, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert_one_line_error(*run_cli(args), flag, "allowed")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("extra", [["--seconds", "nan"], ["--seconds", "1e9"], ["--payload", "-1"], ["--payload",
                                                                                                      "inf"]])
def test_evaluate_bounds_its_numbers(feasible_bundle, extra):
    assert_one_line_error(*run_cli(["evaluate", str(feasible_bundle), *extra]), extra[0])


def test_every_numeric_option_is_documented():
    from glamdring_core.base.limits import API, CLI

    doc = (REPO / "docs" / "reliability.md").read_text()
    for key, rng in {**CLI, **API}.items():
        assert f"| `{key}` | {rng.describe()} |" in doc, key


def test_usage_errors_are_one_line():
    for args in (["model", SPEC, "--upper", "0.3"], ["cpg", "trace", "--bogus"], ["--bogus"], ["evaluate"],
                 ["catalog", "nope"]):
        assert_one_line_error(*run_cli(args))


def test_json_output_is_strict_json():
    res = CliRunner().invoke(main, ["cpg", "trace", "--seconds", "0.1", "--json"], catch_exceptions=False)
    assert res.exit_code == 0
    json.loads(res.stdout, parse_constant=lambda c: pytest.fail(f"{c} in JSON output"))


@pytest.mark.timeout(60, func_only=True)  # each bad argument is refused before a rollout or an episode starts
def test_api_entry_points_raise_library_errors(feasible_bundle):
    import gymnasium

    import glamdring_core  # noqa: F401  (registers the env)
    from glamdring_core import api
    from glamdring_core.bundle.deploy import Controller
    from glamdring_core.verify.open_loop_crosscheck import crosscheck

    ctrl = Controller.from_bundle(feasible_bundle)
    for kwargs in ({"seconds": 1e9}, {"seconds": math.nan}, {"seconds": -1.0}, {"seconds": 1.0, "settle_seconds": 1e9},
                   {"seconds": "10"}):
        with pytest.raises(ArgumentError) as info:
            ctrl.rollout(feasible_bundle / "robot.xml", **kwargs)
        assert isinstance(info.value, GlamdringError) and isinstance(info.value, ValueError)
    for kwargs in ({"episode_s": math.nan}, {"l_upper": 1e200}, {"payload": -1.0}, {"p_max": math.inf},
                   {"v_min": 3.0, "v_max": 1.0}, {"action_mode": "bogus"}):
        with pytest.raises(ArgumentError):
            gymnasium.make("glamdring/CPGQuadruped-v0", **kwargs)
    from glamdring_core.gym_env import CPGQuadrupedEnv

    with pytest.raises(ArgumentError):
        CPGQuadrupedEnv(render_mode="human")
    for kwargs in ({"seconds": math.nan}, {"payload": 1e9}, {"policy_format": "pickle"}):
        with pytest.raises(ArgumentError):
            api.evaluate(feasible_bundle, **kwargs)
    with pytest.raises(ArgumentError):
        crosscheck(api.model(api.load_spec(SPEC), 0.3, 0.3), seconds=0.0)


# ------------------------------------------------------------------------------------------------------------------
# paths
# ------------------------------------------------------------------------------------------------------------------


def test_model_out_onto_a_fifo_leaves_it_a_fifo(tmp_path):
    import stat

    fifo = tmp_path / "F"
    os.mkfifo(fifo)
    assert_one_line_error(*run_cli(["model", SPEC, "--upper", "0.3", "--lower", "0.3", "--out", str(fifo)]), "FIFO")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    (tmp_path / "D").mkdir()
    assert run_cli(["model", SPEC, "--upper", "0.3", "--lower", "0.3", "--out", str(tmp_path / "D")])[0] == 2
    assert (tmp_path / "D").is_dir()


def test_writes_never_replace_special_files(tmp_path):
    import stat

    from glamdring_core.base.atomic_io import write_text

    fifo = tmp_path / "F.png"
    os.mkfifo(fifo)
    with pytest.raises(BundleError, match="FIFO"):
        write_text(fifo, "x")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert_one_line_error(*run_cli(["catalog", "plot", "--out", str(fifo)]), "FIFO")
    assert_one_line_error(*run_cli(["cpg", "trace", "--plot", str(fifo)]), "FIFO")


@pytest.mark.parametrize("args", [["cpg", "trace", "--plot", "x.txt"], ["catalog", "plot", "--out", "noext"]])
def test_unsupported_plot_suffixes_are_refused_up_front(args, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert_one_line_error(*run_cli(args), "format")
    assert list(tmp_path.iterdir()) == []


def test_nul_bytes_in_paths_are_one_line(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text('[catalog]\nname = "cat\\u0000.toml"\n')
    assert_one_line_error(*run_cli(["validate", str(spec)]), "NUL")
    from glamdring_core.training.prior import load_prior

    with pytest.raises(BundleError, match="NUL"):
        load_prior("a\x00b")
    with pytest.raises(GlamdringError, match="NUL"):
        from glamdring_core.base.atomic_io import write_text

        write_text(Path("a\x00b"), "x")
