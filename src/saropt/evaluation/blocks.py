"""Blockwise accuracy evaluation: memory bounded by a block size, not by the area.

:func:`blockwise_accuracy_report` returns the report and arrays of
:func:`saropt.evaluation.api.accuracy_report`, bit for bit, without ever holding the whole
reference LiDAR. The ground is cut into square blocks of ``block_size_m`` (block (i, j):
i * size <= x < (i + 1) * size, the same for y); for each block that holds reconstructed
points, the reference points within the block plus a margin (its *halo*) are loaded from a
:class:`BlockedReference` (on disk: :class:`saropt.io.point_bins.PointBlockStore`), and

* coverage: the occupancy grid of :func:`saropt.evaluation.api.inside_coverage`, on the same
  lattice, in a window around the block's points. Exact, because the margin holds every
  cell within the coverage gap of the block.
* distances: a kd-tree over the halo. A point's result depends only on the reference points
  within its support radius (``PlaneDistances.support_m``: the k-th neighbour distance),
  and ties are broken by coordinates (:mod:`saropt.evaluation.api`), so a halo that holds that
  disc gives the global tree's bits. A point whose support reaches within EDGE_SAFETY_M of
  the halo's edge (a point high above the LiDAR surface, in a gap of it, on a sparse border)
  is evaluated again, grouped with its neighbours in cells of FALLBACK_CELL_M, against the
  reference within its support radius: the radius found in a subset is never shorter than
  the true one, so that settles it (the CloudCompare variant, whose support goes through
  the nearest point, may need one more round). A halo with fewer than k points is widened
  by MARGIN_GROWTH, until it holds the whole reference.

Memory: one block's halo and its tree, plus the reconstructed clouds (N points, which the
outputs hold anyway). The margin: :func:`block_margin_m`. :mod:`saropt.evaluation.stream` runs
the same block evaluation on clouds binned on disk, holding none of them whole.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.ndimage import distance_transform_edt
from scipy.spatial import cKDTree

from saropt.streaming import sizes
from saropt.errors import InputError
from saropt.evaluation.api import (
    COVERAGE_CELLS_PER_GAP,
    DEFAULT_COVERAGE_GAP_M,
    DEFAULT_KNN,
    DEFAULT_NEAR_THRESHOLD_M,
    PlaneDistances,
    check_xyz,
    assemble_report,
    check_coverage,
    knn_plane_distances,
    reference_origin,
    srtm_points,
)

log = logging.getLogger(__name__)

DEFAULT_BLOCK_SIZE_M = sizes.EVAL_BLOCK_SIZE_M  # saropt.streaming.sizes
#: least halo margin [m]. A reconstructed point's k-th LiDAR neighbour (in 3-D) is about as
#: far as its height error: on the Munich census cloud inside coverage, median 1.4 m, 99 %
#: below 19 m, largest 31 m. Measured blockwise time (250 m blocks): margin 10 m, 11 133
#: points evaluated again, 25 s; 20 m, 429 points, 18 s; 30 m, none, 15 s; 40 m, 15.6 s;
#: 60 m, 16.8 s
MIN_MARGIN_M = 30.0
#: the margin is at least this many mean neighbour spacings sqrt(k / (pi rho)) [-]
MARGIN_SPACINGS = 8.0
#: a support radius must stay this far inside the halo's edge (rounding of the edge) [m]
EDGE_SAFETY_M = 1e-6
#: points needing a wider halo are regrouped in square cells of this side [m]
FALLBACK_CELL_M = 25.0
#: each further round widens the margin at least by this factor [-]
MARGIN_GROWTH = 1.5

Box = tuple[float, float, float, float]  # x0, y0, x1, y1 [m]


class BlockedReference(Protocol):
    """A reference cloud readable by ground box (e.g. ``saropt.io.point_bins.PointBlockStore``).

    ``count`` points, exact ``mins`` / ``maxs`` (3,) of x, y, z [m]; ``load_box(x0, y0, x1,
    y1)`` returns the (n, 3) points with x0 <= x <= x1 and y0 <= y <= y1.
    """

    count: int
    mins: np.ndarray
    maxs: np.ndarray

    def load_box(self, x0: float, y0: float, x1: float, y1: float) -> np.ndarray: ...


class ArrayReference:
    """A reference held in memory, with the :class:`BlockedReference` interface."""

    def __init__(self, xyz: np.ndarray):
        self.xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        self.count = len(self.xyz)
        self.mins = self.xyz.min(axis=0) if self.count else np.full(3, np.inf)
        self.maxs = self.xyz.max(axis=0) if self.count else np.full(3, -np.inf)
        self.loads = 0  # load_box calls, for tests

    def load_box(self, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
        self.loads += 1
        return _crop(self.xyz, (x0, y0, x1, y1))


def _crop(xyz: np.ndarray, box: Box) -> np.ndarray:
    x0, y0, x1, y1 = box
    keep = (xyz[:, 0] >= x0) & (xyz[:, 0] <= x1) & (xyz[:, 1] >= y0) & (xyz[:, 1] <= y1)
    return xyz[keep]


def grow_box(box: Box, m: float) -> Box:
    return (box[0] - m, box[1] - m, box[2] + m, box[3] + m)


def _contains(outer: Box, inner: Box) -> bool:
    return (outer[0] <= inner[0] and outer[1] <= inner[1] and outer[2] >= inner[2]
            and outer[3] >= inner[3])


def block_margin_m(count: int, mins: np.ndarray, maxs: np.ndarray, *, k: int = DEFAULT_KNN,
                   coverage_gap_m: float = DEFAULT_COVERAGE_GAP_M) -> float:
    """First halo margin [m]: the largest of MIN_MARGIN_M, MARGIN_SPACINGS mean neighbour
    spacings sqrt(k / (pi rho)) at the reference's mean density rho [1/m^2] over its box,
    and the coverage window's reach (see :class:`BlockCoverage`)."""
    area = max(float((maxs[0] - mins[0]) * (maxs[1] - mins[1])), 1.0)
    spacing = np.sqrt(k / (np.pi * max(count, 1) / area))
    return float(max(MIN_MARGIN_M, MARGIN_SPACINGS * spacing, BlockCoverage.reach_m(coverage_gap_m)))


