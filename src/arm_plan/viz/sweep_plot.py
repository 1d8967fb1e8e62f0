"""Pictures of a sweep (``arm-plan sweep --plot map.png``), rendered through matplotlib's Agg canvas.

Two varied keys (with more than one value each): a heat map of the minimum clearance (metres) over
the grid (colours on a square-root scale), the first key on x;
infeasible points marked x, invalid points marked +; the boundary of the planned region dashed (a
plan exists only where the clearance exceeds the margin, so this is where the clearance reaches
the margin) and the contours where the clearance is 0 and the margin, when the planned values cross
them; the original scenario's values marked with a star.
One varied key: the minimum clearance (and its certified lower bound) against the key, the same
markers on the zero line, the margin as a line and the original value as a vertical line.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from arm_plan.sweeps.grid import Grid, SweepError
from arm_plan.sweeps.result import SweepResult
from arm_plan.viz.figures import save_figure

__all__ = ["plot_sweep", "plotted_axes"]


def _label(key: str) -> str:
    return f"{key} ({'s' if key.startswith('durations') else 'm'})"


def plotted_axes(grid: Grid) -> list[int]:
    """The axes a picture of this grid draws (those with more than one value, or the first).

    Raises:
        SweepError: more than two keys take more than one value (nothing to draw in a plane).
    """
    varying = [k for k, n in enumerate(grid.shape) if n > 1] or [0]
    if len(varying) > 2:
        keys = ", ".join(grid.keys[k] for k in varying)
        raise SweepError(f"--plot draws one or two varied keys; {len(varying)} vary ({keys})")
    return varying


def plot_sweep(result: SweepResult, path: str | Path) -> Path:
    """Write the sweep's picture to ``path`` (PNG) and return it.

    Raises:
        SweepError: more than two keys take more than one value (nothing to draw in a plane).
    """
    from matplotlib.figure import Figure

    varying = plotted_axes(result.grid)
    figure = Figure(figsize=(7.0, 5.0), dpi=100, layout="constrained")
    ax = figure.add_subplot()
    status = np.array([row.status for row in result.rows])
    clearance = result.column("min_clearance")
    if len(varying) == 2:
        _heat_map(figure, ax, result, varying, status, clearance)
    else:
        _line_plot(ax, result, varying[0], status, clearance)
    return save_figure(figure, Path(path))


def _markers(ax: Any, x: Any, y: Any, status: Any) -> None:
    for name, marker, colour in (("infeasible", "x", "#d62728"), ("invalid", "+", "#7f7f7f")):
        chosen = status == name
        if chosen.any():
            ax.plot(x[chosen], y[chosen], marker, color=colour, ms=7, mew=1.5, ls="none", label=f"{name} ({int(chosen.sum())})")


def _heat_map(figure: Any, ax: Any, result: SweepResult, varying: list[int], status: Any, clearance: Any) -> None:
    from matplotlib.colors import PowerNorm

    shape = result.grid.shape
    kx, ky = varying
    x_values = np.asarray(result.grid.axes[kx].values)
    y_values = np.asarray(result.grid.axes[ky].values)
    # Rows are in C order over all axes; the other axes have one value, so a reshape to (nx, ny) holds.
    grid_c = clearance.reshape(shape).reshape(len(x_values), len(y_values)).T
    grid_status = status.reshape(len(x_values), len(y_values)).T
    ax.set_facecolor("#e8e8e8")  # points without a plan
    finite = grid_c[np.isfinite(grid_c)]
    # A square-root colour scale: small clearances, the interesting ones, get most of the colours.
    top = float(finite.max()) if finite.size and finite.max() > 0 else 1.0
    mesh = ax.pcolormesh(
        x_values, y_values, np.ma.masked_invalid(grid_c), shading="nearest", cmap="viridis", norm=PowerNorm(0.5, vmin=0.0, vmax=top)
    )
    figure.colorbar(mesh, ax=ax, label="min clearance (m), square-root scale")
    xx, yy = np.meshgrid(x_values, y_values)
    planned = (grid_status == "planned").astype(float)
    if 0 < planned.sum() < planned.size and min(grid_c.shape) > 1:
        ax.contour(xx, yy, planned, levels=[0.5], colors="white", linestyles="--", linewidths=1.5)
        ax.plot([], [], "--", color="white", label="edge of the planned region")
    if finite.size and min(grid_c.shape) > 1:
        levels = [(0.0, "black", "clearance 0")]
        if result.margin > 0:
            levels.append((result.margin, "#ff7f0e", f"clearance = margin {result.margin:g} m"))
        for level, colour, text in levels:
            if finite.min() < level < finite.max():
                ax.contour(xx, yy, grid_c, levels=[level], colors=colour, linewidths=1.5)
                ax.plot([], [], color=colour, label=text)
    _markers(ax, xx.ravel(), yy.ravel(), grid_status.ravel())
    ax.plot([result.base[kx]], [result.base[ky]], "*", color="#ff00ff", ms=14, mec="black", ls="none", label="original scenario")
    ax.set_xlabel(_label(result.grid.keys[kx]))
    ax.set_ylabel(_label(result.grid.keys[ky]))
    ax.set_title("minimum clearance over the sweep")
    ax.legend(loc="best", fontsize=8, framealpha=0.8, facecolor="#dddddd")


def _line_plot(ax: Any, result: SweepResult, k: int, status: Any, clearance: Any) -> None:
    x = result.column(result.grid.keys[k])
    order = np.argsort(x, kind="stable")
    ax.plot(x[order], clearance[order], "o-", color="#1f77b4", ms=4, label="min clearance")
    certified = result.column("certified_min_clearance")
    if np.isfinite(certified).any():
        ax.plot(x[order], certified[order], "--", color="#2ca02c", lw=1, label="certified lower bound")
    ax.axhline(0.0, color="black", lw=0.8)
    if result.margin > 0:
        ax.axhline(result.margin, color="#ff7f0e", lw=1, ls=":", label=f"margin {result.margin:g} m")
    _markers(ax, x, np.zeros_like(x), status)
    ax.axvline(result.base[k], color="#ff00ff", lw=2, ls="-.", label="original scenario")
    ax.set_xlabel(_label(result.grid.keys[k]))
    ax.set_ylabel("min clearance (m)")
    ax.set_title("minimum clearance over the sweep")
    ax.legend(loc="best", fontsize=8)
