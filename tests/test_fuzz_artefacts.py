"""Fuzz tests (hypothesis) of what a bundle or prior holds and of every bounded number: tampered ONNX, robot files,
priors and checkpoints; numeric flags with NaN/inf/huge/negative/garbage values; the API entry points. Each gives
exit 0, 2 or 3 (or, in the API, a result or a ``GlamdringError``) — never a traceback, never a write outside its
directory, never a hang past its limit.

Examples are bounded and derandomised (profile ``ci``; ``HYPOTHESIS_PROFILE=deep`` draws more and new ones);
``FUZZ_ARTEFACT_EXAMPLES``, ``FUZZ_ONNX_EXAMPLES`` and ``FUZZ_API_EXAMPLES`` set the counts of the slower tests.
"Never hangs" is measured in this process's CPU time (``time.process_time``), which a machine busy with other work
does not inflate.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from glamdring_core.base.errors import ArgumentError, BundleError, GlamdringError
from glamdring_core.base.limits import API, CLI
from glamdring_core.cli import main
from tests.helpers import mutate_at

settings.register_profile("ci", max_examples=40, derandomize=True, deadline=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.register_profile("deep", max_examples=500, deadline=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

REPO = Path(__file__).resolve().parents[1]
SPEC = str(REPO / "specs" / "default.toml")


def _invoke(args: list[str]) -> tuple[int, str]:
    res = CliRunner().invoke(main, args, catch_exceptions=False)  # an exception escapes → the test fails
    return res.exit_code, res.stderr


def _clean(code: int, err: str, allowed: tuple[int, ...] = (0, 2, 3)) -> None:
    assert code in allowed, err
    assert "Traceback" not in err and "Usage:" not in err, err
    if code == 2:
        lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
        assert len(lines) == 1 and len(lines[0]) <= 420, err


def _tree(root: Path, skip: Path) -> dict[str, int]:
    out = {}
    for dirpath, _dirs, files in os.walk(root):
        if Path(dirpath).resolve().is_relative_to(skip.resolve()):
            continue
        for n in files:
            out[str(Path(dirpath) / n)] = (Path(dirpath) / n).lstat().st_mtime_ns
    return out


# ------------------------------------------------------------------------------------------------------------------
# tampered artefact bytes
# ------------------------------------------------------------------------------------------------------------------

ARTEFACTS = ["policy.onnx", "robot.xml", "robot.urdf", "policy.safetensors", "policy.json", "result.json"]


@st.composite
def byte_edits(draw: Any, data: bytes) -> bytes:
    kind = draw(st.sampled_from(["flip", "truncate", "random", "insert", "empty"]))
    n = len(data)
    if kind == "flip":
        i = draw(st.integers(0, n - 1))
        return data[:i] + bytes([data[i] ^ draw(st.integers(1, 255))]) + data[i + 1:]
    if kind == "truncate":
        return data[: draw(st.integers(0, n - 1))]
    if kind == "random":
        return draw(st.binary(min_size=0, max_size=2048))
    if kind == "insert":
        i = draw(st.integers(0, n))
        return data[:i] + draw(st.binary(min_size=1, max_size=64)) + data[i:]
    return b""


@pytest.mark.timeout(1800)
@settings(max_examples=int(os.environ.get("FUZZ_ARTEFACT_EXAMPLES", "20")))
@given(data=st.data())
def test_tampered_artefact_bytes_fail_cleanly(feasible_bundle, tmp_path_factory, data):
    root = tmp_path_factory.mktemp("fz")
    bundle = root / "bundle"
    shutil.copytree(feasible_bundle, bundle)
    name = data.draw(st.sampled_from(ARTEFACTS))
    (bundle / name).write_bytes(data.draw(byte_edits((bundle / name).read_bytes())))
    mode = data.draw(st.sampled_from(["signed", "no manifest", "re-signed"]))
    if mode == "no manifest":
        (bundle / "manifest.json").unlink()
    elif mode == "re-signed":
        _clean(*_invoke(["manifest", str(bundle), "--update"]))
    (root / "outside.txt").write_text("untouched")
    before = _tree(root, bundle)
    command = data.draw(st.sampled_from([["evaluate", str(bundle), "--seconds", "0.5", "--json"],
                                         ["manifest", str(bundle)], ["report", str(bundle)]]))
    t0 = time.process_time()
    code, err = _invoke(command)
    _clean(code, err)
    if mode == "signed":  # the manifest catches every change before anything is parsed
        assert code == 2 and name in err, err
    assert _tree(root, bundle) == before
    assert time.process_time() - t0 < 60
    from glamdring_core.bundle.deploy import Controller

    try:
        Controller.from_bundle(bundle).rollout(bundle / "robot.xml", seconds=0.2)
    except GlamdringError:
        pass


# ------------------------------------------------------------------------------------------------------------------
# robot files and ONNX models: structural mutations (fast, direct API)
# ------------------------------------------------------------------------------------------------------------------

XML_INSERTS = st.one_of(
    st.sampled_from(['<include file="/etc/passwd"/>', '<asset><mesh name="m" file="../../x.stl"/></asset>',
                     '<asset><texture name="t" type="2d" file="/dev/zero"/></asset>', '<compiler meshdir="/"/>',
                     '<joint name="extra" type="hinge"/>', "<!-- c -->", "&amp;", "<", "]]>", "\x00",
                     '<body><joint name="FL_knee"/></body>', '<frame><include file="robot.xml"/></frame>']),
    st.text(max_size=40),
)


@given(insert=XML_INSERTS, where=st.sampled_from(["<worldbody>", "<actuator>", "</mujoco>", "<sensor>", '"']))
def test_mutated_robot_xml_is_refused_or_valid(feasible_bundle, tmp_path_factory, insert, where):
    from glamdring_core.bundle.artefacts import check_mjcf

    path = tmp_path_factory.mktemp("xml") / "robot.xml"
    text = (feasible_bundle / "robot.xml").read_text()
    i = text.find(where)
    path.write_text(text[:i] + insert + text[i:], encoding="utf-8", errors="surrogatepass")
    try:
        check_mjcf(path)
    except BundleError:
        return
    import mujoco  # what passed the check must load in MuJoCo

    mujoco.MjModel.from_xml_path(str(path))


@given(obs=st.integers(1, 200), act=st.integers(1, 40), in_name=st.sampled_from(["obs", "x"]),
       rank=st.integers(1, 3))
@settings(max_examples=int(os.environ.get("FUZZ_ONNX_EXAMPLES", "15")))
def test_foreign_onnx_models_are_refused(tmp_path_factory, obs, act, in_name, rank):
    import onnx
    from onnx import TensorProto, helper

    from glamdring_core.bundle.artefacts import check_onnx
    from glamdring_core.bundle.onnx_actor import OnnxActor

    shape_in: list[Any] = ["b", obs] + [1] * (rank - 2) if rank >= 2 else [obs]
    inp = helper.make_tensor_value_info(in_name, TensorProto.FLOAT, shape_in)
    out = helper.make_tensor_value_info("action", TensorProto.FLOAT, ["b", act] if rank >= 2 else [act])
    graph = helper.make_graph([helper.make_node("Identity", [in_name], ["action"])], "g", [inp], [out])
    path = tmp_path_factory.mktemp("onnx") / "policy.onnx"
    onnx.save(helper.make_model(graph), str(path))
    ok = in_name == "obs" and rank == 2 and obs == 77 and act == 14
    try:
        check_onnx(path, 77, 14)
    except BundleError:
        assert not ok
    else:
        assert ok
    try:
        OnnxActor(path, 77, 14)
    except BundleError:
        pass


# ------------------------------------------------------------------------------------------------------------------
# priors and checkpoints
# ------------------------------------------------------------------------------------------------------------------

JSON_VALUES = st.one_of(st.none(), st.booleans(), st.integers(min_value=-(10**15), max_value=10**15),
                        st.floats(allow_nan=False, allow_infinity=False), st.text(max_size=8),
                        st.lists(st.integers(min_value=-3, max_value=3000), max_size=3), st.just({}), st.just([]))


def _paths(data: Any, prefix: tuple = (), depth: int = 3) -> list[tuple]:
    out = [prefix]
    if depth and isinstance(data, dict):
        for k, v in data.items():
            out += _paths(v, (*prefix, k), depth - 1)
    elif depth and isinstance(data, list):
        for i, v in enumerate(data[:3]):
            out += _paths(v, (*prefix, i), depth - 1)
    return out


def _mutated(doc: Any, data: Any) -> Any:
    path = data.draw(st.sampled_from(_paths(doc)))
    return mutate_at(doc, path, data.draw(JSON_VALUES), data.draw(st.booleans()))


@given(data=st.data())
def test_tampered_priors_load_or_fail_cleanly(tmp_path_factory, data):
    from glamdring_core.training.prior import load_prior, shipped_prior_dir

    d = tmp_path_factory.mktemp("prior") / "p"
    shutil.copytree(shipped_prior_dir(), d)
    name = data.draw(st.sampled_from(["prior.json", "policy.json"]))
    (d / name).write_text(json.dumps(_mutated(json.loads((d / name).read_text()), data)))
    signed = data.draw(st.booleans())
    if not signed:
        (d / "manifest.json").unlink()
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            prior = load_prior(d)
        except BundleError as exc:
            assert "\n" not in str(exc)
            return
    assert not signed or json.loads((d / name).read_text()) == json.loads((shipped_prior_dir() / name).read_text())
    assert prior.ranges.action_mode in ("increment", "target") and prior.record["steps"] >= 1


@given(data=st.data())
def test_tampered_checkpoint_metadata_is_checked(tmp_path_factory, data):
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    from glamdring_core.bundle.policy_meta import read_policy_meta
    from glamdring_core.training.group_training import CHECKPOINT_META, restore_return_stats

    d = tmp_path_factory.mktemp("ckpt")
    meta = {"obs_dim": 77, "action_dim": 14, "net_arch": [128, 128], "num_timesteps": 4096,
            "return_rms": {"mean": 0.1, "var": 2.0, "count": 100.0}, "action_mode": "increment"}
    (d / CHECKPOINT_META).write_text(json.dumps(_mutated(meta, data)))
    try:
        m = read_policy_meta(d, CHECKPOINT_META)
    except BundleError:
        return
    env = type("Env", (), {})()
    env.ret_rms = RunningMeanStd(shape=())
    restore_return_stats(env, m)  # what a resume does with it
    assert math.isfinite(float(env.ret_rms.mean)) and float(env.ret_rms.var) >= 0
    assert 0 <= int(m.get("num_timesteps", 0)) <= 10 * 10**9


# ------------------------------------------------------------------------------------------------------------------
# numeric flags and API arguments
# ------------------------------------------------------------------------------------------------------------------

BAD_TEXT = st.one_of(
    st.sampled_from(["nan", "NaN", "inf", "-inf", "1e200", "-1e200", "1e309", "-1", "-0.5", "1e9", "1e12", "abc", "",
                     " ", "1e", "0x10", "1_000", "½", "10" * 40, "-9" * 30, "4294967296", "0.0000001"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(2**70), max_value=2**70).map(str),
    st.text(max_size=6),
)

#: How to invoke each command with everything but the option under test (values are drawn invalid only).
PREFIX = {
    "run": ["run", SPEC, "--quiet"], "train": ["train", SPEC], "evaluate": ["evaluate", "DIR"],
    "render": ["render", "DIR"], "model": ["model", SPEC, "--upper", "0.3", "--lower", "0.3"],
    "crosscheck": ["crosscheck", SPEC, "--upper", "0.3", "--lower", "0.3"], "cpg trace": ["cpg", "trace"],
    "catalog assign": ["catalog", "assign", "points.json"], "sample": ["sample", SPEC],
    "pretrain": ["pretrain", "--out", "p", "--quiet"], "map": ["map", SPEC, "--out", "m"],
    "experiment": ["experiment", "ablation", "--quiet"],
}


@given(key=st.sampled_from(sorted(CLI)), text=BAD_TEXT)
def test_numeric_flags_refuse_bad_values_in_one_line(tmp_path_factory, key, text):
    from glamdring_core.cli.options import Bounded, OptionError

    rng = CLI[key]
    try:
        Bounded(rng, "x").convert(text, None, None)
        assume(False)  # a valid value would start real work (training); only bad values are run
    except OptionError:
        pass
    command, flag = key.rsplit(" ", 1)
    cwd = tmp_path_factory.mktemp("flags")
    old = os.getcwd()
    os.chdir(cwd)
    try:
        t0 = time.process_time()
        code, err = _invoke([*PREFIX[command], f"{flag}={text}"])
    finally:
        os.chdir(old)
    _clean(code, err, allowed=(2,))
    assert flag in err and list(cwd.iterdir()) == [] and time.process_time() - t0 < 30


@given(key=st.sampled_from(sorted({**CLI, **API})), value=st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(min_value=-(2**64), max_value=2**64),
    st.text(max_size=5), st.booleans(), st.none()))
def test_ranges_accept_only_finite_values_inside(key, value):
    rng = {**CLI, **API}[key]
    try:
        v = rng.check(value, key)
    except ArgumentError as exc:
        assert "\n" not in str(exc) and "allowed" in str(exc)
        return
    assert math.isfinite(v) and rng.lo <= v <= rng.hi and not isinstance(value, (bool, str))
    assert not (rng.lo_open and v == rng.lo) and not (rng.hi_open and v == rng.hi)


API_FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e9, 1e300, -1.0, 0.0]),
                       st.floats(min_value=0.05, max_value=0.5))


@pytest.mark.timeout(900)
@given(seconds=API_FLOATS, settle=st.one_of(st.none(), API_FLOATS), every=st.one_of(st.none(), st.integers(-5, 5)))
@settings(max_examples=int(os.environ.get("FUZZ_API_EXAMPLES", "25")))
def test_rollout_arguments_are_bounded(feasible_bundle, seconds, settle, every):
    from glamdring_core.bundle.deploy import Controller

    ctrl = Controller.from_bundle(feasible_bundle)
    t0 = time.process_time()
    try:
        res = ctrl.rollout(feasible_bundle / "robot.xml", seconds=seconds, settle_seconds=settle, record_every=every)
    except GlamdringError as exc:
        assert "\n" not in str(exc) and (isinstance(exc, ValueError) or not isinstance(exc, ArgumentError))
        return
    assert math.isfinite(res["velocity"]) and time.process_time() - t0 < 60


GYM_KWARGS = st.fixed_dictionaries({}, optional={
    k: st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -1.0, 1e300]),
                 st.floats(min_value=0.1, max_value=1.0))
    for k in ("l_upper", "l_lower", "payload", "v_min", "v_max", "p_max", "episode_s")})


@pytest.mark.timeout(900)
@given(kwargs=GYM_KWARGS)
@settings(max_examples=int(os.environ.get("FUZZ_API_EXAMPLES", "25")))
def test_gym_kwargs_are_bounded(kwargs):
    import gymnasium

    import glamdring_core  # noqa: F401  (registers the env)

    try:
        env = gymnasium.make("glamdring/CPGQuadruped-v0", **kwargs)
    except GlamdringError as exc:
        assert "\n" not in str(exc) and (isinstance(exc, ValueError) or not isinstance(exc, ArgumentError))
        return
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape
    env.close()
