"""Figure 15: tie-point residuals of the block adjustment, before and after (paper 3.4)."""

from __future__ import annotations

import numpy as np

from saropt.plots import plt, save_figure

#: length of a 1 px residual arrow, as a fraction of the image's larger side
ARROW_FRACTION_PER_PX = 0.02


def plot_tie_point_residuals(path, opt_shape, opt_row, opt_col, before_row, before_col,
                             after_row, after_col, used, *, auto=None, title=""):
    """Fig 15: residual vectors on the optical image frame and residual scatter.

    Parameters
    ----------
    opt_shape : (rows, cols) of the optical image.
    opt_row, opt_col : (n,) measured optical tie points [px].
    before_row, before_col, after_row, after_col : (n,) residuals (measured minus
        predicted) before and after the adjustment [px].
    used : (n,) bool, tie points kept by the adjustment.
    auto : optional dict with the same keys for automatic tie points
        (``before_row``, ``before_col``, ``after_row``, ``after_col``, ``used``).
    """
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12, 5.2))
    scale = ARROW_FRACTION_PER_PX * max(opt_shape)
    used = np.asarray(used, bool)
    for br, bc, ar, ac, label in ((before_row, before_col, after_row, after_col, "manual"),):
        ax0.quiver(opt_col, opt_row, np.asarray(bc) * scale, -np.asarray(br) * scale,
                   color="0.5", angles="xy", scale_units="xy", scale=1, width=0.004,
                   label=f"before ({label})")
        ax0.quiver(opt_col[used], opt_row[used], np.asarray(ac)[used] * scale,
                   -np.asarray(ar)[used] * scale, color="tab:red", angles="xy",
                   scale_units="xy", scale=1, width=0.004, label=f"after ({label})")
    if np.any(~used):
        ax0.plot(opt_col[~used], opt_row[~used], "kx", label="rejected")
    ax0.set_xlim(-0.5, opt_shape[1] - 0.5)
    ax0.set_ylim(opt_shape[0] - 0.5, -0.5)
    ax0.set_aspect("equal")
    ax0.set_xlabel("optical col [px]")
    ax0.set_ylabel("optical row [px]")
    ax0.set_title(f"residual vectors (1 px = {scale:.0f} px arrow)")
    ax0.legend(loc="lower right", fontsize=8)
    ax1.axhline(0, color="0.8", lw=0.8)
    ax1.axvline(0, color="0.8", lw=0.8)
    if auto is not None and len(auto["before_row"]):
        au = np.asarray(auto["used"], bool)
        ax1.plot(auto["before_col"][au], auto["before_row"][au], ".", color="tab:cyan",
                 ms=4, label=f"auto before ({au.sum()})")
        ax1.plot(auto["after_col"][au], auto["after_row"][au], ".", color="tab:blue",
                 ms=4, label="auto after")
    ax1.plot(before_col, before_row, "o", mfc="none", color="0.4", label="manual before")
    ax1.plot(np.asarray(after_col)[used], np.asarray(after_row)[used], "o", color="tab:red",
             label=f"manual after ({used.sum()})")
    ax1.set_xlabel("col residual [px]")
    ax1.set_ylabel("row residual [px]")
    ax1.set_aspect("equal", adjustable="datalim")
    ax1.set_title("tie-point residuals (measured - predicted)")
    ax1.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    save_figure(fig, path)
