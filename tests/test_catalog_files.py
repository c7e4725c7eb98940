"""The default catalogue's contents and provenance, malformed catalogue files, and the ``catalog`` CLI."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from glamdring_core.actuators import (
    NO_LOAD_CHECK_EXCEPTIONS,
    NO_LOAD_CHECK_TOLERANCE,
    load_catalog,
    load_catalog_file,
    no_load_check,
)
from glamdring_core.base.errors import CatalogError
from glamdring_core.cli.catalog import catalog as catalog_cli

FIELDS = ("name", "vendor", "family", "gear_ratio", "kt", "kt_side", "resistance", "resistance_convention", "voltage",
          "efficiency", "i_max", "peak_torque", "rated_torque", "no_load_speed", "mass", "cost", "sources", "derived")


@pytest.fixture(scope="module")
def default():
    return load_catalog("default")


# -- the default catalogue -------------------------------------------------------------------------------------------


def test_default_catalogue_is_the_papers_library(default):
    assert len(default) == 11
    qdd = [a for a in default if a.family == "qdd"]
    brushed = [a for a in default if a.family == "brushed_dc"]
    assert len(qdd) == 9 and len(brushed) == 2
    assert {"T-Motor", "Unitree", "Xiaomi", "RobStride"} == {a.vendor for a in qdd}
    assert {"GO-M8010-6", "RobStride 04", "MX-64", "MX-106"} <= set(default.names())
    peaks = [a.peak_torque for a in qdd]
    assert 8.0 <= min(peaks) <= 10.0 and max(peaks) == 120.0  # paper: 8–120 N·m
    assert all(3.5 <= a.peak_torque <= 12.0 for a in brushed)  # paper: 3.5–12 N·m


def test_every_figure_has_a_source_and_every_derivation_a_formula(default):
    text = (default.source and open(default.source, encoding="utf-8").read()) or ""
    for a in default:
        assert a.sources, a.name
        assert "efficiency" in a.derived, a.name  # no source gives η
        for field, formula in a.derived.items():
            assert field in FIELDS and len(formula) > 10, (a.name, field)
    assert "[sources]" in text


def _rule_values(a):
    """Recompute the documented rules of catalogs/default.toml for one unit (rel. tolerance 1e-3)."""
    d = a.derived
    checks = []
    if d.get("resistance", "").startswith("R-STALL"):
        checks.append((a.resistance, a.efficiency * a.kt_joint * a.voltage / a.peak_torque))
    if d.get("i_max", "").startswith("I-PEAK"):
        checks.append((a.i_max, a.peak_torque / (a.efficiency * a.kt_joint)))
    if d.get("mass", "").startswith("MASS"):
        checks.append((a.mass, a.peak_torque / 44.74))
    if d.get("rated_torque", "").startswith("RATED"):
        checks.append((a.rated_torque, 0.3431 * a.peak_torque))
    if d.get("cost", "").startswith("COST"):
        checks.append((a.cost, 35.78 * a.peak_torque ** 0.3253, 0.51))  # rounded to whole USD in the file
    if d.get("i_max", "").startswith("I-RMS"):
        peak = float(re.search(r"([\d.]+) A_pk", d["i_max"]).group(1))
        checks.append((a.i_max, peak / math.sqrt(2)))
    if "kt" in d:
        checks.append((a.kt_joint, a.voltage / a.no_load_speed))
    return checks


def test_derived_figures_reproduce_their_stated_rules(default):
    n = 0
    for a in default:
        for got, expected, *abs_tol in _rule_values(a):
            assert got == pytest.approx(expected, rel=2e-3, abs=abs_tol[0] if abs_tol else 0.0), a.name
            n += 1
    assert n >= 20


def test_median_rules_match_the_published_figures(default):
    published_mass = [a.peak_torque / a.mass for a in default if a.family == "qdd" and "mass" not in a.derived]
    assert len(published_mass) == 7 and sorted(published_mass)[3] == pytest.approx(44.74, rel=1e-3)
    ratios = [a.rated_torque / a.peak_torque for a in default if "rated_torque" not in a.derived]
    assert len(ratios) == 8
    s = sorted(ratios)
    assert (s[3] + s[4]) / 2 == pytest.approx(0.3431, rel=1e-3)


def test_no_load_speed_check(default):
    """V/Kt_joint predicts the datasheet no-load speed within 15 %, except the listed units (each within its bound)."""
    rows = {r["actuator"]: r for r in no_load_check(default)}
    checked = [r for r in rows.values() if r["independent"]]
    assert len(checked) == 9  # AK60-6 (no-load derived) and GO-M8010-6 (Kt derived) are true by construction
    for r in checked:
        if r["actuator"] in NO_LOAD_CHECK_EXCEPTIONS:
            assert NO_LOAD_CHECK_TOLERANCE < abs(r["rel_error"]) <= NO_LOAD_CHECK_EXCEPTIONS[r["actuator"]][0]
        else:
            assert abs(r["rel_error"]) <= NO_LOAD_CHECK_TOLERANCE, r
        assert r["ok"]
    assert set(NO_LOAD_CHECK_EXCEPTIONS) <= set(rows)


def test_published_efficiency_ratio_supports_default(default):
    """τ_peak/(Kt_joint·I_peak) of units publishing all three lies in [0.7, 1]: η = 0.9 is the right order."""
    for a in default:
        if a.derived.get("i_max", "I-RMS").startswith("I-RMS"):
            ratio = a.peak_torque / (a.kt_joint * a.i_max)
            assert 0.7 <= ratio <= 1.0, (a.name, ratio)


# -- malformed catalogue files ---------------------------------------------------------------------------------------

_GOOD = """\
[catalog]
name = "t"

