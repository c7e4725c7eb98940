"""glamdring core: hook specifications, plugin registries, spec files and the synthesis pipeline (Algorithm 1).

Importing the package registers the gymnasium env ``glamdring/CPGQuadruped-v0`` (:mod:`glamdring_core.gym_env`), so
``gymnasium.make("glamdring/CPGQuadruped-v0")`` works after ``import glamdring_core``.
"""

import gymnasium

__version__ = "0.1.0"

GYM_ENV_ID = "glamdring/CPGQuadruped-v0"


def _register_gym_env() -> None:
    """Register :data:`GYM_ENV_ID` by its import path (the env module itself is imported only on ``make``)."""
    if GYM_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=GYM_ENV_ID, entry_point="glamdring_core.gym_env:CPGQuadrupedEnv")


_register_gym_env()
