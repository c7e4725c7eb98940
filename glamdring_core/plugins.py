"""Deprecated import path: its names moved to
:mod:`glamdring_core.extend.registry`
(this alias goes in the next release)."""

from glamdring_core.base.moved import forward_names

__getattr__ = forward_names(__name__, "glamdring_core.extend.registry")
