"""The core's own plugins, registered through the `glamdring` entry-point group like any third party's: the
default actuator catalogue, the `lhs` morphology sampler and the `local` and `ray` executors.
"""
