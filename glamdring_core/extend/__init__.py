"""The extension face: hook specifications (:mod:`.hookspecs`), the plugin manager and per-kind registries
(:mod:`.registry`), the typed contract of every plugin kind (:mod:`.contracts`) and how an executor's tasks report to
the driver (:mod:`.task_reports`). Plugins import this layer and the
layers below the pipeline, never the pipeline itself.
"""
