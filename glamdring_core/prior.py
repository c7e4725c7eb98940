"""Deprecated import path: moved to :mod:`glamdring_core.training.prior` (this alias goes in the next release)."""

from glamdring_core.base.moved import alias_module

alias_module(__name__, "glamdring_core.training.prior")
