"""The example third-party catalogue plugin, loaded through the real entry-point machinery (without pip install)."""

from __future__ import annotations

from pathlib import Path

import pytest

from glamdring_core.actuators import load_catalog, no_load_check
from glamdring_core.base.errors import DuplicatePluginError
from glamdring_core.extend import registry as plugins

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "plugins" / "glamdring-acme-catalog"


def test_acme_plugin_registers_through_entry_points(extra_entry_points):
    regs = extra_entry_points("acme", "glamdring_acme_catalog", str(EXAMPLE))
    assert "acme" in regs["catalog"].names() and "default" in regs["catalog"].names()
    assert regs["catalog"].entry("acme").plugin == "acme"
    cat = load_catalog("acme")
    assert cat.name == "acme" and cat.names() == ["ACME QDD-28", "ACME BDC-4"]
    assert all(r["ok"] and abs(r["rel_error"]) < 0.1 for r in no_load_check(cat))  # fictional but consistent
    qdd = cat.get("ACME QDD-28")
    assert qdd.max_torque(40.0) == pytest.approx(0.9 * 0.8 * (36 - 32) / 0.30)


def test_acme_not_registered_without_the_entry_point():
    assert "acme" not in plugins.registries(refresh=True)["catalog"].names()


def test_plugin_registering_default_again_is_a_duplicate(extra_entry_points, tmp_path):
    (tmp_path / "acme_dup_plugin.py").write_text(
        "from glamdring_core.extend.hookspecs import hookimpl\n\n"
        "@hookimpl\n"
        "def glamdring_register_catalogs(register):\n"
        "    register('default', 'elsewhere.toml')\n"
    )
    with pytest.raises(DuplicatePluginError) as info:
        extra_entry_points("acme_dup", "acme_dup_plugin", str(tmp_path))
    msg = str(info.value)
    assert "'default'" in msg and "builtin_catalogs" in msg and "acme_dup" in msg


def test_example_package_layout():
    pyproject = (EXAMPLE / "pyproject.toml").read_text()
    assert 'name = "glamdring-acme-catalog"' in pyproject
    assert '[project.entry-points.glamdring]' in pyproject and 'acme = "glamdring_acme_catalog"' in pyproject
    assert (EXAMPLE / "glamdring_acme_catalog" / "acme.toml").is_file()
