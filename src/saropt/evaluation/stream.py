"""The evaluation streamed end to end: memory independent of the area.

:func:`streamed_accuracy_report` gives the report of
:func:`saropt.evaluation.reference.blockwise_accuracy_report` (and so of
:func:`saropt.evaluation.api.accuracy_report`), every figure bit for bit, and its per-point arrays,
without holding any cloud whole: the reconstructed and the SRTM-filtered clouds come binned
into the same ground blocks as the LiDAR (block stores: one file per block, the points in
file order, each with its index in the file; the reconstructed ones with their SRTM height);
each block is evaluated against its halo of LiDAR (``evaluate_queries`` of evaluate_blocks, the same
kd-tree arithmetic) and its per-point results written to disk (:class:`BlockRows`); a last
pass puts them back in file order chunk by chunk, appending each output array to a column
file, and the Table 5 / 6 figures are computed from those columns in chunks
(:mod:`saropt.evaluation.stats`: numpy's pairwise sums and exact order statistics).

Memory: one block (its points, halo and tree), one file chunk of results and one chunk of
values, and the stores' tables (an entry per block and per block of each file chunk); no
per-point array (measured: docs/studies/memory.md).
"""

from __future__ import annotations

import logging
from typing import Protocol

import numpy as np

from saropt.evaluation import stats as stats
from saropt.errors import InputError
from saropt.evaluation.api import (
    DEFAULT_COVERAGE_GAP_M,
    DEFAULT_KNN,
    DEFAULT_NEAR_THRESHOLD_M,
    reference_origin,
)
from saropt.evaluation.blocks import (
    BlockedReference,
    BlockContext,
    BlockCoverage,
    evaluate_queries,
    grow_box,
    BlockQuery,
    BlockResults,
    block_margin_m,
)
from saropt.io.point_bins import rows_in_input_order

log = logging.getLogger(__name__)

#: columns of a binned reconstructed point: x, y, z [m], SRTM height [m] (NaN: void), index
POINT_COLUMNS = 5
SRTM_COLUMN, POINT_INDEX_COLUMN = 3, 4
#: columns of a binned SRTM-filtered point: x, y, z [m], index
FILTERED_COLUMNS = 4
FILTERED_INDEX_COLUMN = 3
#: one reconstructed point's results: index, inside coverage, has SRTM (0 / 1), distance,
#: its X, Y, Z components, CloudCompare's distance, SRTM's distance and components [m]
POINT_ROW = ("index", "inside", "has_srtm", "d", "dx", "dy", "dz", "cc", "sd", "sx", "sy", "sz")
#: one filtered point's results: index, inside coverage, distance and components [m]
FILTERED_ROW = ("index", "inside", "d", "dx", "dy", "dz")
_P = {name: i for i, name in enumerate(POINT_ROW)}
_F = {name: i for i, name in enumerate(FILTERED_ROW)}


class BinnedCloud(Protocol):
    """A cloud binned in ground blocks (``saropt.io.point_bins.PointBlockStore``)."""

    count: int
    mins: np.ndarray
    block_size_m: float
    columns: int
    counts: dict
    runs: list

    def load(self, key: tuple[int, int]) -> np.ndarray: ...


class Scratch(Protocol):
    """Where the results go (``saropt.io.point_bins.ScratchFolder``)."""

    def rows(self, name: str, width: int): ...

    def column(self, name: str, dtype=np.float64, width: int = 1): ...


