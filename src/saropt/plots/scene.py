"""Figures of the study areas (paper Figs 7-8): both images beside the truth DSM, and the
pair co-registered in the preprocessed SAR geometry."""

from __future__ import annotations

import numpy as np

from saropt.plots import map_axes, plt, save_figure

#: percentiles of the display stretch [%]
STRETCH = (1.0, 99.0)
#: longest side of an image as drawn [px]: larger ones are shown every n-th pixel (a panel
#: is under 1000 px wide in the saved figure; matplotlib's resampling of a full-size
#: scene took 1.1 GB on Munich and 3.4 GB on a 4x area)
DISPLAY_MAX_PX = 1500


def _display(a):
    """(every n-th row and column of ``a``, the imshow extent of the whole array in pixels)."""
    a = np.asarray(a)
    step = max(1, -(-max(a.shape[:2]) // DISPLAY_MAX_PX))
    return a[::step, ::step], (-0.5, a.shape[1] - 0.5, a.shape[0] - 0.5, -0.5)


def _stretch(a, mask=None):
    a = np.asarray(a, float)
    v = a[mask] if mask is not None else a[np.isfinite(a)]
    if v.size == 0:
        return a
    lo, hi = np.percentile(v, STRETCH)
    return np.clip((a - lo) / max(hi - lo, 1e-12), 0, 1)


def _limits(a, mask=None) -> tuple[float, float]:
    """The display range of ``a``: its :data:`STRETCH` percentiles (inside ``mask``)."""
    a = np.asarray(a, float)
    v = a[mask & np.isfinite(a)] if mask is not None else a[np.isfinite(a)]
    if v.size == 0:
        return 0.0, 1.0
    lo, hi = np.percentile(v, STRETCH)
    return float(lo), float(max(hi, lo + 1e-12))


def _image_axes(ax, what: str = "SAR") -> None:
    ax.set_xlabel(f"{what} column [px]")
    ax.set_ylabel(f"{what} row [px]")


def sar_db(amplitude):
    """Amplitude to dB (20 log10), floored at the 0.1 % quantile."""
    a = np.asarray(amplitude, float)
    floor = max(np.percentile(a[a > 0], 0.1) if np.any(a > 0) else 1e-6, 1e-6)
    return 20 * np.log10(np.maximum(a, floor))


def plot_scene_images(path, sar_amplitude, optical, dsm, *, title: str = "",
                      dsm_extent=None) -> None:
    """Fig 7-8 style: SAR (dB, radar geometry), optical (sensor geometry), truth DSM (UTM).

    dsm_extent : (left, right, bottom, top) in metres for the DSM axes, or None.
    """
    fig, ax = plt.subplots(1, 3, figsize=(18, 6), layout="constrained")
    sar_amplitude, ext = _display(sar_amplitude)
    ax[0].imshow(_stretch(sar_db(sar_amplitude)), cmap="gray", interpolation="nearest",
                 extent=ext)
    ax[0].set_title("SAR amplitude [dB] (azimuth x slant range)")
    optical, ext = _display(optical)
    ax[1].imshow(_stretch(optical), cmap="gray", interpolation="nearest", extent=ext)
    ax[1].set_title("optical pan (sensor geometry)")
    dsm, ext = _display(dsm)
    im = ax[2].imshow(dsm, cmap="terrain", extent=dsm_extent if dsm_extent is not None else ext,
                      interpolation="nearest")
    ax[2].set_title("truth DSM [m, ellipsoidal] (UTM)")
    fig.colorbar(im, ax=ax[2], fraction=0.046, label="height [m]")
    if dsm_extent is not None:
        map_axes(ax[2])
    for a in ax[:2]:
        a.set_xlabel("col [px]")
        a.set_ylabel("row [px]")
    if title:
        fig.suptitle(title)
    save_figure(fig, path)


def plot_pair_in_sar(path, sar, optical_in_sar, mask, height, *, title: str = "",
                     change_box=None) -> None:
    """The preprocessed SAR, the optical image resampled into it through the truth DSM, the
    mask of what both sensors see and the truth height per SAR pixel; with ``change_box``
    ((row0, row1, col0, col1), label), a third row shows both images at a place that
    changed between the dates."""
    rows = 3 if change_box is not None else 2
    fig, ax = plt.subplots(rows, 2, figsize=(14, 5 * rows), layout="constrained")
    if change_box is not None:
        (r0, r1, c0, c1), label = change_box
        m_all = np.asarray(mask) > 0
        zs = np.asarray(sar)[r0:r1, c0:c1]
        zo = np.asarray(optical_in_sar)[r0:r1, c0:c1]
        zext = (c0 - 0.5, c1 - 0.5, r1 - 0.5, r0 - 0.5)
        ax[2, 0].imshow(_stretch(sar_db(zs)), cmap="gray", interpolation="nearest", extent=zext)
        ax[2, 0].set_title(f"SAR at its date: {label}")
        ax[2, 1].imshow(_stretch(zo, m_all[r0:r1, c0:c1]), cmap="gray", interpolation="nearest",
                        extent=zext)
        ax[2, 1].set_title("optical at its date, same place (cars, objects, trees differ too)")
    seen = 100 * np.mean(np.asarray(mask) > 0)  # of every pixel, before thinning for display
    (sar, ext), (optical_in_sar, _), (mask, _), (height, _) = (
        _display(a) for a in (sar, optical_in_sar, mask, height))
    m = mask > 0
    db = sar_db(sar)
    lo, hi = _limits(db)
    im = ax[0, 0].imshow(db, cmap="gray", vmin=lo, vmax=hi, interpolation="nearest", extent=ext)
    ax[0, 0].set_title("preprocessed SAR [dB]")
    fig.colorbar(im, ax=ax[0, 0], fraction=0.046, label="SAR amplitude [dB]")
    opt = np.asarray(optical_in_sar, float)
    lo, hi = _limits(opt, m)
    im = ax[0, 1].imshow(opt, cmap="gray", vmin=lo, vmax=hi, interpolation="nearest",
                         extent=ext)
    ax[0, 1].set_title("optical in SAR geometry (truth DSM)")
    fig.colorbar(im, ax=ax[0, 1], fraction=0.046, label="optical grey value [DN]")
    im = ax[1, 0].imshow(m, cmap="gray", vmin=0, vmax=1, interpolation="nearest", extent=ext)
    ax[1, 0].set_title(f"seen by both ({seen:.0f} %)")
    bar = fig.colorbar(im, ax=ax[1, 0], fraction=0.046, ticks=[0, 1])
    bar.ax.set_yticklabels(["no", "yes"])
    im = ax[1, 1].imshow(np.where(np.isfinite(height), height, np.nan), cmap="terrain",
                         interpolation="nearest", extent=ext)
    ax[1, 1].set_title("truth height per SAR pixel [m]")
    fig.colorbar(im, ax=ax[1, 1], fraction=0.046, label="ellipsoidal height [m]")
    for a in ax.flat:
        _image_axes(a)
    if title:
        fig.suptitle(title)
    save_figure(fig, path)
