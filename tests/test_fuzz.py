"""Fuzz tests (hypothesis): random specs, catalogues and bundle files give exit 0, 2 or 3 — never a traceback, never
a write outside the run directory, never a hang.

Examples are bounded and derandomised (the same cases every CI run; ``HYPOTHESIS_PROFILE=deep`` draws more and new
ones locally; ``FUZZ_BUNDLE_EXAMPLES`` / ``FUZZ_CACHE_EXAMPLES`` raise the bundle and resume-cache counts).
"""

from __future__ import annotations

import json
import os
import shutil
import tomllib
from pathlib import Path
from typing import Any

import attrs
import pytest
import tomli_w
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from glamdring_core.cli import main
from glamdring_core.spec.loader import _SCHEMA
from glamdring_core.spec.presets import TrainingConfig
from tests.helpers import mutate_at

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CATALOG = REPO / "catalogs" / "default.toml"

settings.register_profile("ci", max_examples=40, derandomize=True, deadline=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.register_profile("deep", max_examples=500, deadline=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

#: Scalars a hostile file may hold: huge/negative/non-finite numbers, odd strings, lists, nested tables.
SCALARS = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 1e-300, 1e300, 4096, 0.5, 2.0]),
    st.text(max_size=12),
    st.lists(st.integers(min_value=-5, max_value=5000), max_size=4),
)
VALUES = st.one_of(SCALARS, st.dictionaries(st.text(max_size=6), SCALARS, max_size=3))

_KNOWN_KEYS = sorted({f.key for _, fields in _SCHEMA.values() for f in fields})
_TRAINING_KEYS = [f.name for f in attrs.fields(TrainingConfig)]


def _tables() -> st.SearchStrategy[dict[str, Any]]:
    keys = st.one_of(st.sampled_from(_KNOWN_KEYS), st.text(min_size=1, max_size=8))
    table = st.dictionaries(keys, VALUES, max_size=4)
    overrides = st.dictionaries(st.sampled_from(_TRAINING_KEYS), VALUES, max_size=3)
    training = st.fixed_dictionaries({}, optional={"preset": st.sampled_from(["smoke", "quick", "nope"]),
                                                   "overrides": overrides})
    return st.dictionaries(st.sampled_from([*_SCHEMA, "bogus"]), table, max_size=4).flatmap(
        lambda d: training.map(lambda t: {**d, "training": t} if "training" in d else d))


def _invoke(args: list[str]) -> tuple[int, str]:
    res = CliRunner().invoke(main, args, catch_exceptions=False)  # an exception escapes → the test fails
    return res.exit_code, res.stderr


def _one_line_or_ok(code: int, err: str, allowed: tuple[int, ...] = (0, 2)) -> None:
    assert code in allowed, err
    assert "Traceback" not in err
    if code == 2:
        lines = [ln for ln in err.splitlines() if ln.startswith(("error:", "Error:"))]
        assert len(lines) >= 1 and all(len(ln) <= 420 for ln in lines), err


def _tree(root: Path, skip: Path | None = None) -> dict[str, float]:
    """Every file under ``root`` (outside ``skip``) with its mtime: what a command must not change."""
    out = {}
    for dirpath, _dirnames, filenames in os.walk(root):
        if skip is not None and Path(dirpath).resolve().is_relative_to(skip.resolve()):
            continue
        for n in filenames:
            p = Path(dirpath) / n
            out[str(p)] = p.lstat().st_mtime_ns
    return out


@given(doc=_tables())
def test_random_specs_validate_or_fail_cleanly(tmp_path, doc):
    spec = tmp_path / "spec.toml"
    try:
        spec.write_text(tomli_w.dumps(doc))
    except (TypeError, ValueError):  # a document TOML cannot hold (e.g. NaN keys): write it raw
        spec.write_text(json.dumps(doc))
    _one_line_or_ok(*_invoke(["validate", str(spec)]))


_CATALOG = tomllib.loads(DEFAULT_CATALOG.read_text())
_FIELDS = sorted({k for a in _CATALOG["actuators"] for k in a})


@given(index=st.integers(min_value=0, max_value=len(_CATALOG["actuators"]) - 1), field=st.sampled_from(_FIELDS),
       value=st.one_of(st.none(), VALUES))
