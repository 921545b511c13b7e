"""Figs 17-22 of one area (paper 3.5) from files: the entry point of rule plot_evaluation,
one PNG each (:mod:`saropt.plots.evaluation`), in a folder.

Each figure loads from the distances.npz files only the members it draws and drops them
before the next one: the figures are the same, the peak is that of the largest
figure's arrays instead of every member of every cost at once.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from saropt.plots import evaluation as figs

log = logging.getLogger(__name__)


def load_members(paths, costs, names):
    """{cost: {name: array}} of the named members of each cost's distances.npz."""
    out = {}
    for cost, path in zip(costs, paths):
        with np.load(path) as npz:
            out[cost] = {name: npz[name] for name in names}
    return out


def plot_evaluation_files(inputs: dict, outputs: dict, *, costs, near_threshold_m: float) -> list:
    """Draw Figs 17-22 of one area into a folder; returns the PNG paths, sorted.

    Parameters
    ----------
    inputs : ``distances`` (the distances.npz of each cost, written by
        :func:`saropt.evaluation.files.evaluate_files`: ``xyz`` (N, 3) [m], ``sar_row``,
        ``sar_col`` (N,) [px], ``distance``, ``filtered_distance``, ``srtm_distance`` [m])
        and ``accuracy`` (the accuracy.json of each cost), both lists in the order of
        ``costs``.
    outputs : ``figures``: the folder (created when missing) that gets
        ``fig17_point_clouds.png``, ``fig18_histograms.png``,
        ``fig19_histograms_filtered.png``, ``fig20_within_1m_image.png``,
        ``fig21_within_1m_map.png`` and ``fig22_costs_compared.png``.
    costs : the cost names, one per input file.
    near_threshold_m : the |distance| of Figs 20-21's "near" points [m].
    """
    costs = list(costs)
    out = Path(outputs["figures"])
    out.mkdir(parents=True, exist_ok=True)
    paths = list(inputs["distances"])
    acc = {c: json.loads(Path(p).read_text()) for c, p in zip(costs, inputs["accuracy"])}
    thr = near_threshold_m

    dist = load_members(paths, costs, ("xyz",))
    figs.plot_point_clouds(out / "fig17_point_clouds.png", {c: d["xyz"] for c, d in dist.items()})
    del dist
    dist = load_members(paths, costs, ("distance",))
    figs.plot_histograms(out / "fig18_histograms.png",
                         {c: {"original": d["distance"]} for c, d in dist.items()},
                         "Distance to the LiDAR planes, original clouds")
    del dist
    dist = load_members(paths, costs, ("filtered_distance", "srtm_distance"))
    figs.plot_histograms(out / "fig19_histograms_filtered.png",
                         {c: {"SRTM-filtered": d["filtered_distance"], "SRTM": d["srtm_distance"]}
                          for c, d in dist.items()},
                         "Distance to the LiDAR planes after SRTM filtering, and of SRTM")
    del dist
    dist = load_members(paths, costs, ("sar_row", "sar_col", "distance"))
    figs.plot_near_points(out / "fig20_within_1m_image.png",
                          {c: {"u": d["sar_col"], "v": d["sar_row"], "distance": d["distance"]}
                           for c, d in dist.items()}, thr, geometry="image")
    del dist
    dist = load_members(paths, costs, ("xyz", "distance"))
    figs.plot_near_points(out / "fig21_within_1m_map.png",
                          {c: {"u": d["xyz"][:, 0], "v": d["xyz"][:, 1], "distance": d["distance"]}
                           for c, d in dist.items()}, thr, geometry="map")
    del dist
    figs.plot_costs_compared(out / "fig22_costs_compared.png", acc)
    pngs = sorted(out.glob("*.png"))
    log.info("wrote %d figures to %s", len(pngs), out)
    return pngs
