"""The blockwise evaluation of clouds held in memory: the test oracle between
:func:`saropt.evaluation.api.accuracy_report` (everything whole) and the production path,
:func:`saropt.evaluation.stream.streamed_accuracy_report` (the clouds binned on disk too).

:func:`blockwise_accuracy_report` gives :func:`saropt.evaluation.api.accuracy_report`'s report
and arrays, bit for bit, with the reference LiDAR read block by block from a
:class:`saropt.evaluation.blocks.BlockedReference`; the block evaluation itself (halo,
coverage, kd-tree, re-evaluation) is :mod:`saropt.evaluation.blocks`', shared with the
streamed path, whose results tests/evaluation/test_stream.py compares with this one's.
"""

from __future__ import annotations

import logging

import numpy as np

from saropt.errors import InputError
from saropt.evaluation.api import (
    DEFAULT_COVERAGE_GAP_M,
    DEFAULT_KNN,
    DEFAULT_NEAR_THRESHOLD_M,
    assemble_report,
    check_coverage,
    check_xyz,
    reference_origin,
    srtm_points,
)
from saropt.evaluation.blocks import (
    DEFAULT_BLOCK_SIZE_M,
    BlockContext,
    BlockCoverage,
    BlockedReference,
    BlockQuery,
    BlockResults,
    Box,
    block_margin_m,
    evaluate_queries,
    grow_box,
)

log = logging.getLogger(__name__)

__all__ = ["blockwise_accuracy_report"]


def _block_groups(*clouds: np.ndarray, size: float):
    """(key, [indices of each cloud's points in block key]) for every block holding any."""
    ij = [np.floor(c[:, :2] / size).astype(np.int64) for c in clouds]
    keys = np.unique(np.concatenate(ij), axis=0)
    orders = [np.lexsort((a[:, 1], a[:, 0])) for a in ij]
    sorted_ij = [a[o] for a, o in zip(ij, orders)]
    for key in keys:
        groups = []
        for a, o in zip(sorted_ij, orders):
            lo = np.searchsorted(a[:, 0], key[0], side="left")
            hi = np.searchsorted(a[:, 0], key[0], side="right")
            sub = a[lo:hi, 1]
            s = lo + np.searchsorted(sub, key[1], side="left")
            e = lo + np.searchsorted(sub, key[1], side="right")
            groups.append(np.sort(o[s:e]))
        yield (int(key[0]), int(key[1])), groups


