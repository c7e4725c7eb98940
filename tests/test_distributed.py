"""Group trainings on a real multi-node Ray cluster on this machine, bound to the loopback address only.

Two Ray nodes (``ray.cluster_utils.Cluster``: a head and a worker, 1 CPU each, every process advertising
127.0.0.1) stand in for a laptop head plus a worker machine: a smoke synthesis through ``--ray-address`` must equal
the local executor's result, with the group files shipped back through the object store; removing the worker node
while it trains a group must still finish with the same result (the task is retried on the head). Every process
of a cluster is stopped by pid afterwards (never ``ray stop``, which would stop other Ray instances on the machine).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.helpers import PERMISSIVE, stable_result

ray = pytest.importorskip("ray")

from glamdring_core.base.errors import GlamdringError  # noqa: E402
from glamdring_core.builtin.executors import RayExecutor, RaySettings, TaskFailed  # noqa: E402
from glamdring_core.training.remote import Parcel, Shipped, ShippedTask, land  # noqa: E402

LOOPBACK = "127.0.0.1"
K, SEED = 8, 5  # 2 groups of 4 at the smoke budget



@pytest.fixture(scope="module")
def spec(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("spec") / "permissive.toml"
    p.write_text(PERMISSIVE.format(k=K, seed=SEED))
    return p


@pytest.fixture(scope="module")
def reference(cli, spec, tmp_path_factory) -> Path:
    """The same synthesis with the local executor."""
    out = tmp_path_factory.mktemp("local") / "run"
    assert cli(["run", str(spec), "--out", str(out), "--workers", "2", "--quiet"]).exit_code == 0  # every body passes
    return out


@pytest.fixture
def cluster(tmp_path, monkeypatch):
    """A head and a worker node, 1 CPU each, on 127.0.0.1, each with a temp dir of its own (where its tasks'
    private directories go, far from the run directory). Yields ``(cluster, worker_node, temp_dirs)``."""
    from ray._private import ray_constants
    from ray._private.utils import get_ray_address_file
    from ray.cluster_utils import Cluster

    # Ray turns a loopback node address into the host's address unless cluster mode is off; off, every node,
    # driver and worker advertises and dials 127.0.0.1 (children read the variable, this process the constant).
    monkeypatch.setenv("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    monkeypatch.setattr(ray_constants, "ENABLE_RAY_CLUSTER", False)
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    tmps = {name: tmp_path / f"{name}-tmp" for name in ("head", "worker")}
    for d in tmps.values():
        d.mkdir()
    c = Cluster(initialize_head=True, enable_token_auth=True,  # sets RAY_AUTH_MODE=token here (the drivers inherit it)
                head_node_args={"num_cpus": 1, "include_dashboard": False, "env_vars": {"TMPDIR": str(tmps["head"])}})
    head, address = c.head_node, c.address
    try:
        worker = c.add_node(num_cpus=1, env_vars={"TMPDIR": str(tmps["worker"])})
        c.wait_for_nodes()
        assert c.address.startswith(f"{LOOPBACK}:")
        yield c, worker, tmps
    finally:
        for node in list(c.worker_nodes):
            c.remove_node(node, allow_graceful=False)
        if c.head_node is head:
            c.remove_node(head, allow_graceful=False)
        c._auth_mode.restore()  # what Cluster.shutdown() does besides `ray stop --force`
        address_file = Path(get_ray_address_file(None))
        if address_file.is_file() and address_file.read_text().strip() == address:  # written by this cluster
            address_file.unlink()


def _leftovers(d: Path) -> list[str]:
    return [p.name for p in d.iterdir() if p.name.startswith("glamdring-")]


def _driver(spec: Path, out: Path, address: str, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "glamdring_core.cli", "run", str(spec), "--out", str(out), "--executor", "ray",
           "--ray-address", address, "--quiet", *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _finish(proc: subprocess.Popen, timeout: float = 300) -> str:
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"driver did not finish in {timeout} s: {err[-2000:]}")
    assert proc.returncode == 0, err[-3000:]  # the permissive spec: every body passes, as in the local reference
    return out + err


def _running_task_on(node) -> bool:
    """Whether a Ray worker process of ``node`` is executing a group task (its title is ``ray::_ray_task``)."""
    from ray._private import ray_constants

    raylet = node.all_processes[ray_constants.PROCESS_TYPE_RAYLET][0].process.pid
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            title = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except (OSError, IndexError, ValueError):
            continue
        if ppid == raylet and title.startswith("ray::_ray_task"):
            return True
    return False


def _same_groups(run: Path, ref: Path) -> None:
    """Every group directory holds what the local run's does, with the same policy weights."""
    for g in sorted((ref / "groups").iterdir()):
        mine = run / "groups" / g.name
        names = {p.name for p in g.iterdir() if p.is_file()}
        assert names <= {p.name for p in mine.iterdir() if p.is_file()}, g.name
        for name in ("policy.safetensors", "evaluation.json", "checkpoint.safetensors"):
            assert (mine / name).read_bytes() == (g / name).read_bytes(), f"{g.name}/{name}"


