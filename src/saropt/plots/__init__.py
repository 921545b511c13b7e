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


def save_figure(fig, path: str | os.PathLike) -> None:
    """Save a matplotlib figure atomically as PNG and close it."""
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=FIGURE_DPI, bbox_inches="tight", format="png")
    plt.close(fig)