class BlockCoverage:
    """:func:`saropt.evaluation.api.inside_coverage` of one cloud, evaluated block by block on the
    same cell lattice (origin ``lo``), so its answers are the same. ``points_min_xy``: (2,)
    the cloud's least x and y [m]."""

    def __init__(self, ref_min_xy: np.ndarray, points_min_xy: np.ndarray, gap_m: float):
        self.gap = float(gap_m)
        self.cell = self.gap / COVERAGE_CELLS_PER_GAP
        pad = COVERAGE_CELLS_PER_GAP + 2
        self.lo = np.minimum(ref_min_xy, points_min_xy) - pad * self.cell
        self.w = int(np.ceil(self.gap / self.cell)) + 1  # window half-width [cells]

    @staticmethod
    def reach_m(gap_m: float) -> float:
        """Margin [m] that holds every reference point whose cell can be within the gap of a
        cell of the block (window half-width plus one cell of truncation and one spare)."""
        cell = gap_m / COVERAGE_CELLS_PER_GAP
        return (int(np.ceil(gap_m / cell)) + 3) * cell

    def inside(self, q_xy: np.ndarray, ref_xy: np.ndarray) -> np.ndarray:
        if len(q_xy) == 0:
            return np.zeros(0, bool)
        pij = ((q_xy - self.lo) / self.cell).astype(np.int64)
        lo_ij, hi_ij = pij.min(axis=0) - self.w, pij.max(axis=0) + self.w
        rij = ((ref_xy - self.lo) / self.cell).astype(np.int64)
        rij = rij[np.all((rij >= lo_ij) & (rij <= hi_ij), axis=1)]
        if len(rij) == 0:
            return np.zeros(len(q_xy), bool)
        occupied = np.zeros(tuple(hi_ij - lo_ij + 1), bool)
        occupied[rij[:, 0] - lo_ij[0], rij[:, 1] - lo_ij[1]] = True
        dist_cells = distance_transform_edt(~occupied)
        return dist_cells[pij[:, 0] - lo_ij[0], pij[:, 1] - lo_ij[1]] * self.cell <= self.gap


