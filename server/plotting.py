"""Matplotlib for files only: the one place that picks the non-interactive backend and
writes a figure (controller figures, experiment reports, compensation reports).

Matplotlib is imported on the first figure, not with this module: the experiment and
compensation modules import it, and their trial workers (which never draw) would otherwise
each spend most of a second on it at start-up."""

from __future__ import annotations

from pathlib import Path

__all__ = ["subplots", "save_figure"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # headless: servers, workers and CI have no display
    import matplotlib.pyplot as plt

    return plt


def subplots(*args, **kwargs):
    """``matplotlib.pyplot.subplots`` on the headless backend: (figure, axes)."""
    return _pyplot().subplots(*args, **kwargs)


def save_figure(fig, path: Path, dpi: int = 110) -> Path:
    """Lay out, write as PNG and release the figure."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    _pyplot().close(fig)
    return path
