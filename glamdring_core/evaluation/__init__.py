"""Post-training evaluation rollouts (Algorithm 1 line 16, ``LogEnvelope``): velocity, power and the joint
operating points of a trained policy on its variants.
"""

from glamdring_core.base.moved import forward_names

#: ``glamdring_core.evaluation`` was a module: its names still resolve (with a DeprecationWarning) for one release.
__getattr__ = forward_names(__name__, "glamdring_core.evaluation.rollouts")
