"""Where a reference pixel at a given height lands in the other image, on a coarse grid.

For every reference pixel (r, c) and height h the position in the other image is
``other.project(*ref.localize(r, c, h), h)`` (its epipolar curve as h varies, paper 2.2).
Computing that for every pixel and every height hypothesis is the expensive part of
SAR-optical matching; like the paper we compute it on a coarse grid and interpolate:

- at grid nodes every ``spacing`` px (rows and cols, the last row / col included) and at
  ``degree + 1`` Chebyshev heights of the search interval, the exact positions are
  computed; along h each node's curve is the interpolating polynomial of that degree in
  t = (h - h_mid) / h_half (the curves are nearly straight, paper 3.3: a quadratic fits
  to far below 0.01 px over 0-1200 m);
- between nodes the polynomial coefficients are interpolated bilinearly.

`fit_projection_grid` measures the interpolation error against exact projections at the
cell centres (the farthest points from the nodes) at random heights, and halves the
spacing until the largest error is below ``tolerance_px`` (0.05 px by default).
"""

from __future__ import annotations

import inspect
import logging
from dataclasses import dataclass

import numpy as np
from numba import njit

from saropt.errors import InputError
from saropt.sensors.base import SensorModel
from saropt.parallel import PARALLEL_BODY_ERRORS, run_chunks

log = logging.getLogger(__name__)

#: largest interpolation error allowed [px of the other image] (target: < 0.05 px)
GRID_TOLERANCE_PX = 0.05
#: first grid spacing tried [px of the reference image]
GRID_START_SPACING_PX = 64
#: polynomial degree along height (cubic: far inside the tolerance over +-100 m)
HEIGHT_DEGREE = 3
#: random test heights per cell centre when measuring the interpolation error
TEST_HEIGHTS = 2


def _kw(fn) -> dict:
    """``check_validity=False`` for models that accept it (matching extrapolates a little
    beyond a fitted RPC's box at the image border)."""
    params = inspect.signature(fn).parameters
    return {"check_validity": False} if "check_validity" in params else {}


def exact_positions(ref: SensorModel, other: SensorModel, rows, cols, heights):
    """(row, col) in ``other`` of reference pixels at heights, broadcast; NaN on failure."""
    rows, cols, heights = np.broadcast_arrays(np.asarray(rows, float), np.asarray(cols, float),
                                              np.asarray(heights, float))
    try:
        lon, lat = ref.localize(rows, cols, heights, **_kw(ref.localize))
        orow, ocol = other.project(lon, lat, heights, **_kw(other.project))
    except Exception as exc:   # a model without check_validity may refuse some points
        log.warning("exact projection failed in bulk (%s); retrying point by point", exc)
        orow = np.full(rows.shape, np.nan)
        ocol = np.full(rows.shape, np.nan)
        for i in np.ndindex(rows.shape):
            try:
                lo, la = ref.localize(rows[i], cols[i], heights[i])
                orow[i], ocol[i] = other.project(lo, la, heights[i])
            except Exception:  # noqa: BLE001 - that point stays NaN
                pass
    return np.asarray(orow, float), np.asarray(ocol, float)


def _interp_coeffs(node_coef, spacing, nrows_node, ncols_node, rows, cols):
    """Bilinear interpolation of node coefficients (nR, nC, m, 2) at the separable set of
    reference coordinates rows (H,) x cols (W,); nodes at multiples of ``spacing`` with
    the last node clamped to the image border (node_rows given by nrows_node). Rows in
    parallel (:func:`saropt.parallel.run_chunks`)."""
    out = np.empty((rows.shape[0], cols.shape[0], node_coef.shape[2], 2), np.float32)
    run_chunks(_interp_rows, rows.shape[0], node_coef, float(spacing), nrows_node, ncols_node,
               rows, cols, out)
    return out


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _interp_rows(node_coef, spacing, nrows_node, ncols_node, rows, cols, out, i_first, i_end):
    w = cols.shape[0]
    m = node_coef.shape[2]
    for i in range(i_first, i_end):
        fr = rows[i] / spacing
        i0 = min(max(int(np.floor(fr)), 0), nrows_node.shape[0] - 2)
        ur = (rows[i] - nrows_node[i0]) / (nrows_node[i0 + 1] - nrows_node[i0])
        for j in range(w):
            fc = cols[j] / spacing
            j0 = min(max(int(np.floor(fc)), 0), ncols_node.shape[0] - 2)
            uc = (cols[j] - ncols_node[j0]) / (ncols_node[j0 + 1] - ncols_node[j0])
            for a in range(m):
                for b in range(2):
                    v = ((1 - ur) * (1 - uc) * node_coef[i0, j0, a, b]
                         + (1 - ur) * uc * node_coef[i0, j0 + 1, a, b]
                         + ur * (1 - uc) * node_coef[i0 + 1, j0, a, b]
                         + ur * uc * node_coef[i0 + 1, j0 + 1, a, b])
                    out[i, j, a, b] = v


