"""Shared test fixtures: the CLI runner, extra entry points (third-party plugins without pip install), the shared
feasible bundle. Plain helpers and constants are in tests/helpers.py."""

from __future__ import annotations

import sys
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from glamdring_core.cli import main
from glamdring_core.extend import registry as plugins
from tests.helpers import PERMISSIVE, SCREEN_SPEC, tree_state


@pytest.fixture(scope="session")
def cli() -> Callable[[list[str]], Result]:
    """``cli(args)``: invoke the ``glamdring`` command in-process (exceptions propagate, so a traceback fails)."""

    def invoke(args: list[str]) -> Result:
        return CliRunner().invoke(main, args, catch_exceptions=False)

    return invoke


@pytest.fixture
def extra_entry_points(monkeypatch):
    """``add(name, module, path)``: make ``module`` (found under ``path``) a ``glamdring`` entry point, exactly as
    ``pip install`` of a plugin package would; the registries are rebuilt without it afterwards."""
    added: list[metadata.EntryPoint] = []
    modules: list[str] = []
    original = metadata.entry_points

    def entry_points(**params):
        found = original(**params)
        if params.get("group") == plugins.ENTRY_POINT_GROUP:
            names = {ep.name for ep in found}
            return metadata.EntryPoints(list(found) + [ep for ep in added if ep.name not in names])
        return found

    monkeypatch.setattr(metadata, "entry_points", entry_points)

    def add(name: str, module: str, path: str | None = None) -> dict:
        if path is not None:
            monkeypatch.syspath_prepend(path)
        added.append(metadata.EntryPoint(name=name, value=module, group=plugins.ENTRY_POINT_GROUP))
        modules.append(module)
        return plugins.registries(refresh=True)

    yield add
    monkeypatch.undo()
    for module in modules:
        sys.modules.pop(module, None)
    plugins.registries(refresh=True)


@pytest.fixture(scope="session")
def feasible_bundle(cli, tmp_path_factory) -> Path:
    """A complete, FEASIBLE result bundle of a smoke synthesis (K = 4), shared by the tests that read bundles."""
    tmp = tmp_path_factory.mktemp("bundle")
    spec = tmp / "permissive_k4_s0.toml"
    spec.write_text(PERMISSIVE.format(k=4, seed=0))
    out = tmp / "run"
    res = cli(["run", str(spec), "--out", str(out), "--workers", "1", "--quiet"])
    assert res.exit_code == 0, res.output
    return out



#: The session- and module-scoped fixtures that are run directories: every test that requests one only reads it (a
#: test that resumes, rewrites or deletes works on its own ``shutil.copytree`` copy), else the next test's input
#: depends on the test order.
SHARED_RUN_DIRS = ("feasible_bundle", "screened_run", "ablation_dir", "payload_dir", "reference", "tiny_prior")


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    """Fail a test that changed a shared run directory (a file added, removed, rewritten or touched)."""
    funcargs = getattr(item, "funcargs", {})
    before = {name: tree_state(funcargs[name]) for name in SHARED_RUN_DIRS if name in funcargs}
    result = yield
    for name, state in before.items():
        after = tree_state(funcargs[name])
        changed = sorted(k for k in state.keys() | after.keys() if state.get(k) != after.get(k))
        assert not changed, f"the test changed the shared fixture {name!r} (work on a copy): {changed[:10]}"
    return result


@pytest.fixture(scope="session")
def screened_run(cli, tmp_path_factory) -> Path:
    """A smoke synthesis with a 12-body screen (objective CoT, a permissive band)."""
    tmp = tmp_path_factory.mktemp("screen")
    spec = tmp / "screen.toml"
    spec.write_text(SCREEN_SPEC)
    out = tmp / "run"
    res = cli(["run", str(spec), "--out", str(out), "--workers", "1", "--quiet"])
    assert res.exit_code == 0, res.output
    return out
