"""PPO training of a group's morphology-conditioned CPG policy (Algorithm 1 lines 6–15): the PPO set-up and
rollout collection, the group job and its loop, callbacks, the learning log, checkpoint selection, remote
executors' file transport, policy files and the morphology-conditioned prior.
"""

from glamdring_core.base.moved import forward_names

#: ``glamdring_core.training`` was a module: its names still resolve (with a DeprecationWarning) for one release.
__getattr__ = forward_names(__name__, "glamdring_core.training.group_training")
