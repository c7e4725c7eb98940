"""Example third-party plugin: registers the actuator catalogue ``"acme"`` (a fictional vendor, for illustration).

Install with ``pip install examples/plugins/glamdring-acme-catalog``, then ``glamdring catalog list --catalog acme``.
"""

from __future__ import annotations

from importlib.resources import files

from glamdring_core.extend.hookspecs import hookimpl


@hookimpl
def glamdring_register_catalogs(register):
    """Register ``"acme"`` → this package's ``acme.toml`` (shipped as package data)."""
    register("acme", files(__package__) / "acme.toml")
