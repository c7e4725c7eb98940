"""Shared test fixtures: the CLI runner, extra entry points (third-party plugins without pip install), the shared
feasible bundle. Plain helpers and constants are in tests/helpers.py."""

from __future__ import annotations

import sys
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from glamdring_core import plugins
from glamdring_core.cli import main
from tests.helpers import PERMISSIVE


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

