"""Tiles in SAR geometry: layout with overlap, the core / outer windows, crops (the whole-array
merges, the oracles of the streamed ones, are in :mod:`saropt.tiling.reference`).

A study area is matched and reconstructed tile by tile so that a large scene becomes many
independent jobs whose memory does not grow with the scene (docs/design.md, "Tiles and clusters"). The image
(rows, cols) is cut into a grid of **cores** that partition it exactly; each tile is
processed on its **outer** window, the core grown by an overlap on every side (clipped to
the image). Merging takes every output pixel from the one tile whose core contains it, so
the merged raster has no seams and no pixel is written twice; a point cloud is merged by
keeping, from each tile, only the points whose source SAR pixel lies in its core.

Why an overlap, and how large (:func:`overlap_px`): semi-global matching aggregates costs
along 8 or 16 straight paths that start at the image border (Hirschmueller 2008, Eq. 12);
a tile border is an artificial path start. A path's memory of its start fades within a few
P2 jumps: on noisy cost volumes of 21 and 61 hypotheses, 16-path winners computed in tiles
equal the untiled ones with 48 px of context and differ at 1-2 pixels in 65 000 with 32
px (:data:`DEFAULT_SGM_CONTEXT_PX`, measured by ``tests/tiling/test_layout.py``). The
left-right check of epipolar matching compares a pixel with every reference pixel whose
hypotheses land on the same pixel of the other image: those lie along the conjugate
epipolar curve, as many pixels away as the search range is long (one hypothesis moves the
sample about one pixel, so about ``n_hypotheses`` px), and their own costs need the SGM
context too. Hence ``overlap = n_hypotheses + window // 2 + sgm_context``, with the census
/ MI window half-size because a pixel's cost reads its neighbours. Finally the overlap and
the core edges are rounded up to multiples of ``2**(levels - 1)`` so every hierarchy level
of a tile samples the same pixels as the untiled image. The search range also sizes the
window of the other image a tile needs (:func:`footprint_window`).

Windows are half-open ``(row0, row1, col0, col1)`` in full-image pixel indices (row, col
zero-based at pixel centres, the RPC LINE/SAMP convention).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from saropt.errors import InputError
from saropt.streaming.windows import contains, grow, slices, slices_within, window_shape

logger = logging.getLogger(__name__)

#: SGM path context [px]: the distance after which a path's memory of its start has faded;
#: 16-path winners on noisy 21- and 61-hypothesis volumes: 0 of 65 536 pixels differ from
#: untiled at 48 px, 1-2 at 32 px, 25-47 at 16 px (see the module docstring)
DEFAULT_SGM_CONTEXT_PX = 48
#: tiles narrower than this [px] are merged into their neighbour by :func:`tile_layout`
MIN_CORE_PX = 16


@dataclass(frozen=True)
class Tile:
    """One tile of a layout.

    Attributes
    ----------
    row, col : position in the tile grid (0-based).
    core : (row0, row1, col0, col1) half-open window [px] the tile is responsible for.
    outer : (row0, row1, col0, col1) half-open window [px] the tile is computed on
        (core plus overlap, clipped to the image); contains ``core``.
    """

    row: int
    col: int
    core: tuple[int, int, int, int]
    outer: tuple[int, int, int, int]

    @property
    def name(self) -> str:
        """Stable identifier used in file paths, e.g. ``r000_c001``."""
        return f"r{self.row:03d}_c{self.col:03d}"

    @property
    def outer_shape(self) -> tuple[int, int]:
        return window_shape(self.outer)

    @property
    def core_shape(self) -> tuple[int, int]:
        return window_shape(self.core)

    @property
    def core_in_outer(self) -> tuple[slice, slice]:
        """Slices selecting the core inside an array of the outer window."""
        return slices_within(self.core, self.outer)

    @property
    def outer_slices(self) -> tuple[slice, slice]:
        """Slices selecting the outer window in a full-image array."""
        return slices(self.outer)

    @property
    def core_slices(self) -> tuple[slice, slice]:
        """Slices selecting the core in a full-image array."""
        return slices(self.core)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "row": self.row, "col": self.col,
                "core": list(self.core), "outer": list(self.outer)}  # fmt: skip

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Tile":
        try:
            # four ints each: _check_window below says so
            tile = cls(int(d["row"]), int(d["col"]), tuple(int(v) for v in d["core"]),  # type: ignore[arg-type]
                       tuple(int(v) for v in d["outer"]))  # type: ignore[arg-type]  # fmt: skip
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"not a tile record: {exc}", field="tiles") from exc
        _check_window(tile.core, "core")
        _check_window(tile.outer, "outer")
        if not contains(tile.outer, tile.core):
            raise InputError(f"outer window {tile.outer} does not contain core {tile.core}", field="tiles")
        return tile


def _check_window(w, what: str) -> None:
    if len(w) != 4 or not (0 <= w[0] < w[1] and 0 <= w[2] < w[3]):
        raise InputError(f"{what} window {tuple(w)} is not (row0 < row1, col0 < col1) >= 0", field="tiles")


def parallax_px_per_m(ref_model, other_model, row: float, col: float, height_m: float,
                      dh_m: float = 1.0) -> float:
    """How far a reference pixel's match moves in the other image per metre of height [px/m].

    The reference pixel (row, col) is localized at ``height_m`` and ``height_m + dh_m`` and
    both points are projected into the other image: the distance over ``dh_m``.
    """
    pos = []
    for h in (height_m, height_m + dh_m):
        lon, lat = ref_model.localize(np.float64(row), np.float64(col), np.float64(h))
        pos.append(np.asarray(other_model.project(lon, lat, np.float64(h)), dtype=np.float64))
    speed = float(np.hypot(*(pos[1] - pos[0])) / dh_m)
    if not np.isfinite(speed) or speed <= 0:
        raise InputError(f"no parallax between the images at pixel ({row}, {col}): {speed} px/m",
                         field="models")
    return speed


def hierarchy_alignment(levels: int) -> int:
    """Pixel multiple that keeps every level of a ``levels``-level pyramid aligned [px]."""
    if levels < 1:
        raise InputError(f"levels must be >= 1, got {levels}", field="levels")
    return 2 ** (levels - 1)


def overlap_px(
    n_hypotheses: int,
    *,
    window: Sequence[int] = (7, 9),
    levels: int = 4,
    sgm_context_px: int = DEFAULT_SGM_CONTEXT_PX,
    align: int | None = None,
) -> int:
    """Overlap of each tile on every side [px], from the search range and the SGM context.

    ``overlap = ceil_align(n_hypotheses + max(window) // 2 + sgm_context_px)`` where
    ``ceil_align`` rounds up to ``align`` (default :func:`hierarchy_alignment` ``(levels)``;
    see the module docstring for the reasons).

    Parameters
    ----------
    n_hypotheses : number of height hypotheses of the search range at full resolution
        (e.g. ``2 * height_halfrange_m / height_step_m + 1``) [-].
    window : matching window (rows, cols) [px] (census window; MI is pixel-wise).
    levels : hierarchy levels of hierarchical matching [-].

    The defaults are the shipped run's (``matching.census_window``, ``matching.levels``,
    ``tiling.sgm_context_px`` in config/config.yaml).
    sgm_context_px : SGM path context beyond the search range [px].
    """
    if n_hypotheses < 1:
        raise InputError(f"n_hypotheses must be >= 1, got {n_hypotheses}", field="n_hypotheses")
    if sgm_context_px < 0:
        raise InputError(f"sgm_context_px must be >= 0, got {sgm_context_px}", field="sgm_context_px")
    align = hierarchy_alignment(levels) if align is None else int(align)
    raw = int(n_hypotheses) + max(int(w) for w in window) // 2 + int(sgm_context_px)
    return int(math.ceil(raw / align) * align)


def _edges(n: int, size: int, align: int) -> list[int]:
    """Core edges along one axis: equal aligned parts of at most ``size + align`` px.

    The part length is ``n / ceil(n / size)`` rounded up to ``align`` (and to at least
    MIN_CORE_PX); a last part thinner than MIN_CORE_PX is joined to the one before.
    """
    count = max(1, math.ceil(n / size))
    step = max(math.ceil(n / count / align) * align, math.ceil(MIN_CORE_PX / align) * align)
    edges = list(range(0, n, step)) + [n]
    if len(edges) > 2 and edges[-1] - edges[-2] < MIN_CORE_PX:
        del edges[-2]
    return edges


def tile_layout(
    shape: Sequence[int],
    tile_size: int | Sequence[int],
    overlap: int,
    *,
    align: int = 1,
) -> list[Tile]:
    """Cut an image into tiles whose cores partition it exactly.

    Parameters
    ----------
    shape : (rows, cols) of the image [px].
    tile_size : largest core size [px], one number or (rows, cols). Cores are about equal
        (no thin last tile); an image smaller than a tile gives one tile.
    overlap : margin added on every side of a core, clipped to the image [px].
    align : core edges are multiples of this [px] (hierarchy alignment).

    Returns
    -------
    Tiles in row-major grid order.
    """
    rows, cols = (int(shape[0]), int(shape[1]))
    if rows < 1 or cols < 1:
        raise InputError(f"image shape must be positive, got {tuple(shape)}", field="shape")
    # np.isscalar narrows to numpy's scalar types, and not at all in the else branch
    ts: tuple[Any, ...] = (tile_size, tile_size) if np.isscalar(tile_size) else tuple(tile_size)  # type: ignore[arg-type]
    if len(ts) != 2 or min(int(t) for t in ts) < MIN_CORE_PX:
        raise InputError(f"tile_size must be >= {MIN_CORE_PX} px, got {tile_size!r}", field="tile_size_px")
    if overlap < 0:
        raise InputError(f"overlap must be >= 0, got {overlap}", field="overlap_px")
    if align < 1:
        raise InputError(f"align must be >= 1, got {align}", field="align")
    redges = _edges(rows, int(ts[0]), align)
    cedges = _edges(cols, int(ts[1]), align)
    tiles = []
    for i, (r0, r1) in enumerate(zip(redges[:-1], redges[1:])):
        for j, (c0, c1) in enumerate(zip(cedges[:-1], cedges[1:])):
            tiles.append(Tile(i, j, (r0, r1, c0, c1), grow((r0, r1, c0, c1), overlap, (rows, cols))))
    logger.info("tile layout of %dx%d px: %dx%d tiles, overlap %d px", rows, cols,
                len(redges) - 1, len(cedges) - 1, overlap)
    return tiles


def layout_to_dict(shape: Sequence[int], tiles: Iterable[Tile], **info) -> dict[str, Any]:
    """A JSON-ready record of a layout (``shape``, ``tiles`` and any extra ``info``)."""
    return {"shape": [int(shape[0]), int(shape[1])], **info, "tiles": [t.to_dict() for t in tiles]}


def layout_from_dict(d: Mapping[str, Any]) -> tuple[tuple[int, int], list[Tile]]:
    """Inverse of :func:`layout_to_dict`; checks that the cores partition the image."""
    try:
        shape = (int(d["shape"][0]), int(d["shape"][1]))
        tiles = [Tile.from_dict(t) for t in d["tiles"]]
    except (KeyError, TypeError, IndexError) as exc:
        raise InputError(f"not a tile layout record: {exc}", field="tiles") from exc
    check_partition(shape, tiles)
    return shape, tiles


def check_partition(shape: Sequence[int], tiles: Sequence[Tile]) -> None:
    """Raise InputError unless the tile cores cover ``shape`` exactly once."""
    count = np.zeros((int(shape[0]), int(shape[1])), dtype=np.int32)
    for t in tiles:
        if t.outer[1] > count.shape[0] or t.outer[3] > count.shape[1]:
            raise InputError(f"tile {t.name} outer window {t.outer} exceeds image {tuple(shape)}", field="tiles")
        count[t.core_slices] += 1
    if not np.all(count == 1):
        bad = np.argwhere(count != 1)[0]
        raise InputError(
            f"tile cores do not partition the image: pixel {tuple(int(v) for v in bad)} is in "
            f"{int(count[tuple(bad)])} cores (expected exactly 1)", field="tiles",
        )


def crop(full: np.ndarray, tile: Tile) -> np.ndarray:
    """The tile's outer window of a full-image array (last two axes are rows, cols)."""
    rs, cs = tile.outer_slices
    return full[..., rs, cs]


