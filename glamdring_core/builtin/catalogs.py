"""Built-in catalogs plugin: registers the paper's actuator library as catalogue ``"default"``.

The TOML file ships as package data of ``glamdring_catalogs`` (directory ``catalogs/``); it is registered through the
same ``glamdring`` entry-point group as a third-party catalogue (``builtin_catalogs`` in pyproject.toml).
"""

from __future__ import annotations

from importlib.resources import files

from glamdring_core.extend.hookspecs import hookimpl


@hookimpl
def glamdring_register_catalogs(register):
    """Register ``"default"`` → ``glamdring_catalogs/default.toml`` (11 actuators, see docs/actuators.md)."""
    register("default", files("glamdring_catalogs") / "default.toml")
