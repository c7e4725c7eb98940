"""A result bundle once written: its ``result.json`` as typed records, content checks of its artefacts, the
manifest, loading without executing code from it, the ONNX actor and the torch-free deploy runtime.
"""
