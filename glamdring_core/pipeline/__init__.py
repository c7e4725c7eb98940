"""The synthesis stages in order: a run's context, the zero-shot screen, the design search, the paper's
Algorithm 1 (:mod:`.synthesis`), the design-space map and the writing of the result bundle.
"""
