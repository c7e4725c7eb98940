"""The extension face: hook specifications (:mod:`.hookspecs`), the plugin manager and per-kind registries
(:mod:`.registry`) and the typed contract of every plugin kind (:mod:`.contracts`). Plugins import this layer and the
layers below the pipeline, never the pipeline itself.
"""
