"""Deprecated import path: its names moved to
:mod:`glamdring_core.training.policy_files`, :mod:`glamdring_core.bundle.policy_meta`
(this alias goes in the next release)."""

from glamdring_core.base.moved import forward_names

__getattr__ = forward_names(__name__, "glamdring_core.training.policy_files", "glamdring_core.bundle.policy_meta")
