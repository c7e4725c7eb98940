"""The house by stage: the import-linter contracts (pyproject.toml) hold and catch a forbidden import; no import
cycles; no private names across modules; function-level imports only defer a heavy dependency, and say which; small
modules; a core whose top level is the API, the gym env and deprecation aliases."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "glamdring_core"
PACKAGES = ("glamdring_core", "glamdring_sim_mujoco", "glamdring_sim_pybullet", "glamdring_controller_hopf",
            "glamdring_objective_cot", "glamdring_robot_quadruped", "glamdring_robot_file")
SOURCES = [*PACKAGE.rglob("*.py"), *(ROOT / "plugins").rglob("*.py")]
#: Largest module (lines): a module over it does more than one job.
MAX_MODULE_LINES = 500
#: Most import statements inside functions, each deferring a heavy dependency.
MAX_FUNCTION_IMPORTS = 80
LINT_IMPORTS = [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command as c; "
                "sys.exit(c(['--no-cache']))"]


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    if parts[0] == "plugins":
        parts = (f"glamdring_{parts[1]}", *parts[2:])
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _function_imports(tree: ast.AST):
    """Every import statement inside a ``def`` (counted once)."""
    seen: set[int] = set()
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                if isinstance(node, (ast.Import, ast.ImportFrom)) and id(node) not in seen:
                    seen.add(id(node))
                    yield node


@pytest.mark.timeout(300)
def test_the_import_contracts_hold():
    res = subprocess.run(LINT_IMPORTS, cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "0 broken" in res.stdout


@pytest.mark.timeout(300)
def test_a_forbidden_import_breaks_the_contracts(tmp_path):
    """A copy of the core whose lowest layer imports a plugin and the pipeline fails lint-imports, naming both."""
    shutil.copytree(PACKAGE, tmp_path / "glamdring_core", ignore=shutil.ignore_patterns("__pycache__", "priors"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    errors = tmp_path / "glamdring_core" / "base" / "errors.py"
    errors.write_text(errors.read_text() + "\nimport glamdring_sim_mujoco  # noqa\nimport glamdring_core.pipeline.synthesis  # noqa\n")
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    res = subprocess.run(LINT_IMPORTS, cwd=tmp_path, env=env, capture_output=True, text=True)
    assert res.returncode != 0, res.stdout
    assert "the core never imports a plugin" in res.stdout and "BROKEN" in res.stdout
    assert "glamdring_core.base is not allowed to import glamdring_core.pipeline" in res.stdout


def test_no_import_cycles():
    """No two modules import each other, directly or through others (type-only imports excluded: they never run)."""
    graph = grimp.build_graph(*PACKAGES, exclude_type_checking_imports=True, cache_dir=None)
    cycles = sorted({tuple(sorted((a, b))) for a in graph.modules for b in graph.find_modules_directly_imported_by(a)
                     if graph.find_shortest_chain(importer=b, imported=a) is not None})
    assert cycles == []


def test_no_private_names_imported_across_modules():
    offenders = []
    for path in SOURCES:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("glamdring_"):
                offenders += [f"{_module_name(path)}: {node.module}.{a.name}" for a in node.names
                              if a.name.startswith("_") and not a.name.startswith("__")
                              and node.module.rsplit(".", 1)[0] != _module_name(path).rsplit(".", 1)[0]]
    assert offenders == []


def test_function_level_imports_defer_a_heavy_dependency():
    found = []
    for path in SOURCES:
        lines = path.read_text().splitlines()
        for node in _function_imports(ast.parse("\n".join(lines))):
            found.append((f"{path.relative_to(ROOT)}:{node.lineno}", lines[node.lineno - 1]))
    assert len(found) <= MAX_FUNCTION_IMPORTS, f"{len(found)} imports inside functions"
    assert [where for where, line in found if "deferred:" not in line] == []


def test_modules_are_small():
    big = {str(p.relative_to(ROOT)): n for p in SOURCES if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert big == {}


def test_the_core_top_level_is_the_api_the_env_and_aliases():
    """Every ``glamdring_core/*.py`` but the API, the gym env and the package itself is a deprecation alias: a
    module of one re-export (``alias_module`` or ``forward_names``)."""
    own = {"__init__.py", "api.py", "gym_env.py"}
    for path in PACKAGE.glob("*.py"):
        if path.name in own:
            continue
        body = ast.parse(path.read_text()).body[1:]  # after the docstring: the import and the one alias
        assert len(body) == 2 and isinstance(body[0], ast.ImportFrom), path
        assert body[0].module == "glamdring_core.base.moved", path


@pytest.mark.timeout(300)  # bounds the fresh process too (subprocess.run ends it when the test is stopped)
@pytest.mark.parametrize("module", ["glamdring_core.pipeline.synthesis", "glamdring_core.pipeline.bundle_writer",
                                    "glamdring_core.training.group_training", "glamdring_core.api",
                                    "glamdring_core.experiments", "glamdring_core.bundle.deploy",
                                    "glamdring_robot_quadruped.writers", "glamdring_robot_file.writers"])
def test_each_module_imports_first(module):
    res = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_the_deploy_runtime_and_the_cli_start_without_torch():
    code = "import sys, glamdring_core.bundle.deploy, glamdring_core.cli; print('torch' in sys.modules)"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.stdout.strip() == "False", res.stderr


@pytest.mark.parametrize("code", ["import glamdring_core.backend", "from glamdring_core.spec import load_spec",
                                  "from glamdring_core.contracts import check_simulator"])
def test_an_old_import_path_still_works_and_warns(code):
    res = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c", code], capture_output=True, text=True)
    assert res.returncode != 0 and "is deprecated: import from glamdring_core." in res.stderr
    assert subprocess.run([sys.executable, "-W", "ignore::DeprecationWarning", "-c", code]).returncode == 0
