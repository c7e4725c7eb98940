"""glamdring plugin ``controller_hopf``: the paper's Hopf CPG controller family, registered as ``"hopf"``.

The implementation lives in submodules: :mod:`.config` (constants, layout), :mod:`.dynamics` (the coupled
oscillator equation), :mod:`.joint_map` (affine readout), :mod:`.cpg` (the batched controller) and
:mod:`.trace` (open-loop traces). Conventions and derivations: ``docs/cpg.md``.
"""

from __future__ import annotations

from glamdring_controller_hopf.config import ACTION_DIM, ACTION_NAMES, OBS_DIM, HopfConfig
from glamdring_controller_hopf.cpg import HopfCPG, open_loop_targets
from glamdring_controller_hopf.trace import CPGTrace, default_stance, measured_frequency
from glamdring_core.env.gaits import canonical_phase_matrix
from glamdring_core.extend.hookspecs import hookimpl

__all__ = [
    "ACTION_DIM", "ACTION_NAMES", "OBS_DIM", "HopfConfig", "HopfCPG", "CPGTrace", "open_loop_targets",
    "canonical_phase_matrix", "default_stance", "measured_frequency",
]


@hookimpl
def glamdring_register_controllers(register) -> None:
    """Register the Hopf CPG family as ``"hopf"`` (factory :class:`HopfCPG`)."""
    register("hopf", HopfCPG)
