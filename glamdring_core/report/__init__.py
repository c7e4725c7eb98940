"""What a person looks at: ``report.md``, the self-contained ``report.html``, the plots next to ``result.json``,
the Pareto-front figure and the rendered video.
"""

from glamdring_core.base.moved import forward_names

#: ``glamdring_core.report`` was a module: its names still resolve (with a DeprecationWarning) for one release.
__getattr__ = forward_names(__name__, "glamdring_core.report.markdown")
