"""Figures 9-14 and 16: SAR-optical epipolar curves and their analyses (paper 3.3)."""

from __future__ import annotations

import numpy as np

from saropt.plots import plt, save_figure

#: half size of the image crops shown around a curve [px]
CROP_MARGIN_PX = 40
#: marker area of a height sample on an epipolar curve [pt^2]
CURVE_DOT_PT2 = 40


def _show(ax, image, rows, cols, title):
    """Show the image crop around the given points that lie inside it (robust grey
    stretch) and limit the axes to it: curve parts outside the image are clipped."""
    rows, cols = np.ravel(rows), np.ravel(cols)
    inside = (rows >= -0.5) & (rows <= image.shape[0] - 0.5) & (cols >= -0.5) & \
        (cols <= image.shape[1] - 0.5)
    if np.any(inside):
        rows, cols = rows[inside], cols[inside]
    r0 = int(np.clip(np.floor(np.min(rows)) - CROP_MARGIN_PX, 0, image.shape[0] - 1))
    c0 = int(np.clip(np.floor(np.min(cols)) - CROP_MARGIN_PX, 0, image.shape[1] - 1))
    r1 = int(np.clip(np.ceil(np.max(rows)) + CROP_MARGIN_PX, r0 + 1, image.shape[0]))
    c1 = int(np.clip(np.ceil(np.max(cols)) + CROP_MARGIN_PX, c0 + 1, image.shape[1]))
    crop = np.asarray(image[r0:r1, c0:c1], float)
    lo, hi = np.nanpercentile(crop, [2, 98])
    ax.imshow(crop, cmap="gray", vmin=lo, vmax=hi if hi > lo else lo + 1,
              extent=(c0 - 0.5, c1 - 0.5, r1 - 0.5, r0 - 0.5))
    ax.set_xlim(c0 - 0.5, c1 - 0.5)
    ax.set_ylim(r1 - 0.5, r0 - 0.5)
    ax.set_autoscale_on(False)
    ax.set_title(title)
    ax.set_xlabel("col [px]")
    ax.set_ylabel("row [px]")


def plot_curve_on_images(path, sar_image, opt_image, sar_rc, curve, title=""):
    """Fig 9: the SAR point and its epipolar curve in the optical image (heights colour)."""
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(12, 5.5))
    if sar_image is not None:
        _show(a0, sar_image, [sar_rc[0]], [sar_rc[1]], "SAR: the point")
    a0.plot(sar_rc[1], sar_rc[0], "r+", ms=14, mew=2)
    if opt_image is not None:
        _show(a1, opt_image, curve.row, curve.col, "optical: its epipolar curve")
    # the curve as a line and its height samples as large dots ringed in white: seen on
    # dark streets and bright roofs alike
    a1.plot(curve.col, curve.row, "-", color="white", lw=2.5, alpha=0.8)
    a1.plot(curve.col, curve.row, "-", color="black", lw=0.8)
    # colours span the heights of the samples inside the optical image (those drawn)
    heights = np.asarray(curve.heights, float)
    shown = np.ones(heights.shape, bool)
    if opt_image is not None:
        shown = ((curve.row >= -0.5) & (curve.row <= opt_image.shape[0] - 0.5)
                 & (curve.col >= -0.5) & (curve.col <= opt_image.shape[1] - 0.5))
    lo, hi = (np.min(heights[shown]), np.max(heights[shown])) if shown.any() else (None, None)
    sc = a1.scatter(curve.col, curve.row, c=heights, s=CURVE_DOT_PT2, cmap="plasma",
                    vmin=lo, vmax=hi, edgecolors="white", linewidths=0.8, zorder=3)
    fig.colorbar(sc, ax=a1, label="height [m]")
    fig.suptitle(title)
    save_figure(fig, path)


