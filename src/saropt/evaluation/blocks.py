"""Blockwise accuracy evaluation: memory bounded by a block size, not by the area.

The block evaluation here serves :func:`saropt.evaluation.stream.streamed_accuracy_report`
(production: the clouds binned on disk too) and the in-memory
:func:`saropt.evaluation.reference.blockwise_accuracy_report` (the tests' oracle); both
return the report and arrays of :func:`saropt.evaluation.api.accuracy_report`, bit for bit,
without ever holding the whole reference LiDAR. The ground is cut into square blocks of ``block_size_m`` (block (i, j):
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
    PlaneDistances,
    knn_plane_distances,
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
