"""The synthesis specification: the TOML loader and its validation (:mod:`.loader`), the frozen data of a
validated spec (:mod:`.model`), the training presets (:mod:`.presets`), a spec written back as TOML
(:mod:`.resolved`) and a run directory's fingerprint (:mod:`.fingerprint`).
"""

from glamdring_core.base.moved import forward_names

#: ``glamdring_core.spec`` was a module: its names still resolve (with a DeprecationWarning) for one release.
__getattr__ = forward_names(__name__, "glamdring_core.spec.loader")