@pytest.mark.timeout(300)
def test_synthesis_on_a_two_node_cluster_equals_local(cluster, spec, reference, tmp_path):
    c, _, tmps = cluster
    out = tmp_path / "ray"
    _finish(_driver(spec, out, c.address))
    assert not _leftovers(tmps["head"]) and not _leftovers(tmps["worker"]), "a task left its private directory"
    assert stable_result(json.loads((out / "result.json").read_text())) == stable_result(
        json.loads((reference / "result.json").read_text()))
    _same_groups(out, reference)


@pytest.mark.timeout(300)
def test_losing_a_worker_node_mid_run_still_gives_the_same_result(cluster, spec, reference, tmp_path):
    c, worker, tmps = cluster
    out = tmp_path / "ray"
    proc = _driver(spec, out, c.address, "--ray-retries", "2")
    try:
        while not _running_task_on(worker) and proc.poll() is None:  # bounded by the timeout marker
            time.sleep(0.1)
        time.sleep(1.0)  # mid-training
        assert _running_task_on(worker), "no group training was running on the worker node"
        c.remove_node(worker, allow_graceful=False)  # kills its raylet and the worker process training the group
        _finish(proc)
    finally:  # a failure above ends the driver too, never leaves it running
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert not _leftovers(tmps["head"])
    assert stable_result(json.loads((out / "result.json").read_text())) == stable_result(
        json.loads((reference / "result.json").read_text()))
    _same_groups(out, reference)


# ------------------------------------------------------------------------------------------------------------------
# the pieces, without a cluster
# ------------------------------------------------------------------------------------------------------------------


def test_a_failed_task_fails_the_map_after_the_others_arrived():
    got: dict[int, float] = {}
    ex = RayExecutor(workers=2, settings=RaySettings(address="local", max_retries=0))
    with pytest.raises(TaskFailed) as info:  # math.sqrt: picklable by reference on any worker; -1 raises
        ex.map(math.sqrt, [4.0, -1.0, 9.0], on_result=got.__setitem__)
    assert got == {0: 2.0, 2: 3.0}
    assert info.value.index == 1 and "ValueError: math domain error" in str(info.value)
    assert "\n" not in str(info.value)


def test_a_task_no_node_can_run_is_refused_at_once(cluster):
    c, _, _ = cluster
    for settings in (RaySettings(address=c.address, cpus_per_task=2), RaySettings(address=c.address,
                                                                                  resources=(("trainer", 1.0),))):
        with pytest.raises(GlamdringError, match="no node offers what one group task needs"):
            RayExecutor(settings=settings).map(math.sqrt, [4.0])
    assert not ray.is_initialized()


def test_a_local_ray_offers_the_custom_resources():
    ex = RayExecutor(workers=1, settings=RaySettings(address="local", resources=(("trainer", 1.0),)))
    assert ex.map(math.sqrt, [4.0, 9.0]) == [2.0, 3.0]


def _write_files(job) -> str:
    out = Path(job.out_dir)
    (out / "tb").mkdir()
    (out / "tb" / "events").write_bytes(b"\x00\x01")
    (out / "policy.json").write_text("{}")
    (out / "evaluation.json").write_text("[]")
    return job.out_dir


def test_a_shipped_task_never_writes_into_the_run_directory(tmp_path):
    from glamdring_core.env.reward import Band, RewardConfig
    from glamdring_core.spec.presets import PRESETS
    from glamdring_core.training.group_training import GroupJob

    run_dir = tmp_path / "run" / "groups" / "g03"
    job = GroupJob(group=3, robots=(), band=Band(0.1, 1.0, 100.0), cfg=PRESETS["smoke"], reward=RewardConfig(),
                   out_dir=str(run_dir), seed=0)
    shipped = ShippedTask(_write_files, report_seconds=0.05)(Parcel.of(job))
    assert not run_dir.exists() and not Path(shipped.value).exists()  # a private directory, removed afterwards
    assert shipped.files == {"evaluation.json": b"[]", "policy.json": b"{}", "tb/events": b"\x00\x01"}
    land(shipped, run_dir)
    assert (run_dir / "tb" / "events").read_bytes() == b"\x00\x01" and (run_dir / "evaluation.json").exists()