def in_core(tile: Tile, sar_row: np.ndarray, sar_col: np.ndarray) -> np.ndarray:
    """True where the SAR pixel (row, col) [px, full-image, pixel centres] lies in the core.

    A sub-pixel position belongs to the pixel whose centre is nearest
    (``floor(x + 0.5)``), so every position belongs to exactly one core.
    """
    r = np.floor(np.asarray(sar_row, dtype=np.float64) + 0.5)
    c = np.floor(np.asarray(sar_col, dtype=np.float64) + 0.5)
    r0, r1, c0, c1 = tile.core
    return (r >= r0) & (r < r1) & (c >= c0) & (c < c1)


def border_mask(shape: Sequence[int], tiles: Sequence[Tile], margin: int) -> np.ndarray:
    """Boolean mask of pixels within ``margin`` px of an inner core border (for tests and
    reports: where tiled and untiled results may differ)."""
    mask = np.zeros((int(shape[0]), int(shape[1])), dtype=bool)
    for t in tiles:
        r0, r1, c0, c1 = t.core
        for e in {r0, r1} - {0, int(shape[0])}:
            mask[max(0, e - margin):e + margin, c0:c1] = True
        for e in {c0, c1} - {0, int(shape[1])}:
            mask[r0:r1, max(0, e - margin):e + margin] = True
    return mask


