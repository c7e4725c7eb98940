"""The synthesis specification: the TOML loader and its validation (:mod:`.loader`), the frozen data of a
validated spec (:mod:`.model`) and the training presets (:mod:`.presets`).
"""
