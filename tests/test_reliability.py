"""Regression cases of the reliability issue: every bad input is one line and exit 2 (never a traceback), run
directories cannot be corrupted, and no write escapes a run directory."""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from glamdring_core.base.atomic_io import atomic_path, read_json, refuse_symlinks, write_json
from glamdring_core.base.errors import BundleError
from glamdring_core.cli import main
from tests.helpers import PERMISSIVE

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CATALOG = REPO / "catalogs" / "default.toml"


def run_cli(args: list[str]) -> tuple[int, str]:
    """(exit code, stderr) of ``glamdring ARGS`` in-process; an uncaught exception fails the test."""
    res = CliRunner().invoke(main, args, catch_exceptions=False)
    return res.exit_code, res.stderr


def assert_one_line_error(code: int, err: str, *needles: str) -> None:
    assert code == 2, err
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1 and len(lines[0]) <= 420, err
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])


# ------------------------------------------------------------------------------------------------------------------
# specs and catalogues: validate = what run checks
# ------------------------------------------------------------------------------------------------------------------


def _catalog_variant(tmp_path: Path, edit) -> Path:
    text = edit(DEFAULT_CATALOG.read_text())
    path = tmp_path / "cat.toml"
    path.write_text(text)
    return path


def _spec_for_catalog(tmp_path: Path, catalog: Path | str) -> Path:
    spec = tmp_path / "spec.toml"
    spec.write_text(f'[catalog]\nname = "{catalog}"\n')
    return spec


CATALOG_EDITS = {
    "kt = 0": (lambda t: re.sub(r"(?m)^kt = .*$", "kt = 0.0", t, count=1), "kt"),
    "gear_ratio < 0": (lambda t: re.sub(r"(?m)^gear_ratio = .*$", "gear_ratio = -6.0", t, count=1), "gear_ratio"),
    "resistance = nan": (lambda t: re.sub(r"(?m)^resistance = .*$", "resistance = nan", t, count=1), "resistance"),
    "mass = 1e-300": (lambda t: re.sub(r"(?m)^mass = .*$", "mass = 1e-300", t, count=1), "mass"),
    "duplicate name": (lambda t: t + "\n" + t[t.index("[[actuators]]"):t.index("[[actuators]]", t.index("[[actuators]]") + 1)],
                       "name"),
    "no actuators": (lambda t: t[: t.index("[[actuators]]")], "actuators"),
    "syntax error": (lambda t: t.replace("[[actuators]]", "[[actuators]", 1), "TOML"),
}


@pytest.mark.parametrize("case", list(CATALOG_EDITS))
def test_validate_rejects_a_bad_catalogue(tmp_path, case):
    edit, needle = CATALOG_EDITS[case]
    spec = _spec_for_catalog(tmp_path, _catalog_variant(tmp_path, edit))
    assert_one_line_error(*run_cli(["validate", str(spec)]), needle)


@pytest.mark.parametrize("target", ["missing", "directory", "binary", "device"])
def test_validate_rejects_an_unreadable_catalogue(tmp_path, target):
    path = {"missing": tmp_path / "nope.toml", "directory": tmp_path / "dir.toml", "binary": tmp_path / "bin.toml",
            "device": Path("/dev/zero")}[target]
    if target == "directory":
        path.mkdir()
    if target == "binary":
        path.write_bytes(bytes(range(256)) * 8)
    if target == "device":
        link = tmp_path / "zero.toml"
        link.symlink_to(path)
        path = link
    assert_one_line_error(*run_cli(["validate", str(_spec_for_catalog(tmp_path, path))]), path.name)


