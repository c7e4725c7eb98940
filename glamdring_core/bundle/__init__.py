"""A result bundle once written: its ``result.json`` as typed records, content checks of its artefacts, the
manifest, loading without executing code from it, the ONNX actor and the torch-free deploy runtime.
"""

from glamdring_core.base.moved import forward_names

#: ``glamdring_core.bundle`` was a module: its names still resolve (with a DeprecationWarning) for one release.
__getattr__ = forward_names(__name__, "glamdring_core.bundle.load", "glamdring_core.verify.bundle_evaluation")
