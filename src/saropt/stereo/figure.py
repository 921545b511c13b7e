"""The difference figure of the real-data validation: our DSM, the peer's, and each of our
DSMs minus the peer's (saved with :func:`saropt.plots.save_figure`)."""

from __future__ import annotations

import numpy as np

#: colour range of the difference panels, +- this [m]
DIFF_RANGE_M = 3.0
#: percentiles of the heights that bound the DSM panels' colours [%]
HEIGHT_PERCENTILES = (1.0, 99.0)


def plot_dsm_differences(path, ours: np.ndarray, peer: np.ndarray, panels: dict, *,
                         title: str = "ours minus peer [m]") -> None:
    """Save a PNG: ``ours`` and ``peer`` (same grid, [m], NaN empty), then one panel of
    ``d - peer`` per entry of ``panels`` (label -> DSM), each titled with its median."""
    from saropt.plots import plt, save_figure

    n = 2 + len(panels)
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3.8))
    both = np.concatenate([a[np.isfinite(a)] for a in (ours, peer)])
    lo, hi = np.percentile(both, HEIGHT_PERCENTILES) if both.size else (0.0, 1.0)
    for ax, a, t in ((axes[0], ours, "ours [m]"), (axes[1], peer, "peer (s2p) [m]")):
        im = ax.imshow(a, vmin=lo, vmax=hi, cmap="terrain")
        ax.set_title(t)
        fig.colorbar(im, ax=ax, shrink=0.7)
    for ax, (label, d) in zip(axes[2:], panels.items()):
        diff = d - peer
        med = np.nanmedian(diff) if np.isfinite(diff).any() else np.nan
        im = ax.imshow(diff, vmin=-DIFF_RANGE_M, vmax=DIFF_RANGE_M, cmap="RdBu_r")
        ax.set_title(f"{label}\nmedian {med:+.2f} m")
        fig.colorbar(im, ax=ax, shrink=0.7)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title)
    save_figure(fig, path)
