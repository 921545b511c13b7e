"""Figures of dense matching (paper 2.4, 3.5): the reference image, the matched height map
and, with a truth surface, the height error, all in reference (SAR) geometry."""

from __future__ import annotations

import numpy as np

from saropt.plots import plt, save_figure

#: percentiles of the reference image mapped to black and white [%]
DISPLAY_PERCENTILES = (1.0, 99.0)
#: colour range of the error panel [m]
ERROR_RANGE_M = 5.0


def plot_height_map(path, reference: np.ndarray, height: np.ndarray, valid: np.ndarray, *,
                    truth: np.ndarray | None = None, title: str = "") -> None:
    """Reference image | matched height [m] (invalid blank) | height - truth [m].

    All arrays (H, W) in reference geometry; ``truth`` optional (H, W) true heights.
    """
    panels = 3 if truth is not None else 2
    fig, axes = plt.subplots(1, panels, figsize=(5 * panels, 4.2), constrained_layout=True)
    ref = np.asarray(reference, float)
    lo, hi = np.nanpercentile(ref, DISPLAY_PERCENTILES)
    axes[0].imshow(ref, cmap="gray", vmin=lo, vmax=hi)
    axes[0].set_title("reference image")
    h = np.where(valid, height, np.nan)
    im = axes[1].imshow(h, cmap="viridis")
    axes[1].set_title(f"matched height, {100 * np.mean(valid):.0f} % valid")
    fig.colorbar(im, ax=axes[1], label="height [m]")
    if truth is not None:
        im = axes[2].imshow(h - truth, cmap="RdBu_r", vmin=-ERROR_RANGE_M, vmax=ERROR_RANGE_M)
        err = np.abs(h - truth)[np.isfinite(h - truth)]
        med = np.median(err) if err.size else np.nan
        axes[2].set_title(f"height - truth, median |dh| {med:.2f} m")
        fig.colorbar(im, ax=axes[2], label="dh [m]")
    for ax in axes:
        ax.set_xlabel("col [px]")
        ax.set_ylabel("row [px]")
    if title:
        fig.suptitle(title)
    save_figure(fig, path)


def plot_accuracy_completeness(path, budgets: dict) -> None:
    """Median height error and share within 1 m against the share of SAR pixels kept, one
    line per cost, from :func:`saropt.evaluation.error_budget.error_budget` results; the
    kept cloud of each cost is marked."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for cost, b in budgets.items():
        pts = b["curve"]["points"]
        if not pts:
            continue
        x = [p["share_of_sar_pixels"] for p in pts]
        line, = axes[0].plot(x, [p["median_abs_height_error_m"] for p in pts], "-o", ms=3,
                             label=f"{cost} (AUC {b['curve']['auc']:.3f})")
        axes[1].plot(x, [p["within_1m"] for p in pts], "-o", ms=3, color=line.get_color(),
                     label=cost)
        k = b["kept"]
        if k["points"]:
            axes[0].plot(k["share_of_sar_pixels"], k["median_abs_height_error_m"], "*", ms=12,
                         color=line.get_color())
            axes[1].plot(k["share_of_sar_pixels"], k["within_1m"], "*", ms=12,
                         color=line.get_color())
    axes[0].set_xlabel("share of SAR pixels kept (best confidence first)")
    axes[0].set_ylabel("median |height - truth| [m]")
    axes[1].set_xlabel("share of SAR pixels kept (best confidence first)")
    axes[1].set_ylabel("share within 1 m of the truth")
    axes[0].legend(fontsize=8)
    fig.suptitle("accuracy-completeness of the match confidence (star: the kept cloud)")
    save_figure(fig, path)
