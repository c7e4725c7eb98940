"""Figure helpers every plot of glamdring uses: the allowed file suffixes, a checked output path, a figure with the
house style (:func:`subplots`) and writing it out or returning it for a notebook (:func:`finish`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from glamdring_core.base.atomic_io import atomic_path, refuse_nul, refuse_special
from glamdring_core.base.errors import GlamdringError

#: Figure formats glamdring writes (chosen by the file's suffix).
PLOT_SUFFIXES = (".png", ".pdf", ".svg")



def check_plot_path(path: str | Path, option: str = "--plot") -> Path:
    """``path`` as a figure file: a suffix of :data:`PLOT_SUFFIXES`, no NUL byte, not an existing FIFO, device or
    directory (:class:`~glamdring_core.base.errors.GlamdringError` otherwise, before anything is computed)."""

    refuse_nul(path, option)
    p = Path(path)
    if p.suffix.lower() not in PLOT_SUFFIXES:
        raise GlamdringError(f"{option} {str(path)[:200]}: unsupported figure format {p.suffix or '(no suffix)'!r}; "
                             f"allowed: {', '.join(PLOT_SUFFIXES)}")
    refuse_special(p)
    return p



def finish(fig: Any, path: Path | None, dpi: float = 110) -> Any:
    """Write ``fig`` to ``path`` (the format from its suffix: .png, .pdf, .svg) and return the path; with
    ``path=None`` return the figure itself (for a notebook)."""
    if path is None:
        return fig

    check_plot_path(path, "figure")

    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=dpi)
    return path



def subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float] = (6.4, 4.8), dpi: float = 100,
             constrained_layout: bool = False, **subplot_kw: Any) -> tuple[Any, Any]:
    """``(figure, axes)`` like ``pyplot.subplots``, but a bare :class:`matplotlib.figure.Figure` that pyplot does not
    track: no backend is chosen (``savefig`` picks the writer from the file type: PNG, PDF, SVG) and a notebook's
    inline plotting is left alone. Returned figures display in Jupyter as they are."""
    from matplotlib.figure import Figure  # deferred: matplotlib (drawing a figure)

    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained" if constrained_layout else None)
    return fig, fig.subplots(nrows, ncols, **subplot_kw)