def blockwise_accuracy_report(
    points: np.ndarray,
    filtered: np.ndarray,
    reference: BlockedReference,
    srtm_z: np.ndarray,
    *,
    k: int = DEFAULT_KNN,
    near_threshold_m: float = DEFAULT_NEAR_THRESHOLD_M,
    coverage_gap_m: float = DEFAULT_COVERAGE_GAP_M,
    workers: int = 1,
    block_size_m: float = DEFAULT_BLOCK_SIZE_M,
    margin_m: float | None = None,
) -> tuple[dict, dict[str, np.ndarray]]:
    """:func:`saropt.evaluation.api.accuracy_report`, block by block (the same results, bit for bit).

    Parameters
    ----------
    points, filtered, srtm_z, k, near_threshold_m, coverage_gap_m, workers : as
        :func:`saropt.evaluation.api.accuracy_report`.
    reference : the LiDAR as a :class:`BlockedReference` (same CRS and datum as ``points``).
    block_size_m : side of the square ground blocks [m].
    margin_m : first halo margin [m]; default :func:`block_margin_m`. Any value gives the
        same results, only the time and memory change.

    Returns
    -------
    report, arrays : as :func:`saropt.evaluation.api.accuracy_report`; ``report["blocks"]`` adds
        the blocks evaluated, the margin, the points evaluated again in a wider halo, the
        halos widened for want of k points and the largest halo [points].
    """
    pts = check_xyz(points, "points")
    srtm_z = np.asarray(srtm_z, dtype=np.float64)
    if srtm_z.shape != (len(pts),):
        raise InputError(f"srtm_z must have shape ({len(pts)},), got {srtm_z.shape}",
                         field="srtm_z")
    if not block_size_m > 0:
        raise InputError(f"block size must be > 0 m, got {block_size_m}", field="block_size_m")
    if reference.count < max(k, 3):
        raise InputError(f"reference has {reference.count} points, need at least {max(k, 3)}",
                         field="reference")
    filt = check_xyz(filtered, "filtered")
    mins, maxs = np.asarray(reference.mins), np.asarray(reference.maxs)
    margin = block_margin_m(reference.count, mins, maxs, k=k, coverage_gap_m=coverage_gap_m) \
        if margin_m is None else max(float(margin_m), BlockCoverage.reach_m(coverage_gap_m))
    ctx = BlockContext(origin=reference_origin(mins, maxs),
                   whole=(mins[0], mins[1], maxs[0], maxs[1]), k=k, workers=workers,
                   results={"original": BlockResults(len(pts)),
                            "cloudcompare": BlockResults(len(pts), components=False),
                            "filtered": BlockResults(len(filt)), "srtm": BlockResults(len(pts))})
    cov_p = BlockCoverage(mins[:2], pts[:, :2].min(axis=0), coverage_gap_m)
    cov_f = BlockCoverage(mins[:2], filt[:, :2].min(axis=0), coverage_gap_m)
    inside = np.zeros(len(pts), bool)
    filt_inside = np.zeros(len(filt), bool)
    blocks = 0
    for (i, j), (ip, jf) in _block_groups(pts, filt, size=block_size_m):
        box = (i * block_size_m, j * block_size_m, (i + 1) * block_size_m,
               (j + 1) * block_size_m)
        halo = reference.load_box(*grow_box(box, margin))
        inside[ip] = cov_p.inside(pts[ip, :2], halo[:, :2])
        filt_inside[jf] = cov_f.inside(filt[jf, :2], halo[:, :2])
        ip, jf = ip[inside[ip]], jf[filt_inside[jf]]
        hs = ip[np.isfinite(srtm_z[ip])]
        queries = [BlockQuery("original", pts[ip], ip), BlockQuery("cloudcompare", pts[ip], ip, True),
                   BlockQuery("filtered", filt[jf], jf),
                   BlockQuery("srtm", np.column_stack([pts[hs, :2], srtm_z[hs]]), hs)]
        first = [halo]  # the halo just loaded serves the first round

        def load(b: Box, first=first) -> np.ndarray:
            return first.pop() if first else reference.load_box(*b)

        evaluate_queries(queries, box, margin, load, ctx)
        blocks += 1
    check_coverage(inside, coverage_gap_m)
    if not filt_inside.any():  # the whole-cloud path's error (check_xyz)
        raise InputError("the point cloud is empty: nothing to evaluate", field="points")
    has_srtm = inside & np.isfinite(srtm_z)
    if not has_srtm.any():
        srtm_points(pts, srtm_z, has_srtm)  # raises its error: SRTM void everywhere
    # each cloud's results are dropped once copied out, to keep the peak low
    res = ctx.results
    cc_distance, _ = res.pop("cloudcompare").take(inside)
    filtered_pair = res.pop("filtered").take(filt_inside)
    srtm_pair = res.pop("srtm").take(has_srtm)
    whole = res.pop("original")
    # these three BlockResults hold components (only cloudcompare's has none)
    report, arrays = assemble_report(inside, whole.take(inside), cc_distance, filtered_pair,  # type: ignore[arg-type]
                                     srtm_pair, k=k, near_threshold_m=near_threshold_m,  # type: ignore[arg-type]
                                     coverage_gap_m=coverage_gap_m,
                                     full=(whole.distance, whole.components))  # type: ignore[arg-type]
    report["blocks"] = {"block_size_m": float(block_size_m), "margin_m": margin,
                        "blocks": blocks, "reevaluated_points": ctx.reevaluated,
                        "widened_halos": ctx.widened, "largest_halo_points": ctx.largest_halo}
    log.info("blockwise: %d blocks of %.0f m, margin %.1f m, %d points evaluated again in a "
             "wider halo, %d halos widened for want of k points, largest halo %d points",
             blocks, block_size_m, margin, ctx.reevaluated, ctx.widened, ctx.largest_halo)
    return report, arrays