def streamed_accuracy_report(
    points: BinnedCloud,
    filtered: BinnedCloud,
    reference: BlockedReference,
    scratch: Scratch,
    *,
    k: int = DEFAULT_KNN,
    near_threshold_m: float = DEFAULT_NEAR_THRESHOLD_M,
    coverage_gap_m: float = DEFAULT_COVERAGE_GAP_M,
    workers: int = 1,
    margin_m: float | None = None,
) -> tuple[dict, dict]:
    """:func:`saropt.evaluation.reference.blockwise_accuracy_report` of binned clouds.

    Parameters
    ----------
    points : the reconstructed cloud, POINT_COLUMNS per point (x, y, z, SRTM height at its
        (x, y) [m, same datum; NaN = void], index in the file), binned in blocks of the
        evaluation's size.
    filtered : the SRTM-filtered cloud, FILTERED_COLUMNS per point, binned the same way.
    reference : the LiDAR (same CRS and datum), binned or in memory.
    scratch : creates the result files.
    k, near_threshold_m, coverage_gap_m, workers, margin_m : as
        :func:`saropt.evaluation.reference.blockwise_accuracy_report`; the block size is the
        stores' ``block_size_m``.

    Returns
    -------
    report : the blockwise report, bit for bit.
    arrays : its arrays as columns (``size``, ``read``; :func:`saropt.io.point_bins.write_npz`
        streams them): ``distance`` (N,), ``components`` (N, 3), ``inside`` (N,) in file
        order, ``filtered_distance``, ``srtm_distance``.
    """
    size = float(points.block_size_m)
    if filtered.block_size_m != size:
        raise InputError(f"filtered cloud binned in {filtered.block_size_m} m blocks, points "
                         f"in {size} m", field="block_size_m")
    if points.columns != POINT_COLUMNS or filtered.columns != FILTERED_COLUMNS:
        raise InputError(f"expected {POINT_COLUMNS} / {FILTERED_COLUMNS} columns, got "
                         f"{points.columns} / {filtered.columns}", field="columns")
    for cloud, name in ((points, "points"), (filtered, "filtered")):
        if cloud.count == 0:
            raise InputError("the point cloud is empty: nothing to evaluate", field=name)
    if reference.count < max(k, 3):
        raise InputError(f"reference has {reference.count} points, need at least {max(k, 3)}",
                         field="reference")
    mins, maxs = np.asarray(reference.mins), np.asarray(reference.maxs)
    margin = block_margin_m(reference.count, mins, maxs, k=k, coverage_gap_m=coverage_gap_m) \
        if margin_m is None else max(float(margin_m), BlockCoverage.reach_m(coverage_gap_m))
    ctx = BlockContext(origin=reference_origin(mins, maxs),
                   whole=(mins[0], mins[1], maxs[0], maxs[1]), k=k, workers=workers,
                   results={})
    cov_p = BlockCoverage(mins[:2], points.mins[:2], coverage_gap_m)
    cov_f = BlockCoverage(mins[:2], filtered.mins[:2], coverage_gap_m)
    prow, frow = scratch.rows("result_points", len(POINT_ROW)), \
        scratch.rows("result_filtered", len(FILTERED_ROW))
    keys = sorted(set(points.counts) | set(filtered.counts))
    for key in keys:
        p = points.load(key) if key in points.counts else np.zeros((0, POINT_COLUMNS))
        f = filtered.load(key) if key in filtered.counts else np.zeros((0, FILTERED_COLUMNS))
        rp, rf = _evaluate_block(key, size, p, f, reference, margin, cov_p, cov_f, ctx)
        if len(rp):
            prow.write(key, rp)
        if len(rf):
            frow.write(key, rf)
    report, arrays = _assemble(points, filtered, prow, frow, scratch, k=k,
                               near_threshold_m=near_threshold_m,
                               coverage_gap_m=coverage_gap_m)
    report["blocks"] = {"block_size_m": size, "margin_m": margin, "blocks": len(keys),
                        "reevaluated_points": ctx.reevaluated, "widened_halos": ctx.widened,
                        "largest_halo_points": ctx.largest_halo}
    log.info("streamed: %d blocks of %.0f m, margin %.1f m, %d points evaluated again in a "
             "wider halo, %d halos widened for want of k points, largest halo %d points",
             len(keys), size, margin, ctx.reevaluated, ctx.widened, ctx.largest_halo)
    return report, arrays


def _evaluate_block(key, size, p, f, reference, margin, cov_p, cov_f, ctx):
    """(point rows, filtered rows) of one block: the blockwise loop's body on its points."""
    box = (key[0] * size, key[1] * size, (key[0] + 1) * size, (key[1] + 1) * size)
    halo = reference.load_box(*grow_box(box, margin))
    pin = cov_p.inside(p[:, :2], halo[:, :2])
    fin = cov_f.inside(f[:, :2], halo[:, :2])
    ip, jf = np.flatnonzero(pin), np.flatnonzero(fin)
    has = pin & np.isfinite(p[:, SRTM_COLUMN])
    hs = np.flatnonzero(has)
    res = ctx.results = {"original": BlockResults(len(p)),
                         "cloudcompare": BlockResults(len(p), components=False),
                         "filtered": BlockResults(len(f)), "srtm": BlockResults(len(p))}
    queries = [BlockQuery("original", p[ip, :3], ip), BlockQuery("cloudcompare", p[ip, :3], ip, True),
               BlockQuery("filtered", f[jf, :3], jf),
               BlockQuery("srtm", np.column_stack([p[hs, :2], p[hs, SRTM_COLUMN]]), hs)]
    first = [halo]  # the halo just loaded serves the first round

    def load(b, first=first):
        return first.pop() if first else reference.load_box(*b)

    evaluate_queries(queries, box, margin, load, ctx)
    for name, mask in (("original", pin), ("cloudcompare", pin), ("filtered", fin),
                       ("srtm", has)):
        res[name].take(mask)  # raises if a point was left without a result
    rp = np.empty((len(p), len(POINT_ROW)))
    rp[:, _P["index"]] = p[:, POINT_INDEX_COLUMN]
    rp[:, _P["inside"]], rp[:, _P["has_srtm"]] = pin, has
    rp[:, _P["d"]] = res["original"].distance
    rp[:, _P["dx"]:_P["dz"] + 1] = res["original"].components
    rp[:, _P["cc"]] = res["cloudcompare"].distance
    rp[:, _P["sd"]] = res["srtm"].distance
    rp[:, _P["sx"]:_P["sz"] + 1] = res["srtm"].components
    rf = np.empty((len(f), len(FILTERED_ROW)))
    rf[:, _F["index"]] = f[:, FILTERED_INDEX_COLUMN]
    rf[:, _F["inside"]] = fin
    rf[:, _F["d"]] = res["filtered"].distance
    rf[:, _F["dx"]:_F["dz"] + 1] = res["filtered"].components
    ctx.results = {}
    return rp, rf