def test_validate_accepts_several_files_and_reports_each(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[task]\nv_min = -1\n")
    good = REPO / "specs" / "default.toml"
    code, err = run_cli(["validate", str(good), str(bad)])
    assert code == 2 and err.count("error:") == 1 and "task.v_min" in err


@pytest.mark.parametrize("override,needle", [
    ("eval_seconds = 1e300", "eval_seconds"),
    ("n_envs = 1e8", "n_envs"),
    ("n_envs = 100000000", "n_envs"),
    ("physics_dt = 1e-300", "physics_dt"),
    ("settle_seconds = 1e9", "settle_seconds"),
    ("total_timesteps = 100000000000", "total_timesteps"),
    ("net_arch = [4096, 4096]", "net_arch"),
])
def test_training_overrides_are_bounded(tmp_path, override, needle):
    spec = tmp_path / "spec.toml"
    spec.write_text(f"[training.overrides]\n{override}\n")
    assert_one_line_error(*run_cli(["validate", str(spec)]), needle)


def test_preset_on_the_command_line_replaces_budget_overrides(tmp_path):
    from glamdring_core.api import resolve_spec

    spec = tmp_path / "spec.toml"
    spec.write_text("[training.overrides]\ntotal_timesteps = 50000000\neval_seconds = 300.0\nlearning_rate = 1e-4\n")
    resolved = resolve_spec(spec, preset="smoke")
    tc = resolved.training_config
    assert tc.total_timesteps == 2048 and tc.eval_seconds == 2.0 and tc.learning_rate == 1e-4


def test_deeply_nested_toml_is_one_line(tmp_path):
    spec = tmp_path / "deep.toml"
    spec.write_text("a = " + "[" * 3000 + "]" * 3000 + "\n")
    assert_one_line_error(*run_cli(["validate", str(spec)]), "nested")


def test_a_huge_table_gives_a_short_line(tmp_path):
    spec = tmp_path / "many.toml"
    spec.write_text("[task]\n" + "".join(f"k{i} = {i}\n" for i in range(20000)))
    assert_one_line_error(*run_cli(["validate", str(spec)]), "task.k0")


@pytest.mark.timeout(60, func_only=True)  # sampling MAX_K bodies is bounded (it once took minutes)
def test_sample_k_is_capped_and_memory_bounded(tmp_path):
    code, err = run_cli(["sample", str(REPO / "specs" / "default.toml"), "--k", "4096"])
    assert code == 2 and "Traceback" not in err
    from glamdring_core.builtin.samplers import MAX_K, latin_hypercube
    from glamdring_robot_quadruped.morphology import LinkBounds

    assert len(latin_hypercube(LinkBounds((0.2, 0.5), (0.2, 0.5)), MAX_K, 0)) == MAX_K


def test_binary_points_file_to_catalog_assign(tmp_path):
    points = tmp_path / "points.json"
    points.write_bytes(b"\xff\xfe\x00binary")
    assert_one_line_error(*run_cli(["catalog", "assign", str(points)]), str(points))


@pytest.mark.parametrize("command", [["run", str(REPO / "specs" / "default.toml")],
                                     ["train", str(REPO / "specs" / "default.toml"), "--group", "0"]])
def test_empty_out_is_refused(command):
    code, err = run_cli([*command, "--out", ""])
    assert code == 2 and "--out" in err and "Traceback" not in err  # click's own usage error


# ------------------------------------------------------------------------------------------------------------------
# tampered bundles
# ------------------------------------------------------------------------------------------------------------------


@pytest.fixture
def bundle(feasible_bundle, tmp_path) -> Path:
    """A private copy of the shared feasible bundle, safe to tamper with."""
    d = tmp_path / "bundle"
    shutil.copytree(feasible_bundle, d, symlinks=True)
    return d


#: An edit's return value that means "write JSON null" (an edit returning None edited the data in place).
NULL = object()


def _edit_json(path: Path, edit) -> None:
    data = json.loads(path.read_text())
    new = edit(data)
    path.write_text(json.dumps(None if new is NULL else data if new is None else new))


RESULT_TAMPERS = {
    "a number": lambda d: 42,
    "null": lambda d: NULL,
    "a string": lambda d: "feasible",
    "no bounds": lambda d: d.pop("bounds") and None,
    "no actuators": lambda d: d["design"].pop("actuators") and None,
    "no task": lambda d: d["spec"].pop("task") and None,
    "no index": lambda d: d["variants"][0].pop("index") and None,
    "link 'abc'": lambda d: d["design"]["link_lengths"].__setitem__("upper", "abc"),
    "legs of 1e6 m": lambda d: d["design"]["link_lengths"].__setitem__("upper", 1e6),
    "1e9 kg body": lambda d: d["spec"]["body"].__setitem__("mass", 1e9),
    "v_min > v_max": lambda d: d["spec"]["task"].__setitem__("v_min", 9.0),
    "margin 50": lambda d: d["spec"]["catalog"].__setitem__("margin", 50),
    "settle 1e9 s": lambda d: d["spec"]["training"].__setitem__("settle_seconds", 1e9),
    "physics_dt 1e-9": lambda d: d["spec"]["training"].__setitem__("physics_dt", 1e-9),
}


@pytest.mark.timeout(60, func_only=True)  # refused before any 1e9 s settle or 1e-9 s physics step is simulated
@pytest.mark.parametrize("case", list(RESULT_TAMPERS))
def test_tampered_result_json_is_one_line(bundle, case):
    _edit_json(bundle / "result.json", RESULT_TAMPERS[case])
    assert_one_line_error(*run_cli(["evaluate", str(bundle), "--seconds", "0.5", "--json"]), "result.json")


def test_result_json_that_is_a_directory(bundle):
    (bundle / "result.json").unlink()
    (bundle / "result.json").mkdir()
    assert_one_line_error(*run_cli(["evaluate", str(bundle), "--seconds", "0.5"]), "result.json")


@pytest.mark.timeout(30, func_only=True)  # refused before a 4096 × 4096 network is built
@pytest.mark.parametrize("meta", [{"obs_dim": -1}, {"action_dim": "x"}, {"net_arch": [4096, 4096]}, {"net_arch": []}])
def test_bad_policy_metadata_is_refused_before_building(bundle, meta):
    _edit_json(bundle / "policy.json", lambda d: d.update(meta))
    assert_one_line_error(*run_cli(["evaluate", str(bundle), "--runtime", "torch", "--seconds", "0.5"]), "policy.json")


def test_a_link_to_dev_zero_is_refused(bundle):
    (bundle / "policy.json").unlink()
    (bundle / "policy.json").symlink_to("/dev/zero")
    assert_one_line_error(*run_cli(["evaluate", str(bundle), "--seconds", "0.5"]), "link")


# ------------------------------------------------------------------------------------------------------------------
# writes never escape; resume never republishes unverified files
# ------------------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["report.md", "variants.png", "robot.xml"])
def test_report_never_writes_through_a_link(bundle, tmp_path, name):
    outside = tmp_path / "outside.txt"
    outside.write_text("precious")
    (bundle / name).unlink()
    (bundle / name).symlink_to(outside)
    assert_one_line_error(*run_cli(["report", str(bundle)]), "link")
    assert outside.read_text() == "precious"


def _resume(bundle: Path) -> tuple[int, str]:
    spec = bundle.parent / "spec.toml"
    spec.write_text(PERMISSIVE.format(k=4, seed=0))
    return run_cli(["run", str(spec), "--out", str(bundle), "--workers", "1", "--quiet"])


@pytest.mark.timeout(300)
def test_resume_refuses_links_inside_the_run_directory(bundle, tmp_path):
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    shutil.move(bundle / "groups", outside / "groups")
    (bundle / "groups").symlink_to(outside / "groups")
    before = sorted(p.name for p in (outside / "groups").rglob("*"))
    code, err = _resume(bundle)
    assert_one_line_error(code, err, "link")
    assert sorted(p.name for p in (outside / "groups").rglob("*")) == before


@pytest.mark.timeout(300)
def test_resume_rebuilds_policy_zip_from_verified_weights(feasible_bundle, tmp_path):
    bundle = tmp_path / "b"
    shutil.copytree(feasible_bundle, bundle)
    planted = b"PK\x03\x04 not the policy"
    for p in bundle.glob("groups/*/policy.zip"):
        p.write_bytes(planted)
    code, err = _resume(bundle)
    assert code == 0, err
    assert (bundle / "policy.zip").read_bytes() != planted
    from stable_baselines3 import PPO

    PPO.load(bundle / "policy.zip", device="cpu")  # a real SB3 file


@pytest.mark.timeout(300)
def test_empty_variants_cache_is_refused(bundle):
    (bundle / "variants.json").write_text("{}")
    assert_one_line_error(*_resume(bundle), "variants.json")


@pytest.mark.timeout(300)
def test_wrongly_shaped_evaluation_cache_is_refused(bundle):
    path = bundle / "groups" / "g00" / "evaluation.json"
    _edit_json(path, lambda d: d[:1])
    assert_one_line_error(*_resume(bundle), "evaluation.json")


def test_refine_directories_are_keyed_by_variant_and_motors(tmp_path):
    from glamdring_core.actuators import load_catalog
    from glamdring_core.pipeline.context import Context, _check_candidate, refine_dir, refine_key
    from glamdring_core.spec.loader import load_spec
    from glamdring_robot_quadruped.constants import JOINT_TYPES

    ctx = Context.create(load_spec(REPO / "specs" / "default.toml"), tmp_path)
    cat = list(load_catalog("default"))
    a = {j: cat[0] for j in JOINT_TYPES}
    b = {**a, "knee": cat[1]}
    assert refine_dir(ctx, 3, a) != refine_dir(ctx, 3, b) != refine_dir(ctx, 4, b)
    d = refine_dir(ctx, 3, a)
    _check_candidate(d, refine_key(3, a, JOINT_TYPES))
    _check_candidate(d, refine_key(3, a, JOINT_TYPES))  # resume: same key passes
    with pytest.raises(BundleError, match="candidate.json"):
        _check_candidate(d, refine_key(3, b, JOINT_TYPES))


def test_design_files_are_removed_when_the_run_ends_infeasible(bundle):
    from glamdring_core.pipeline.bundle_writer import DESIGN_FILES, remove_design_files

    removed = remove_design_files(bundle)
    assert "robot.xml" in removed and "policy.zip" in removed
    assert not any((bundle / n).exists() for n in DESIGN_FILES)


# ------------------------------------------------------------------------------------------------------------------
# the write and read primitives
# ------------------------------------------------------------------------------------------------------------------


def test_atomic_writes_refuse_links_and_leave_no_temp_files(tmp_path):
    outside = tmp_path / "outside.json"
    outside.write_text("{}")
    d = tmp_path / "run"
    d.mkdir()
    (d / "x.json").symlink_to(outside)
    with pytest.raises(BundleError, match="link"):
        write_json(d / "x.json", {"a": 1})
    assert outside.read_text() == "{}"
    with pytest.raises(RuntimeError), atomic_path(d / "y.json") as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed mid-write")
    assert sorted(os.listdir(d)) == ["x.json"]
    with pytest.raises(BundleError, match="link"):
        refuse_symlinks(d)


@pytest.mark.parametrize("content", [b"NaN", b'{"a": Infinity}', b"[" * 100000, b"\xff\xfe"])
def test_read_json_refuses_non_json(tmp_path, content):
    p = tmp_path / "f.json"
    p.write_bytes(content)
    with pytest.raises(BundleError, match="f.json"):
        read_json(p)


def test_debug_flag_shows_the_traceback(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text("[task]\nv_min = -1\n")
    from glamdring_core.base.errors import SpecError

    with pytest.raises(SpecError):
        CliRunner().invoke(main, ["--debug", "validate", str(spec)], catch_exceptions=False)
