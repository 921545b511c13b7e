"""Figures of the paper, one module per stage (scene, adjustment, epipolar, matching,
evaluation). Functions take arrays and return nothing but the saved file; the matplotlib
backend is forced to Agg so figures render headless."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from saropt.io.atomic import atomic_path  # noqa: E402

#: resolution of saved figures [dots per inch]
FIGURE_DPI = 120
#: most ticks on an easting / northing axis: six-digit metre labels side by side stay apart
#: on a 4-5 inch panel
MAP_MAX_TICKS = 4


def map_axes(ax, *, max_ticks: int = MAP_MAX_TICKS) -> None:
    """Label ``ax`` as a map in metres (easting, northing) with plain, few, non-overlapping
    tick labels (no "1e6" offset)."""
    from matplotlib.ticker import MaxNLocator, ScalarFormatter

    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MaxNLocator(nbins=max_ticks, steps=[1, 2, 2.5, 5, 10]))
        fmt = ScalarFormatter(useOffset=False)
        fmt.set_scientific(False)
        axis.set_major_formatter(fmt)
    ax.set_xlabel("easting [m]")
    ax.set_ylabel("northing [m]")


def save_figure(fig, path: str | os.PathLike) -> None:
    """Save a matplotlib figure atomically as PNG and close it."""
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=FIGURE_DPI, bbox_inches="tight", format="png")
    plt.close(fig)
