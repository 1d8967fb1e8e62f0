"""Figures without a window: a matplotlib figure, its PNG bytes through the Agg canvas, an atomic save.

matplotlib is imported inside each function, so importing this module costs nothing.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

__all__ = ["figure_png", "new_figure", "save_figure"]


def new_figure(width: float = 7.0, height: float = 4.5) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=100, layout="constrained")


def figure_png(figure: Any) -> bytes:
    """A Figure rendered to PNG bytes through the Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(figure)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def save_figure(figure: Any, path: Path) -> Path:
    """Render a Figure to a PNG file by the output rules of :mod:`arm_plan.output_files`."""
    from arm_plan.output_files import atomic_write

    return atomic_write(path, figure_png(figure))