def plot_curve_vs_height(path, curve, title=""):
    """Fig 10: row and col of the curve against height."""
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ax[0].plot(curve.heights, curve.row, ".-", ms=3)
    ax[0].set_ylabel("optical row [px]")
    ax[1].plot(curve.heights, curve.col, ".-", ms=3)
    ax[1].set_ylabel("optical col [px]")
    for a in ax:
        a.set_xlabel("height [m]")
        a.grid(alpha=0.3)
    fig.suptitle(title or "epipolar curve over height")
    save_figure(fig, path)


def plot_fit_residuals(path, heights, linear, quadratic, title=""):
    """Fig 11: residuals of the linear and the quadratic fit against height."""
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ax[0].plot(heights, linear.residual_px, ".-", ms=3)
    ax[0].set_title(f"linear fit: max |res| {linear.max_abs_px:.3g} px")
    ax[1].plot(heights, quadratic.residual_px, ".-", ms=3, color="tab:orange")
    ax[1].set_title(f"quadratic fit: max |res| {quadratic.max_abs_px:.3g} px")
    for a in ax:
        a.set_xlabel("height [m]")
        a.set_ylabel("residual across the curve [px]")
        a.grid(alpha=0.3)
    fig.suptitle(title)
    save_figure(fig, path)


def plot_conjugate_curves(path, sar_image, opt_image, cj, sar_rc, title=""):
    """Fig 12: two optical points of the curve and their epipolar curves in the SAR."""
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(12, 5.5))
    if opt_image is not None:
        _show(a1, opt_image, cj.sar_curve.row, cj.sar_curve.col, "optical")
    a1.plot(cj.sar_curve.col, cj.sar_curve.row, "-", color="tab:green", lw=1)
    if sar_image is not None:
        _show(a0, sar_image, cj.back.row.ravel(), cj.back.col.ravel(), "SAR")
    for k, colour in enumerate(("tab:red", "tab:blue")):
        i = int(np.argmin(np.abs(cj.sar_curve.heights - cj.pick_heights[k])))
        a1.plot(cj.sar_curve.col[i], cj.sar_curve.row[i], "o", color=colour,
                label=f"point at {cj.pick_heights[k]:.0f} m")
        a0.plot(cj.back.col[k], cj.back.row[k], "-", color=colour, lw=1)
    a0.plot(sar_rc[1], sar_rc[0], "k+", ms=14, mew=2)
    a1.legend(fontsize=8)
    fig.suptitle(title)
    save_figure(fig, path)


def plot_conjugacy_difference(path, cj, *, slope: bool, title=""):
    """Fig 13 (``slope=False``): cross-axis difference of the two SAR curves; Fig 14
    (``slope=True``): difference of their slopes."""
    fig, ax = plt.subplots(figsize=(7, 4))
    y = cj.slope_diff if slope else cj.cross_diff_px
    ax.plot(cj.along, y, "-")
    ax.set_xlabel(f"SAR {cj.axis} [px]")
    ax.set_ylabel(f"slope difference d{cj.cross_axis}/d{cj.axis} [-]" if slope
                  else f"{cj.cross_axis} difference [px]")
    ax.grid(alpha=0.3)
    ax.set_title(title)
    save_figure(fig, path)


def plot_before_after(path, opt_image, before, after, title=""):
    """Fig 16: epipolar curves of SAR points in the optical image before and after the
    adjustment (curves shape (K, H))."""
    fig, ax = plt.subplots(figsize=(7, 6))
    if opt_image is not None:
        _show(ax, opt_image, np.r_[before.row.ravel(), after.row.ravel()],
              np.r_[before.col.ravel(), after.col.ravel()], "optical")
    for k in range(before.row.shape[0]):
        ax.plot(before.col[k], before.row[k], "-", color="tab:orange",
                label="before" if k == 0 else None)
        ax.plot(after.col[k], after.row[k], "-", color="tab:cyan",
                label="after" if k == 0 else None)
    ax.legend(fontsize=8)
    fig.suptitle(title or "epipolar curves before and after the block adjustment")
    save_figure(fig, path)