def crop_rpc(rpc, window: Sequence[int]):
    """The RPC of a crop ``window`` (row0, row1, col0, col1) of its image (exact: only the
    LINE_OFF / SAMP_OFF change, row_crop = row - row0), with the crop's shape."""
    from saropt.sensors.rpc import RPCModel

    r0, r1, c0, c1 = (int(v) for v in window)
    moved = rpc.shifted(-r0, -c0)
    return RPCModel(moved.to_gdal(), shape=(r1 - r0, c1 - c0), height_range=rpc.height_range)


def _no_check(fn) -> dict:
    """``check_validity=False`` for models whose method takes it (RPCModel), else nothing."""
    import inspect

    return {"check_validity": False} if "check_validity" in inspect.signature(fn).parameters else {}


#: spacing of the border samples of a window traced into the other image [px]
FOOTPRINT_STEP_PX = 16


def footprint_window(
    ref_model,
    other_model,
    window: Sequence[int],
    heights: Sequence[float],
    other_shape: Sequence[int],
    *,
    margin_px: int = 0,
    step_px: int = FOOTPRINT_STEP_PX,
) -> tuple[int, int, int, int] | None:
    """Window of the other image that a reference window sees over a height range.

    The border of ``window`` (sampled every ``step_px``) is localized by ``ref_model`` at
    every height of ``heights`` [m] and projected by ``other_model``; the bounding box of
    those positions, grown by ``margin_px`` and clipped to ``other_shape``, is returned as
    a half-open (row0, row1, col0, col1), or None when it misses the image. The epipolar
    curves of a window's pixels are nearly straight (paper 3.3), so the border at the
    extreme heights bounds them; ``margin_px`` covers the matching window and the curvature.
    """
    r0, r1, c0, c1 = (int(v) for v in window)
    rs = np.unique(np.r_[np.arange(r0, r1, step_px), r1 - 1]).astype(np.float64)
    cs = np.unique(np.r_[np.arange(c0, c1, step_px), c1 - 1]).astype(np.float64)
    row = np.r_[rs, rs, np.full(cs.size, r0, float), np.full(cs.size, r1 - 1, float)]
    col = np.r_[np.full(rs.size, c0, float), np.full(rs.size, c1 - 1, float), cs, cs]
    orow, ocol = [], []
    for h in heights:  # RPCs extrapolate here: the box only needs to bound the curves
        lon, lat = ref_model.localize(row, col, np.full(row.shape, float(h)), **_no_check(ref_model.localize))
        pr, pc = other_model.project(lon, lat, np.full(row.shape, float(h)), **_no_check(other_model.project))
        orow.append(np.asarray(pr, float))
        ocol.append(np.asarray(pc, float))
    orow, ocol = np.concatenate(orow), np.concatenate(ocol)
    ok = np.isfinite(orow) & np.isfinite(ocol)
    if not ok.any():
        return None
    box = (int(np.floor(orow[ok].min())), int(np.ceil(orow[ok].max())) + 1,
           int(np.floor(ocol[ok].min())), int(np.ceil(ocol[ok].max())) + 1)
    a0, a1, b0, b1 = grow(box, int(margin_px), other_shape)
    if a0 >= a1 or b0 >= b1:
        return None
    return (a0, a1, b0, b1)
