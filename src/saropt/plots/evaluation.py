"""Figures 17-22 of the paper (3.5): point clouds, distance histograms, points within 1 m
of the reference over the image, and the cost functions compared.

Each function takes arrays (per cost function: a dict cost -> data) and writes one PNG.
"""

from __future__ import annotations

import os
from typing import Mapping

import numpy as np

from saropt.plots import map_axes, plt, save_figure

#: points drawn at most per scatter panel (random, seeded subset) [-]
MAX_SCATTER_POINTS = 200_000
#: histogram range of |distance| [m] and bin width [m]
HIST_MAX_M = 10.0
HIST_BIN_M = 0.1
#: order and labels of the cost functions
COST_LABELS = {"mi": "MI", "census": "Census", "mi_census": "MI + Census",
               "structural": "Structural", "structural_census": "Structural + Census"}


def _subset(n: int, seed: int = 0) -> np.ndarray:
    if n <= MAX_SCATTER_POINTS:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, MAX_SCATTER_POINTS, replace=False))


def _panels(n: int, width: float = 5.0, height: float = 4.5):
    """A row of ``n`` panels; constrained layout keeps one panel's tick labels off its
    neighbour and makes room for colour bars and legends outside the axes."""
    fig, axes = plt.subplots(1, n, figsize=(width * n, height), squeeze=False,
                             layout="constrained")
    return fig, axes[0]


def _label(cost: str) -> str:
    return COST_LABELS.get(cost, cost)


def plot_point_clouds(path: str | os.PathLike, clouds: Mapping[str, np.ndarray]) -> None:
    """Fig 17: top views of the reconstructed clouds (UTM), coloured by height."""
    fig, axes = _panels(len(clouds))
    zs = np.concatenate([c[:, 2] for c in clouds.values()])
    lo, hi = np.percentile(zs, [1, 99]) if zs.size else (0.0, 1.0)
    for ax, (cost, xyz) in zip(axes, clouds.items()):
        i = _subset(len(xyz))
        sc = ax.scatter(xyz[i, 0], xyz[i, 1], c=xyz[i, 2], s=0.3, cmap="viridis", vmin=lo, vmax=hi,
                        rasterized=True)
        ax.set_aspect("equal")
        map_axes(ax)
        ax.set_title(f"{_label(cost)}: {len(xyz):,} points")
    fig.colorbar(sc, ax=list(axes), label="ellipsoidal height [m]", shrink=0.8)
    save_figure(fig, path)


def plot_histograms(path: str | os.PathLike, distances: Mapping[str, Mapping[str, np.ndarray]],
                    title: str) -> None:
    """Figs 18-19: histograms of |distance| to the LiDAR planes, per cost function.

    distances : cost -> {series label -> (N,) distances [m]} (e.g. original, SRTM).
    """
    fig, axes = _panels(len(distances))
    bins = np.arange(0.0, HIST_MAX_M + HIST_BIN_M, HIST_BIN_M)
    for ax, (cost, series) in zip(axes, distances.items()):
        for label, d in series.items():
            a = np.abs(d[np.isfinite(d)])
            if a.size:
                ax.hist(np.minimum(a, HIST_MAX_M), bins=bins, histtype="step",
                        label=f"{label} (median {np.median(a):.2f} m)")
        ax.set_title(_label(cost))
        ax.set_xlabel(f"|distance| to the LiDAR plane [m] (last bin: >= {HIST_MAX_M:g})")
        ax.set_ylabel("points")
        ax.legend(fontsize=8)
    fig.suptitle(title)
    save_figure(fig, path)


def plot_near_points(path: str | os.PathLike, data: Mapping[str, Mapping[str, np.ndarray]],
                     threshold_m: float, *, geometry: str = "image") -> None:
    """Figs 20-21: points within ``threshold_m`` of the reference (green) and beyond (red).

    data : cost -> {"u", "v", "distance"}: (N,) plot coordinates (image: sar_col, sar_row
        [px], drawn as a raster of the SAR image; map: easting, northing [m], a scatter) and
        distances [m] (NaN = not evaluated, grey).
    geometry : "image" or "map".
    """
    fig, axes = _panels(len(data))
    colours = np.array([[1.0, 1.0, 1.0], [0.7, 0.7, 0.7], [0.84, 0.15, 0.16], [0.17, 0.63, 0.17]])
    for ax, (cost, d) in zip(axes, data.items()):
        u, v, dist = (np.asarray(d[k]) for k in ("u", "v", "distance"))
        near = np.abs(dist) <= threshold_m
        far = np.isfinite(dist) & ~near
        # category: 1 not evaluated, 2 beyond, 3 within
        cat = np.where(near, 3, np.where(far, 2, 1))
        if geometry == "image" and u.size:
            r, c = v.astype(np.int64), u.astype(np.int64)
            # category per SAR pixel as uint8 and 8-bit colours (what imshow makes of the
            # float ones): a quarter of the int64 image, an eighth of its float RGB
            img = np.zeros((r.max() + 1, c.max() + 1), dtype=np.uint8)
            img[r, c] = cat
            ax.imshow((colours * 255).astype(np.uint8)[img], interpolation="nearest")
            ax.set_xlabel("SAR column [px]")
            ax.set_ylabel("SAR row [px]")
        else:
            i = _subset(len(u))
            ax.scatter(u[i], v[i], s=0.3, c=colours[cat[i]], rasterized=True)
            ax.set_aspect("equal")
            map_axes(ax)
        share = near.sum() / max(int(np.isfinite(dist).sum()), 1)
        ax.set_title(f"{_label(cost)}: {100 * share:.1f} % within {threshold_m:g} m")
    # one legend for all panels, under them (not over the data)
    from matplotlib.patches import Patch

    handles = [Patch(facecolor=colours[k], edgecolor="0.4", label=label) for k, label in
               ((1, "not evaluated"), (2, f"> {threshold_m:g} m"), (3, f"<= {threshold_m:g} m"))]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=9)
    save_figure(fig, path)


def plot_costs_compared(path: str | os.PathLike, accuracy: Mapping[str, Mapping]) -> None:
    """Fig 22: Table 6 figures (q25, q50, q75, mean of |d|) of each cost, original and filtered."""
    stats = ("q25", "q50", "q75", "mean")
    sets = ("original", "filtered", "srtm")
    fig, axes = _panels(len(sets), width=4.5)
    costs = list(accuracy)
    x = np.arange(len(stats))
    w = 0.8 / max(len(costs), 1)
    for ax, s in zip(axes, sets):
        for j, cost in enumerate(costs):
            vals = [accuracy[cost][s][q] for q in stats]
            ax.bar(x + (j - (len(costs) - 1) / 2) * w, vals, width=w, label=_label(cost))
        ax.set_xticks(x, stats)
        ax.set_title(s)
        ax.set_ylabel("|distance| [m]")
    axes[0].legend(fontsize=8)
    save_figure(fig, path)