[sources]
S1 = "a datasheet"

[[actuators]]
name = "A"
vendor = "V"
family = "qdd"
gear_ratio = 9.0
kt = 2.1
kt_side = "joint"
resistance = 0.16
resistance_convention = "line_to_line"
voltage = 48.0
efficiency = 0.9
i_max = 60.0
peak_torque = 100.0
rated_torque = 40.0
no_load_speed = 21.0
mass = 1.4
cost = 150.0
sources = ["S1"]

[actuators.derived]
efficiency = "assumed 0.9"
"""

_SECOND = _GOOD.split("[[actuators]]")[1].split("[actuators.derived]")[0].replace('name = "A"', 'name = "B"')

MALFORMED = {
    "syntax": (_GOOD.replace("kt = 2.1", "kt = = 2.1"), "line 12", "TOML syntax"),
    "missing_key": (_GOOD.replace("gear_ratio = 9.0\n", ""), "actuators[0].gear_ratio", "missing required key"),
    "unknown_key": (_GOOD.replace("gear_ratio =", "gear_ration ="), "actuators[0].gear_ration", "did you mean 'gear_ratio'"),
    "wrong_type": (_GOOD.replace("kt = 2.1", 'kt = "2.1"'), "actuators[0].kt", "expected a number"),
    "negative": (_GOOD.replace("resistance = 0.16", "resistance = -0.16"), "actuators[0].resistance", "out of range"),
    "efficiency": (_GOOD.replace("efficiency = 0.9", "efficiency = 1.2"), "actuators[0].efficiency", "out of range"),
    "duplicate": (_GOOD.replace("[actuators.derived]", "[[actuators]]" + _SECOND + "\n[actuators.derived]", 1)
                  .replace('name = "B"', 'name = "A"'), "actuators[1].name", "duplicate name"),
    "family": (_GOOD.replace('family = "qdd"', 'family = "bldc"'), "actuators[0].family", "not an allowed value"),
    "rated_above_peak": (_GOOD.replace("rated_torque = 40.0", "rated_torque = 140.0"), "actuators[0].rated_torque",
                         "rated torque above peak torque"),
    "unknown_source": (_GOOD.replace('sources = ["S1"]', 'sources = ["S2"]'), "actuators[0].sources",
                       "unknown source id 'S2'"),
    "brushed_phase": (_GOOD.replace('family = "qdd"', 'family = "brushed_dc"').replace('"line_to_line"', '"phase"'),
                      "actuators[0].resistance_convention", "one winding"),
    "top_level": (_GOOD.replace("[[actuators]]", "[[actuator]]").replace("[actuators.derived]", "[actuator.derived]"),
                  "actuator", "did you mean 'actuators'"),
    "bool_as_number": (_GOOD.replace("mass = 1.4", "mass = true"), "actuators[0].mass", "expected a number"),
    "derived_field": (_GOOD.replace('efficiency = "assumed 0.9"', 'efficiency = "assumed 0.9"\nmas = "guess"'),
                      "actuators[0].derived", "unknown field 'mas'"),
}


def test_good_file_loads(tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(_GOOD + "\n[[actuators]]" + _SECOND)
    cat = load_catalog_file(path)
    assert cat.name == "t" and cat.names() == ["A", "B"] and cat.source == str(path)
    assert load_catalog(str(path)).names() == ["A", "B"]


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_catalogue_rejected_naming_the_field(tmp_path, case):
    text, field, problem = MALFORMED[case]
    path = tmp_path / f"{case}.toml"
    path.write_text(text)
    with pytest.raises(CatalogError) as info:
        load_catalog_file(path)
    msg = str(info.value)
    assert str(path) in msg
    assert info.value.field == field, msg
    assert problem in msg
    assert "allowed:" in msg


def test_missing_file(tmp_path):
    with pytest.raises(CatalogError, match="file not found"):
        load_catalog(str(tmp_path / "nope.toml"))


# -- CLI -------------------------------------------------------------------------------------------------------------


def _run(*args):
    return CliRunner().invoke(catalog_cli, list(args))


def test_cli_list_json_every_field_and_sources():
    res = _run("list", "--json")
    assert res.exit_code == 0, res.output
    units = json.loads(res.output)
    assert len(units) == 11
    for u in units:
        for f in FIELDS:
            assert f in u, (u["name"], f)
        assert u["sources"] and isinstance(u["sources"], list)
        assert u["model"]["stall_torque"] > 0


def test_cli_list_table_and_show():
    res = _run("list")
    assert res.exit_code == 0 and "GO-M8010-6" in res.output and "RobStride 04" in res.output
    res = _run("show", "MX-64", "--json")
    assert res.exit_code == 0 and json.loads(res.output)["gear_ratio"] == 200.0
    res = _run("show", "MX-6")
    assert res.exit_code == 2 and "MX-64" in res.output


def test_cli_envelope_json_values():
    res = _run("envelope", "RobStride 04", "--speeds", "0,20,22,30", "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert out["actuator"] == "RobStride 04" and out["speeds"] == [0.0, 20.0, 22.0, 30.0]
    assert out["max_torque"] == pytest.approx([120.0, 70.875, 21.2625, 0.0])
    assert out["rated_torque"] == pytest.approx([40.0, 40.0, 21.2625, 0.0])
    bad = _run("envelope", "RobStride 04", "--speeds", "0,fast", "--json")
    assert bad.exit_code == 2 and "--speeds" in bad.output


def test_cli_plot_writes_png(tmp_path):
    out = tmp_path / "env.png"
    res = _run("plot", "--out", str(out))
    assert res.exit_code == 0, res.output
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_cli_assign(tmp_path):
    pts = tmp_path / "points.json"
    pts.write_text(json.dumps({"hip_roll": [[1.0, 2.0]], "hip_pitch": [[5.0, 10.0]], "knee": [[9.0, 200.0]]}))
    res = _run("assign", str(pts), "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert out["ok"] is False and out["actuators"]["hip_pitch"] == "CyberGear" and out["actuators"]["knee"] is None
    assert "no catalogue motor covers joint knee" in out["messages"][0]
    pts.write_text("{not json")
    assert _run("assign", str(pts)).exit_code == 2
    bad_cat = _run("list", "--catalog", "nonexistent")
    assert bad_cat.exit_code == 2 and "default" in bad_cat.output


def test_cli_check_lists_published_and_derived_figures_and_every_point_within_tolerance():
    res = _run("check", "--json")
    assert res.exit_code == 0, res.output
    rows = {r["actuator"]: r for r in json.loads(res.output)}
    assert set(rows) == set(load_catalog("default").names())
    for name, r in rows.items():
        a = load_catalog("default").get(name)
        assert set(r["published"]) | set(r["derived"]) >= {"kt", "resistance", "peak_torque", "no_load_speed"}
        assert not set(r["published"]) & set(r["derived"]) and r["derived"] == {
            k: v for k, v in a.derived.items() if k in r["derived"]}
        assert r["points"] and all(p["ok"] and abs(p["rel_error"]) <= p["tolerance"] for p in r["points"]), r
    # the points are the model's: RobStride 04's no-load V/Kt_joint against its datasheet 200 rpm
    nl = next(p for p in rows["RobStride 04"]["points"] if p["point"] == "no_load_speed")
    assert nl["published"] == pytest.approx(20.94) and nl["rel_error"] == pytest.approx(0.092, abs=0.005)
    # a derived figure is never checked against itself (AK60-6's no-load speed comes from V/(N·Kt))
    assert "no_load_speed" not in [p["point"] for p in rows["AK60-6"]["points"]]


def test_cli_check_exits_1_on_a_figure_the_model_does_not_reproduce(tmp_path):
    text = (Path(__file__).resolve().parents[1] / "catalogs" / "default.toml").read_text()
    assert "no_load_speed = 20.94" in text
    path = tmp_path / "edited.toml"
    path.write_text(text.replace("no_load_speed = 20.94", "no_load_speed = 30.0", 1))
    res = _run("check", "--catalog", str(path), "--json")
    assert res.exit_code == 1
    bad = [(r["actuator"], p["point"]) for r in json.loads(res.output) for p in r["points"] if not p["ok"]]
    assert bad == [("RobStride 03", "no_load_speed")]
    assert "OUTSIDE" in _run("check", "--catalog", str(path)).output
