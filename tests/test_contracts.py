"""One contract suite per plugin kind, parametrised over every registered plugin of that kind: a new plugin (built in
or third party, installed through the ``glamdring`` entry-point group) gets the whole suite for free."""

from __future__ import annotations

import pytest

from glamdring_core.extend import registry as plugins
from glamdring_core.verify import plugin_contracts
from glamdring_robot_quadruped.description import build_robot


def _names(kind: str) -> list[str]:
    return plugins.registry(kind).names()


@pytest.fixture(scope="module")
def robots():
    return [build_robot((0.2, 0.22)), build_robot((0.4, 0.38))]


def test_every_kind_has_a_builtin():
    for kind in plugins.KINDS:
        assert _names(kind), f"no {kind} registered"


@pytest.mark.parametrize("name", _names("simulator"))
def test_simulator_contract(name, robots):
    plugin_contracts.check_simulator(plugins.registry("simulator").get(name), robots)


@pytest.mark.parametrize("name", _names("controller"))
def test_controller_contract(name):
    plugin_contracts.check_controller_factory(plugins.registry("controller").get(name))


@pytest.mark.parametrize("name", _names("robot"))
def test_robot_family_contract(name):
    plugin_contracts.check_robot_family(plugins.registry("robot").get(name))


@pytest.mark.parametrize("name", _names("sampler"))
def test_sampler_contract(name):
    plugin_contracts.check_sampler(plugins.registry("sampler").get(name))


@pytest.mark.parametrize("name", _names("objective"))
def test_objective_contract(name):
    obj = plugins.registry("objective").get(name)
    plugin_contracts.check_objective(obj)
    assert obj.name == name, "an objective is registered under its own name"


@pytest.mark.parametrize("name", _names("catalog"))
def test_catalog_contract(name):
    plugin_contracts.check_catalog(name)


@pytest.mark.parametrize("name", [n for n in _names("executor") if n != "ray"])
def test_executor_contract(name):
    plugin_contracts.check_executor(plugins.registry("executor").get(name))


def test_ray_executor_contract():
    pytest.importorskip("ray")
    plugin_contracts.check_executor(plugins.registry("executor").get("ray"), workers=1)


def test_a_check_names_the_violated_clause():
    class NoDirection:
        name = "broken"
        direction = "up"

        def score(self, metrics):
            return 1.0

    with pytest.raises(AssertionError, match="direction 'up' must be 'max' or 'min'"):
        plugin_contracts.check_objective(NoDirection())