class _LosesGroupOne:
    """An executor whose first task arrives and whose second is lost for good (as after its retries)."""

    name = "fake"
    ships_results = True

    def map(self, fn, items, on_result=None, on_progress=None):
        from glamdring_core import __version__

        on_result(0, Shipped([{"velocity": 1.0}], {"evaluation.json": b"[]", "policy.json": b"{}"}, __version__))
        raise TaskFailed(1, "NodeDiedError: the node running it died", 3)


def test_a_group_that_fails_for_good_is_one_line_and_leaves_the_finished_groups(tmp_path):
    from glamdring_core.env.reward import Band, RewardConfig
    from glamdring_core.spec.presets import PRESETS
    from glamdring_core.training.group_training import GroupJob
    from glamdring_core.training.remote import run_shipped

    jobs = [GroupJob(group=g, robots=(), band=Band(0.1, 1.0, 100.0), cfg=PRESETS["smoke"], reward=RewardConfig(),
                     out_dir=str(tmp_path / "groups" / f"g{g:02d}"), seed=g) for g in (0, 1)]
    with pytest.raises(GlamdringError) as info:
        run_shipped(_LosesGroupOne(), _write_files, jobs, progress=False)
    msg = str(info.value)
    assert "\n" not in msg and "group g01 failed" in msg and "NodeDiedError" in msg and "1 of 2 groups" in msg
    assert (tmp_path / "groups" / "g00" / "evaluation.json").exists()
    assert not (tmp_path / "groups" / "g01").exists()


@pytest.mark.parametrize("name", ["../escape", "/etc/passwd", "a/../../b", ""])
def test_landing_refuses_paths_outside_the_group_directory(tmp_path, name):
    from glamdring_core.base.errors import BundleError

    with pytest.raises(BundleError, match="not a path inside its group directory"):
        land(Shipped([], {name: b"x"}, "0"), tmp_path / "g00")
    assert not (tmp_path / "escape").exists()


@pytest.mark.parametrize("address, message", [
    ("not an address", "not a Ray address"),
    ("127.0.0.1:99999", "not a Ray address"),
    (f"{LOOPBACK}:1", "no cluster answers at 127.0.0.1:1"),
])
def test_a_bad_or_unreachable_address_is_one_line_exit_2(cli, spec, tmp_path, address, message, monkeypatch):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    res = cli(["run", str(spec), "--out", str(tmp_path / "run"), "--ray-address", address, "--quiet"])
    assert res.exit_code == 2 and message in res.output
    assert "Traceback" not in res.output and len([ln for ln in res.output.splitlines() if ln.startswith("error")]) == 1


def test_ray_address_needs_the_ray_executor(cli, spec, tmp_path):
    res = cli(["run", str(spec), "--out", str(tmp_path / "run"), "--executor", "local", "--ray-address", "auto"])
    assert res.exit_code == 2 and "needs --executor ray" in res.output


def test_spec_keys_and_environment_choose_the_cluster(tmp_path, monkeypatch):
    from glamdring_core import api
    from glamdring_core.spec.loader import load_spec

    p = tmp_path / "s.toml"
    p.write_text(PERMISSIVE.format(k=4, seed=0).replace("[search]", f'[search]\nray_address = "{LOOPBACK}:6390"\n'
                                                                      "ray_cpus_per_task = 2"))
    spec = load_spec(p)
    opts = api.RunOptions()
    assert opts.executor_name(spec) == "ray"
    s = opts.ray_settings(spec)
    assert (s.address, s.cpus_per_task) == (f"{LOOPBACK}:6390", 2.0)
    assert RayExecutor(settings=s).threads_per_task == 2
    cli_wins = api.RunOptions(ray_address="local", ray_cpus_per_task=0.5).ray_settings(spec)
    assert RayExecutor(settings=cli_wins).address() is None and RayExecutor(settings=cli_wins).threads_per_task == 1
    monkeypatch.setenv("RAY_ADDRESS", f"{LOOPBACK}:7000")
    assert RayExecutor(settings=RaySettings()).address() == f"{LOOPBACK}:7000"
    monkeypatch.setenv("RAY_ADDRESS", "bad address")
    with pytest.raises(Exception, match="RAY_ADDRESS = 'bad address': not a Ray address"):
        RayExecutor(settings=RaySettings()).address()