class BlockResults:
    """Per-point distances (N,) of one cloud and, if ``components``, their X, Y, Z parts
    (N, 3) [m], NaN until filled block by block at the points' indices."""

    def __init__(self, n: int, components: bool = True):
        self.done = np.zeros(n, bool)
        self.distance = np.full(n, np.nan)
        self.components = np.full((n, 3), np.nan) if components else None

    def put(self, idx: np.ndarray, pd: PlaneDistances, ok: np.ndarray) -> None:
        i = idx[ok]
        self.done[i] = True
        self.distance[i] = pd.distance[ok]
        if self.components is not None:
            self.components[i] = pd.components[ok]

    def take(self, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """(distance (n,), components (n, 3) or None) [m] of the points under ``mask``, in
        their order."""
        if not self.done[mask].all():
            raise RuntimeError("blockwise evaluation left points without a result")
        return self.distance[mask], (None if self.components is None else self.components[mask])


@dataclass
class BlockQuery:
    """One cloud's points of a block: coordinates (n, 3), their indices, the distance kind."""

    name: str
    xyz: np.ndarray
    idx: np.ndarray
    cloudcompare: bool = False


@dataclass
class BlockContext:
    origin: np.ndarray
    whole: Box  # the reference's ground box
    k: int
    workers: int
    results: dict[str, BlockResults]
    reevaluated: int = 0
    widened: int = 0
    largest_halo: int = 0


def evaluate_queries(queries: list[BlockQuery], box: Box, margin: float,
              load: Callable[[Box], np.ndarray], ctx: BlockContext) -> None:
    """Distances of ``queries`` (points inside ``box``) against the reference within ``box``
    grown by ``margin``, with the fallback rounds for the points whose support leaves it."""
    queries = [q for q in queries if len(q.xyz)]
    if not queries:
        return
    halo = grow_box(box, margin)
    ref = load(halo)
    ctx.largest_halo = max(ctx.largest_halo, len(ref))
    complete = _contains(halo, ctx.whole)  # every reference point is in ref
    failed: list[tuple[BlockQuery, np.ndarray]] = []
    if len(ref) >= ctx.k:
        tree = (cKDTree(ref - ctx.origin, balanced_tree=False, compact_nodes=False), ctx.origin)
        for q in queries:
            pd = knn_plane_distances(q.xyz, tree=tree, k=ctx.k, cloudcompare=q.cloudcompare,
                                     workers=ctx.workers)
            x, y = q.xyz[:, 0], q.xyz[:, 1]
            edge = np.minimum(np.minimum(x - halo[0], halo[2] - x),
                              np.minimum(y - halo[1], halo[3] - y))
            ok = complete | (pd.support_m <= edge - EDGE_SAFETY_M)
            ctx.results[q.name].put(q.idx, pd, ok)
            if not ok.all():
                failed.append((BlockQuery(q.name, q.xyz[~ok], q.idx[~ok], q.cloudcompare),
                               pd.support_m[~ok]))  # type: ignore[index]  # knn_plane_distances sets it
    elif complete:  # cannot happen: the caller checked the reference's size
        raise InputError(f"reference has {len(ref)} points, need at least {ctx.k}",
                         field="reference")
    else:  # too few points in the halo: widen it
        ctx.widened += 1
        evaluate_queries(queries, box, margin * MARGIN_GROWTH, load, ctx)
        return
    if not failed:
        return
    ctx.reevaluated += sum(len(q.xyz) for q, _ in failed)
    # regroup in small cells, each against the reference within its points' support
    xy = np.concatenate([q.xyz[:, :2] for q, _ in failed])
    support = np.concatenate([s for _, s in failed])
    which = np.concatenate([np.full(len(q.xyz), i) for i, (q, _) in enumerate(failed)])
    row = np.concatenate([np.arange(len(q.xyz)) for q, _ in failed])
    cells = np.floor(xy / FALLBACK_CELL_M).astype(np.int64)
    keys, inverse = np.unique(cells, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    need = np.zeros(len(keys))
    np.maximum.at(need, inverse, support)
    margins = np.maximum(need + 2 * EDGE_SAFETY_M, margin * MARGIN_GROWTH)
    wide_box = grow_box(box, float(margins.max()))
    wide = load(wide_box)
    ctx.largest_halo = max(ctx.largest_halo, len(wide))

    def load_sub(b: Box) -> np.ndarray:
        return _crop(wide, b) if _contains(wide_box, b) else load(b)

    for g, key in enumerate(keys):
        members = inverse == g
        cell_box = (max(box[0], key[0] * FALLBACK_CELL_M), max(box[1], key[1] * FALLBACK_CELL_M),
                    min(box[2], (key[0] + 1) * FALLBACK_CELL_M),
                    min(box[3], (key[1] + 1) * FALLBACK_CELL_M))
        sub = []
        for i, (q, _) in enumerate(failed):
            r = row[members & (which == i)]
            sub.append(BlockQuery(q.name, q.xyz[r], q.idx[r], q.cloudcompare))
        evaluate_queries(sub, cell_box, float(margins[g]), load_sub, ctx)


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