def _nodes(n: int, spacing: int) -> np.ndarray:
    nodes = np.arange(0, n, spacing, dtype=float)
    if nodes[-1] != n - 1:
        nodes = np.append(nodes, n - 1.0)
    if nodes.size < 2:
        nodes = np.array([0.0, max(n - 1.0, 1.0)])
    return nodes


@dataclass
class ProjectionGrid:
    """Polynomial-in-height positions on a node grid (see module docstring).

    node_rows, node_cols : node coordinates in the reference image [px].
    coef : (nR, nC, degree + 1, 2) float64 polynomial coefficients (ascending powers of
        t) of (row, col) in the other image; NaN where the projection failed.
    h_mid, h_half : t = (h - h_mid) / h_half.
    spacing : node spacing [px]; max_error_px, p99_error_px : measured at cell centres.
    """

    node_rows: np.ndarray
    node_cols: np.ndarray
    coef: np.ndarray
    h_mid: float
    h_half: float
    spacing: int
    max_error_px: float = np.nan
    p99_error_px: float = np.nan

    def pixel_coefficients(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(H, W, degree + 1, 2) float32 coefficients at reference rows (H,) x cols (W,)."""
        return _interp_coeffs(self.coef, float(self.spacing), self.node_rows, self.node_cols,
                              np.asarray(rows, np.float64), np.asarray(cols, np.float64))

    def positions(self, rows, cols, heights):
        """Interpolated (row, col) in the other image at reference points (any shape,
        broadcast) and heights [m]."""
        rows, cols, heights = np.broadcast_arrays(np.asarray(rows, float),
                                                  np.asarray(cols, float),
                                                  np.asarray(heights, float))
        flat_r, flat_c = rows.ravel(), cols.ravel()
        out_r = np.empty(flat_r.size)
        out_c = np.empty(flat_r.size)
        t = (heights.ravel() - self.h_mid) / self.h_half
        for i in range(flat_r.size):
            co = self.pixel_coefficients(flat_r[i:i + 1], flat_c[i:i + 1])[0, 0].astype(float)
            out_r[i] = np.polynomial.polynomial.polyval(t[i], co[:, 0])
            out_c[i] = np.polynomial.polynomial.polyval(t[i], co[:, 1])
        return out_r.reshape(rows.shape), out_c.reshape(rows.shape)


def _fit(ref, other, shape, h_lo, h_hi, spacing, degree) -> ProjectionGrid:
    nr = _nodes(shape[0], spacing)
    nc = _nodes(shape[1], spacing)
    h_mid, h_half = 0.5 * (h_lo + h_hi), max(0.5 * (h_hi - h_lo), 0.5)
    t = np.cos(np.pi * (np.arange(degree + 1) + 0.5) / (degree + 1))   # Chebyshev nodes
    heights = h_mid + h_half * t
    rr, cc, hh = np.meshgrid(nr, nc, heights, indexing="ij")
    orow, ocol = exact_positions(ref, other, rr, cc, hh)
    vander = np.polynomial.polynomial.polyvander(t, degree)            # (m, m)
    inv = np.linalg.inv(vander)
    coef = np.stack([orow @ inv.T, ocol @ inv.T], axis=-1)             # (nR, nC, m, 2)
    return ProjectionGrid(nr, nc, coef, h_mid, h_half, spacing)


def measure_error(grid: ProjectionGrid, ref, other, h_lo, h_hi, rng) -> np.ndarray:
    """Interpolation error [px] at every cell centre, at random heights in [h_lo, h_hi]."""
    rc = 0.5 * (grid.node_rows[:-1] + grid.node_rows[1:])
    cc = 0.5 * (grid.node_cols[:-1] + grid.node_cols[1:])
    co = grid.pixel_coefficients(rc, cc).astype(np.float64)             # (a, b, m, 2)
    errs = []
    for _ in range(TEST_HEIGHTS):
        h = rng.uniform(h_lo, h_hi, (rc.size, cc.size))
        t = (h - grid.h_mid) / grid.h_half
        powers = t[..., None] ** np.arange(co.shape[2])
        ir = (co[..., 0] * powers).sum(-1)
        ic = (co[..., 1] * powers).sum(-1)
        er, ec = exact_positions(ref, other, rc[:, None], cc[None, :], h)
        errs.append(np.hypot(ir - er, ic - ec).ravel())
    return np.concatenate(errs)


def fit_projection_grid(ref: SensorModel, other: SensorModel, shape, h_lo: float,
                        h_hi: float, *, tolerance_px: float = GRID_TOLERANCE_PX,
                        start_spacing: int = GRID_START_SPACING_PX,
                        degree: int = HEIGHT_DEGREE, seed: int = 0) -> ProjectionGrid:
    """Fit the coarse projection grid over reference ``shape`` (rows, cols) and heights
    [h_lo, h_hi] [m], halving the node spacing until the measured error is below
    ``tolerance_px`` (a spacing of 1 px is exact at the nodes)."""
    if not (np.isfinite(h_lo) and np.isfinite(h_hi) and h_hi >= h_lo):
        raise InputError(f"height interval [{h_lo}, {h_hi}] must be finite and ordered",
                         field="height")
    rng = np.random.default_rng(seed)
    spacing = int(max(1, min(start_spacing, max(shape) - 1)))
    while True:
        grid = _fit(ref, other, shape, h_lo, h_hi, spacing, degree)
        if spacing == 1:
            grid.max_error_px = grid.p99_error_px = 0.0
            return grid
        err = measure_error(grid, ref, other, h_lo, h_hi, rng)
        err = err[np.isfinite(err)]
        grid.max_error_px = float(err.max()) if err.size else np.nan
        grid.p99_error_px = float(np.percentile(err, 99)) if err.size else np.nan
        log.info("projection grid %d px: max error %.4f px, p99 %.4f px", spacing,
                 grid.max_error_px, grid.p99_error_px)
        if err.size and grid.max_error_px < tolerance_px:
            return grid
        spacing = max(1, spacing // 2)


def base_height_map(ref: SensorModel, shape, height_at, first_guess: float, *,
                    spacing: int = 16, iterations: int = 6) -> np.ndarray:
    """Per-pixel search-centre heights from a DEM (e.g. SRTM) in reference geometry.

    height_at : function (lon, lat) -> h [m, ellipsoidal], NaN where void.
    A pixel's ground point depends on its height, so h = DEM(localize(r, c, h)) is
    iterated from ``first_guess`` at grid nodes, then interpolated bilinearly; voids take
    the mean of the valid nodes. Returns (H, W) float64.
    """
    nr = _nodes(shape[0], spacing)
    nc = _nodes(shape[1], spacing)
    rr, cc = np.meshgrid(nr, nc, indexing="ij")
    h = np.full(rr.shape, float(first_guess))
    for _ in range(iterations):
        lon, lat = ref.localize(rr, cc, h, **_kw(ref.localize))
        new = np.asarray(height_at(lon, lat), float)
        h = np.where(np.isfinite(new), new, h)
    if not np.isfinite(h).any():
        h[...] = first_guess
    h = np.where(np.isfinite(h), h, np.nanmean(h))
    coef = h[:, :, None, None].repeat(2, axis=3)
    full = _interp_coeffs(coef, float(spacing), nr, nc, np.arange(shape[0], dtype=float),
                          np.arange(shape[1], dtype=float))
    return full[:, :, 0, 0].astype(np.float64)
