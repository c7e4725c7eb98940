"""The layering of glamdring_core: no import cycles (module-level, function-local or type-only under
``if TYPE_CHECKING:``), the core never imports the CLI, and no module imports another module's private names."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "glamdring_core"


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _runtime_imports(tree: ast.AST):
    """Every import statement executed at run time (anywhere in the file, ``if TYPE_CHECKING:`` blocks excluded)."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for child in node.body for n in ast.walk(child))
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)) and id(node) not in skip:
            yield node


def _all_imports(tree: ast.AST):
    """Every import statement in the file, ``if TYPE_CHECKING:`` blocks included: a type-only cycle still ties the
    modules together."""
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node


def _graph(sources: dict[str, str] | None = None) -> dict[str, set[str]]:
    """Module → the glamdring_core modules it imports, from the package or from ``sources`` (name → code)."""
    if sources is None:
        sources = {_module_name(p): p.read_text() for p in PACKAGE.rglob("*.py")}
    modules = set(sources)
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, code in sources.items():
        for node in _all_imports(ast.parse(code)):
            targets = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module] + [f"{node.module}.{a.name}" for a in node.names] if node.module else [])
            graph[name].update(t for t in targets if t in modules and t != name)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycles_inside_glamdring_core():
    assert _cycles(_graph()) == []


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_a_type_only_import_cycle_counts():
    sources = {"pkg.a": "from pkg.b import B\n",
               "pkg.b": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.a import A\n"}
    assert _cycles(_graph(sources)) == [["pkg.a", "pkg.b"]]


def test_core_never_imports_the_cli():
    offenders = [m for m, deps in _graph().items() if not m.startswith("glamdring_core.cli")
                 and any(d.startswith("glamdring_core.cli") for d in deps)]
    assert offenders == []


def test_core_never_imports_a_plugin():
    """The core reaches plugins only through the registries (:mod:`glamdring_core.extend.registry`) and the contracts."""
    plugin_packages = ("glamdring_sim_", "glamdring_controller_", "glamdring_objective_")
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        for node in _all_imports(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            offenders += [f"{_module_name(path)}: {n}" for n in names if n.startswith(plugin_packages)]
    assert offenders == []


def test_no_private_names_imported_across_modules():
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        for node in _runtime_imports(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("glamdring_core"):
                offenders += [f"{_module_name(path)}: {node.module}.{a.name}" for a in node.names
                              if a.name.startswith("_") and not a.name.startswith("__")]
    assert offenders == []


@pytest.mark.timeout(300)  # bounds the fresh process too (subprocess.run ends it when the test is stopped)
@pytest.mark.parametrize("module", ["glamdring_core.pipeline.synthesis", "glamdring_core.pipeline.bundle_writer",
                                    "glamdring_core.training.group_training", "glamdring_core.api",
                                    "glamdring_core.experiments"])
def test_each_pipeline_module_imports_first(module):
    res = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