def _finite_abs(d: np.ndarray) -> np.ndarray:
    a = np.abs(d)
    return a[np.isfinite(a)]


def _assemble(points, filtered, prow, frow, scratch, *, k, near_threshold_m, coverage_gap_m):
    """Results back in file order into columns, then the figures of assemble_report."""
    col = scratch.column
    arrays = {"distance": col("distance"), "components": col("components", width=3),
              "inside": col("inside", bool)}
    figures_in = {name: (col(f"{name}_abs"), tuple(col(f"{name}_{a}") for a in "xyz"))
                  for name in ("original", "filtered", "srtm")}
    cc_abs = col("cloudcompare_abs")
    arrays["filtered_distance"] = col("filtered_distance")
    arrays["srtm_distance"] = col("srtm_distance")
    inside_n = near_n = 0
    for _, r in rows_in_input_order(points, prow, _P["index"]):
        inside, has = r[:, _P["inside"]] == 1, r[:, _P["has_srtm"]] == 1
        arrays["distance"].append(r[:, _P["d"]])
        arrays["components"].append(r[:, _P["dx"]:_P["dz"] + 1])
        arrays["inside"].append(inside)
        d = r[inside, _P["d"]]
        inside_n += len(d)
        near_n += int(np.count_nonzero(np.abs(d) <= near_threshold_m))
        _put(figures_in["original"], d, r[inside, _P["dx"]:_P["dz"] + 1])
        cc_abs.append(_finite_abs(r[inside, _P["cc"]]))
        arrays["srtm_distance"].append(r[has, _P["sd"]])
        _put(figures_in["srtm"], r[has, _P["sd"]], r[has, _P["sx"]:_P["sz"] + 1])
    for _, r in rows_in_input_order(filtered, frow, _F["index"]):
        fin = r[:, _F["inside"]] == 1
        arrays["filtered_distance"].append(r[fin, _F["d"]])
        _put(figures_in["filtered"], r[fin, _F["d"]], r[fin, _F["dx"]:_F["dz"] + 1])
    if inside_n == 0:  # check_coverage's error
        raise InputError(f"none of the {points.count} points lies within {coverage_gap_m} m "
                         "of the reference LiDAR: wrong CRS or no overlap?", field="points")
    if figures_in["filtered"][1][0].size == 0:  # the whole-cloud path's error (check_xyz)
        raise InputError("the point cloud is empty: nothing to evaluate", field="points")
    if figures_in["srtm"][1][0].size == 0:  # srtm_points' error
        raise InputError("SRTM is void at every evaluated point", field="srtm")
    orig, filt, srtm_fig = (_cloud_figures(*figures_in[n])
                            for n in ("original", "filtered", "srtm"))
    axes = orig["axes"]
    report = {
        "points": int(inside_n),
        "outside_coverage": int(points.count - inside_n),
        "original": orig,
        "original_cloudcompare": stats.distance_figures(cc_abs),
        "filtered": filt,
        "srtm": srtm_fig,
        "rmse_xyz_m": [axes[a]["rmse"] for a in "xyz"],
        "table5": axes,
        "near_threshold_m": float(near_threshold_m),
        "near_fraction": float(np.float64(near_n) / inside_n),
        "knn": int(k),
        "coverage_gap_m": float(coverage_gap_m),
    }
    log.info("accuracy: %d points, median |d| %.3f m (filtered %.3f m, SRTM %.3f m)",
             report["points"], orig["q50"], filt["q50"], srtm_fig["q50"])
    return report, arrays


def _put(figure_columns, d: np.ndarray, comps: np.ndarray) -> None:
    abs_col, xyz_cols = figure_columns
    abs_col.append(_finite_abs(d))
    for j, c in enumerate(xyz_cols):
        c.append(comps[:, j])


def _cloud_figures(abs_col, xyz_cols) -> dict:
    figures = stats.distance_figures(abs_col)
    figures["axes"] = stats.axis_figures(xyz_cols)
    return figures