def test_random_catalogue_fields_fail_cleanly(tmp_path, index, field, value):
    data = json.loads(json.dumps(_CATALOG))
    if value is None:
        data["actuators"][index].pop(field, None)
    else:
        data["actuators"][index][field] = value
    catalog = tmp_path / "cat.toml"
    try:
        catalog.write_text(tomli_w.dumps(data))
    except (TypeError, ValueError):
        catalog.write_bytes(b"\x00not toml")
    spec = tmp_path / "spec.toml"
    spec.write_text(f'[catalog]\nname = "{catalog}"\n')
    _one_line_or_ok(*_invoke(["validate", str(spec)]))
    _one_line_or_ok(*_invoke(["bounds", str(spec), "--json"]), allowed=(0, 2, 3))


def _paths(data: Any, prefix: tuple = (), depth: int = 4) -> list[tuple]:
    """Every JSON path (keys and indices) down to ``depth``, at most 3 list items each."""
    out = [prefix]
    if depth == 0:
        return out
    if isinstance(data, dict):
        for k, v in data.items():
            out += _paths(v, (*prefix, k), depth - 1)
    elif isinstance(data, list):
        for i, v in enumerate(data[:3]):
            out += _paths(v, (*prefix, i), depth - 1)
    return out


BUNDLE_FILES = ["result.json", "policy.json"]
JSON_VALUES = st.one_of(st.none(), st.booleans(), st.integers(min_value=-(10**12), max_value=10**12),
                        st.floats(allow_nan=False, allow_infinity=False), st.text(max_size=8),
                        st.lists(st.integers(min_value=-3, max_value=3), max_size=3), st.just({}), st.just([]))


def _tampered_copy(bundle_src: Path, root: Path, names: list[str], depth: int, data: Any) -> tuple[Path, Path]:
    """(root, bundle): a copy of ``bundle_src`` in ``root/bundle`` with one drawn file of ``names`` changed at one
    drawn JSON path (down to ``depth``): replaced by a drawn value, or the key deleted."""
    bundle = root / "bundle"
    shutil.copytree(bundle_src, bundle)
    name = data.draw(st.sampled_from(names))
    doc = json.loads((bundle / name).read_text())
    path = data.draw(st.sampled_from(_paths(doc, depth=depth)))
    doc = mutate_at(doc, path, data.draw(JSON_VALUES), data.draw(st.booleans()))
    (bundle / name).write_text(json.dumps(doc))
    return root, bundle


@pytest.mark.timeout(900)
@settings(max_examples=int(os.environ.get("FUZZ_BUNDLE_EXAMPLES", "25")))
@given(data=st.data())
def test_tampered_bundle_files_fail_cleanly_and_never_write_outside(feasible_bundle, tmp_path_factory, data):
    root, bundle = _tampered_copy(feasible_bundle, tmp_path_factory.mktemp("fuzz"), BUNDLE_FILES, 4, data)
    (root / "outside.txt").write_text("untouched")
    before = _tree(root, skip=bundle)
    command = data.draw(st.sampled_from([["evaluate", str(bundle), "--seconds", "0.3", "--json"],
                                         ["report", str(bundle)]]))
    _one_line_or_ok(*_invoke(command), allowed=(0, 2, 3))
    assert _tree(root, skip=bundle) == before


@pytest.mark.timeout(900)
@settings(max_examples=int(os.environ.get("FUZZ_CACHE_EXAMPLES", "10")))
@given(data=st.data())
def test_tampered_resume_caches_fail_cleanly(feasible_bundle, tmp_path_factory, data):
    from tests.helpers import PERMISSIVE

    root, bundle = _tampered_copy(feasible_bundle, tmp_path_factory.mktemp("fuzzcache"),
                                  ["bounds.json", "variants.json", "fingerprint.json"], 3, data)
    spec = root / "spec.toml"
    spec.write_text(PERMISSIVE.format(k=4, seed=0))
    before = _tree(root, skip=bundle)
    _one_line_or_ok(*_invoke(["run", str(spec), "--out", str(bundle), "--workers", "1", "--quiet"]),
                    allowed=(0, 2, 3))
    assert _tree(root, skip=bundle) == before
