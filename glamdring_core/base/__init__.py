"""The lowest layer, imported by every other one and importing none of them: domain errors, defensive input
reading, the numeric ranges of options, JSON schemas and atomic file I/O of a run directory, provenance, progress
bars, the generic joint layout (:class:`~glamdring_core.base.layout.JointLayout`) and Pareto fronts.
"""
