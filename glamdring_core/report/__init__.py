"""What a person looks at: ``report.md``, the self-contained ``report.html``, the plots next to ``result.json``,
the Pareto-front figure and the rendered video.
"""
