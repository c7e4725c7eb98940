"""Plain helpers and constants shared by the tests (fixtures live in tests/conftest.py).

Import them one way: ``from tests.helpers import ...`` (pyproject.toml puts the repository root on ``sys.path`` for
pytest, so this works from a fresh clone with ``pytest`` or ``python -m pytest``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

#: A spec every body passes (wide band, loose power budget) at the smoke budget: a feasible bundle in seconds.
PERMISSIVE = """
[task]
v_min = 0.0
v_max = 5.0
p_max = 2000.0
objective = "speed"
[search]
K = {k}
group_size = 4
seed = {seed}
[training]
preset = "smoke"
"""


def stable_result(result: dict) -> dict:
    """result.json without wall-clock fields, provenance and the spec's source path (equal across runs and
    executors)."""
    r = json.loads(json.dumps(result))
    r.pop("wall_seconds", None)
    r.pop("provenance", None)
    r["spec"].pop("source", None)
    for group in r.get("training", []):
        group.pop("wall_seconds", None)
    return r


def tree_state(root: Path) -> dict[str, tuple[str, int, int]]:
    """``{relative path: (kind, size, mtime_ns)}`` of every entry under ``root`` (links not followed): equal before
    and after a test exactly when it added, removed, rewrote or touched nothing there."""
    state: dict[str, tuple[str, int, int]] = {}
    for p in [root, *root.rglob("*")]:
        st = p.lstat()
        kind = "link" if p.is_symlink() else "dir" if p.is_dir() else "file"
        state[str(p.relative_to(root))] = (kind, st.st_size if kind != "dir" else 0, st.st_mtime_ns)
    return state


#: The exit code of ``glamdring run`` for each result.json status: 0 = a feasible design, 3 = an infeasible answer.
EXIT_CODES = {"feasible": 0, "infeasible": 3}


def exit_matches_status(exit_code: int, out: Path) -> dict:
    """result.json of the run in ``out``, once its status is one of EXIT_CODES and ``exit_code`` is that status's
    code (for a run whose outcome is not known beforehand: an RL result at the smoke budget)."""
    result = json.loads((out / "result.json").read_text())
    assert result["status"] in EXIT_CODES, result["status"]
    assert exit_code == EXIT_CODES[result["status"]], (exit_code, result["status"])
    return result


def mutate_at(doc: Any, path: tuple, value: Any, delete: bool) -> Any:
    """``doc`` (a parsed JSON document) with the node at ``path`` replaced by ``value`` — or, when ``delete`` and
    its parent is a dict, removed; the empty path replaces the whole document."""
    if not path:
        return value
    node = doc
    for p in path[:-1]:
        node = node[p]
    if delete and isinstance(node, dict):
        node.pop(path[-1], None)
    else:
        node[path[-1]] = value
    return doc


def edited_a1(tmp_path: Path, name: str, edit) -> Path:
    """A copy of PyBullet's Unitree A1 URDF named ``name`` in ``tmp_path``, after ``edit(root)`` changed its XML
    tree (bad-robot-file tests)."""
    import xml.etree.ElementTree as ET

    import pybullet_data

    root = ET.parse(Path(pybullet_data.getDataPath()) / "a1" / "a1.urdf").getroot()
    edit(root)
    out = tmp_path / name
    ET.ElementTree(root).write(out)
    return out


def drop_a1_leg(root, leg: str = "RR") -> None:
    """``edited_a1`` edit: remove every link, joint and transmission of one leg."""
    for el in list(root):
        if el.tag in ("link", "joint", "transmission") and el.get("name", "").startswith(f"{leg}_"):
            root.remove(el)


def drop_a1_trunk(root) -> None:
    """``edited_a1`` edit: remove the trunk link."""
    root.remove(next(el for el in root.findall("link") if el.get("name") == "trunk"))


# A smoke design search with a 12-body screen (objective CoT, a permissive band): the ``screened_run`` fixture.
SCREEN_SPEC = """
[task]
v_min = 0.0
v_max = 5.0
p_max = 2000.0
objective = "cot"
[search]
K = 4
group_size = 4
seed = 0
screen = 12
finalists = 2
[training]
preset = "smoke"
"""
