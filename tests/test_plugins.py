"""Plugin registries: built-ins come through entry points; duplicates, unknown names, disabled plugins, bad hooks."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from glamdring_core.base.errors import DuplicatePluginError, PluginError, UnknownPluginError
from glamdring_core.cli import main
from glamdring_core.extend import hookspecs
from glamdring_core.extend import registry as plugins
from glamdring_core.extend.hookspecs import hookimpl

DOCS = Path(__file__).resolve().parents[1] / "docs" / "plugins.md"


class _DupObjective:
    @hookimpl
    def glamdring_register_objectives(register):
        register("speed", object())


class _NewObjective:
    @hookimpl
    def glamdring_register_objectives(register):
        register("stability", object())


class _Misspelled:
    @hookimpl
    def glamdring_register_objective(register):  # missing "s": check_pending must reject it
        pass


def test_builtins_registered_through_entry_points():
    regs = plugins.registries(refresh=True)
    assert {"speed", "cot", "payload"} <= set(regs["objective"].names())
    assert {"local", "ray"} <= set(regs["executor"].names())
    assert regs["objective"].entry("cot").plugin == "objective_cot"


def test_registry_duplicate_names_both_plugins():
    reg = plugins.Registry("catalog")
    reg.add("default", 1, "builtin_catalogs")
    with pytest.raises(DuplicatePluginError) as info:
        reg.add("default", 2, "acme")
    assert "builtin_catalogs" in str(info.value) and "acme" in str(info.value)


def test_duplicate_across_plugins_via_pluggy():
    pm = plugins.get_plugin_manager(extra_plugins={"dup_plugin": _DupObjective})
    with pytest.raises(DuplicatePluginError) as info:
        plugins.collect(pm)
    assert "objective_cot" in str(info.value) and "dup_plugin" in str(info.value)


def test_extra_plugin_registers_and_unregisters():
    pm = plugins.get_plugin_manager(extra_plugins={"new_obj": _NewObjective})
    assert "stability" in plugins.collect(pm)["objective"]
    pm.unregister(name="new_obj")
    assert "stability" not in plugins.collect(pm)["objective"]


def test_unknown_name_lists_available():
    with pytest.raises(UnknownPluginError) as info:
        plugins.registry("objective").get("fastest")
    msg = str(info.value)
    assert "fastest" in msg and "cot" in msg and "speed" in msg and "payload" in msg


def test_unknown_kind():
    with pytest.raises(PluginError):
        plugins.registry("gearbox")


def test_misspelled_hookimpl_fails_fast():
    with pytest.raises(PluginError) as info:
        plugins.get_plugin_manager(extra_plugins={"typo": _Misspelled})
    assert "glamdring_register_objective" in str(info.value)


def test_disable_plugins_env(monkeypatch):
    monkeypatch.setenv(plugins.DISABLE_ENV, "objective_cot, builtin_executors")
    regs = plugins.registries(refresh=True)
    assert not {"speed", "cot", "payload"} & set(regs["objective"].names())  # installed third-party ones may remain
    assert not {"local", "ray"} & set(regs["executor"].names())
    assert "mujoco" in regs["simulator"]
    monkeypatch.delenv(plugins.DISABLE_ENV)
    assert "cot" in plugins.registries(refresh=True)["objective"]


def test_cli_plugins_json_lists_every_builtin():
    result = CliRunner().invoke(main, ["plugins", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    names = {p["name"] for p in data["plugins"]}
    for builtin in ("builtin_catalogs", "builtin_samplers", "builtin_executors", "sim_mujoco", "sim_pybullet",
                    "controller_hopf", "objective_cot"):
        assert builtin in names
    assert set(data["by_kind"]) == set(plugins.KINDS)


def test_every_hook_documented_with_signature():
    text = DOCS.read_text()
    hooks = [n for n in dir(hookspecs) if n.startswith("glamdring_register_")]
    assert len(hooks) == len(plugins.KINDS)
    for name in hooks:
        assert re.search(rf"`{name}\(register\)`", text), f"{name}(register) not documented in docs/plugins.md"
        assert getattr(hookspecs, name).__doc__.strip(), name
