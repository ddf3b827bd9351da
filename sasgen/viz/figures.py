"""Matplotlib figures without pyplot: no global backend switch, a shared resolution.

Library code draws on :class:`matplotlib.figure.Figure` objects attached to an Agg canvas, so it
never calls ``matplotlib.use`` or touches pyplot's figure manager (a notebook or GUI session that
imports sasgen keeps its backend).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

__all__ = ["FIGURE_DPI", "new_figure", "save_figure", "wrap_title"]

#: Resolution of every saved PNG figure (dots per inch).
FIGURE_DPI = 200


def new_figure(*, figsize: tuple[float, float], **kwargs: Any):
    """A :class:`~matplotlib.figure.Figure` on its own Agg canvas.

    Args:
        figsize: Width and height in inches.
        **kwargs: Passed to ``Figure`` (e.g. ``layout="constrained"``).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, **kwargs)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, path: str | os.PathLike, *, dpi: int = FIGURE_DPI) -> Path:
    """Saves ``fig`` as a PNG at ``dpi`` (at least :data:`FIGURE_DPI`) and returns the path.

    Raises:
        ValueError: When ``dpi`` is below :data:`FIGURE_DPI`.
    """
    if dpi < FIGURE_DPI:
        raise ValueError(f"dpi must be at least {FIGURE_DPI}, got {dpi}")
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    return path


def wrap_title(text: str, width: int) -> str:
    """``text`` broken into lines of at most ``width`` characters (words kept whole), so that
    a long domain label or run title is not cut off at a panel's edge."""
    import textwrap

    return "\n".join(textwrap.wrap(text, width)) if text else ""
