"""Tie-point heights and automatic SAR-optical tie points (beyond the paper, 2.3 / 3.4).

The paper measured its tie points by hand. This module finds them:

1. candidates: corners of the SAR image (Shi-Tomasi on the smoothed log amplitude), the
   bright, stable structures (double-bounce lines, building corners) a person would pick;
2. heights: where the SAR "ray" of the candidate (its pixel localized over a height range)
   meets a reference surface (LiDAR points or SRTM), :func:`ray_surface_heights`; several
   roots (layover) are all tried; without a surface, a grid over the height range;
3. search: for each height hypothesis the optical image is resampled around the candidate
   into the SAR geometry through the models (SAR localization at that height, optical
   projection), and the SAR template is searched there within +-``search_px`` (the
   uncertainty of the optical RPC);
4. similarity: a gradient-orientation descriptor (absolute projections of the gradient on
   ``N_ORIENT`` directions, spatially smoothed, normalised per pixel; insensitive to the
   contrast reversals between SAR and optical, like CFOG / HOPC) with normalised
   correlation, or Mutual Information of the intensities;
5. consistency: the best score must beat the second-best peak by a ratio, and matching the
   optical patch back into the SAR must land on the candidate within ``consistency_px``.

The tie points then go through the same robust adjustment as manual ones
(:func:`saropt.adjustment.estimate_bias` with ``robust_start``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from saropt.epipolar import _kwargs

log = logging.getLogger(__name__)

#: orientation channels of the descriptor [-] (20 deg apart over 0-180 deg)
N_ORIENT = 9
#: Gaussian smoothing of the descriptor channels [px]
DESCRIPTOR_SIGMA_PX = 2.0
#: smoothing of the SAR log amplitude before corner detection [px] (speckle)
CORNER_SIGMA_PX = 1.5
#: nodes per side of the coarse grid where the SAR -> optical patch mapping is exact [-]
PATCH_MAP_NODES = 5
#: bins of the Mutual Information histogram [-]
MI_BINS = 16
#: default height step of the ray-surface search [m]
RAY_STEP_M = 0.25
#: sub-pixel refinement: resample-and-remeasure iterations, and their stop [px]
REFINE_ITER = 4
REFINE_TOL_PX = 0.01
#: |dz/dh| of the surface along the ray above which a root is an edge crossing [-]
EDGE_SLOPE = 0.5
#: an edge-crossing root this close to a smooth-surface root is dropped [m]
EDGE_MERGE_M = 2.0
#: a grid height within this of the surface counts as a touching root [m]
TOUCH_TOL_M = 0.5
#: neighbours of a LiDAR surface query [-], and the farthest one used [m]
SURFACE_K = 4
SURFACE_RADIUS_M = 1.5


# ------------------------------------------------------------------------- heights
class PointSurface:
    """Surface height of a point cloud (LiDAR): median z of the k nearest points.

    Parameters
    ----------
    xyz : (N, 3) coordinates [m] in ``crs`` (a projected CRS in metres, e.g. UTM), z above
        the WGS84 ellipsoid. It may be only the part of a cloud near the places that will be
        queried (:func:`saropt.io.las_subset.read_points_near`): a query only sees points
        within ``radius_m``.
    crs : anything pyproj.CRS accepts.
    k : neighbours per query; radius_m: farther neighbours are ignored (NaN if none).
    z_range : (z_min, z_max) [m] of the whole cloud, when ``xyz`` is a part of it; default
        the range of ``xyz``.
    """

    def __init__(self, xyz, crs, *, k: int = SURFACE_K, radius_m: float = SURFACE_RADIUS_M,
                 z_range=None):
        from pyproj import Transformer
        from scipy.spatial import cKDTree

        xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        self._tree = cKDTree(xyz[:, :2])
        self._z = xyz[:, 2]
        self._to = Transformer.from_crs(4326, crs, always_xy=True)
        self.k, self.radius_m = int(k), float(radius_m)
        if z_range is None:
            z_range = (np.min(self._z), np.max(self._z))
        self.z_range = (float(z_range[0]), float(z_range[1]))

    def __call__(self, lon, lat):
        lon, lat = np.broadcast_arrays(np.asarray(lon, float), np.asarray(lat, float))
        out = np.full(lon.size, np.nan)
        if self._z.size == 0:
            return out.reshape(lon.shape)
        x, y = self._to.transform(lon.ravel(), lat.ravel())
        d, i = self._tree.query(np.column_stack([x, y]), k=self.k,
                                distance_upper_bound=self.radius_m)
        d, i = d.reshape(-1, self.k), i.reshape(-1, self.k)
        z = np.where(np.isfinite(d), self._z[np.minimum(i, self._z.size - 1)], np.nan)
        some = np.any(np.isfinite(z), axis=1)
        if some.any():
            out[some] = np.nanmedian(z[some], axis=1)
        return out.reshape(lon.shape)


def ray_footprint(sar_model, rows, cols, h_range, *, step_m=RAY_STEP_M):
    """Ground points of SAR pixels' rays over a height range: where a surface is queried.

    The same heights as :func:`ray_surface_heights` with the same ``h_range`` and
    ``step_m`` searches, so a surface built only from the points near these ground points
    (within its query radius plus half the spacing of consecutive ones) answers every query
    of that search as the whole cloud does.

    Parameters
    ----------
    sar_model : SensorModel of the SAR image.
    rows, cols : (n,) SAR pixels [px].
    h_range : (h_min, h_max) [m]; step_m : height step [m].

    Returns
    -------
    lon, lat : (n, m) [deg], one row per pixel, ordered by height (m heights).
    """
    rows, cols = np.ravel(rows).astype(float), np.ravel(cols).astype(float)
    grid = np.arange(h_range[0], h_range[1] + 0.5 * step_m, step_m)
    rr, cc, hh = np.broadcast_arrays(rows[:, None], cols[:, None], grid[None, :])
    lon, lat = sar_model.localize(rr, cc, hh, **_kwargs(sar_model.localize, True))
    return np.asarray(lon, float).reshape(rr.shape), np.asarray(lat, float).reshape(rr.shape)


def ray_surface_heights(sar_model, rows, cols, surface, h_range, *, step_m=RAY_STEP_M,
                        hint=None):
    """Height where each SAR pixel's ray meets a surface: roots of h - z(localize(h)).

    Parameters
    ----------
    sar_model : SensorModel of the SAR image.
    rows, cols : (n,) SAR pixels [px].
    surface : callable (lon, lat) -> height [m above the ellipsoid] (NaN where unknown),
        e.g. :class:`PointSurface` or a bilinear DEM sampler.
    h_range : (h_min, h_max) [m] searched, in ``step_m`` steps.
    hint : (n,) heights [m] (e.g. from triangulation); the root nearest to it is chosen.
        Without it, the highest root (the surface first met from above).

    Returns
    -------
    heights : (n,) [m], NaN where the ray meets no surface.
    roots : list of n arrays of the roots found (layover gives several); a root where the
        ray crosses a step edge of the surface (|dz/dh| > :data:`EDGE_SLOPE`, or only
        touches it) is dropped when a root on smooth surface lies within
        :data:`EDGE_MERGE_M`.
    """
    rows, cols = np.ravel(rows).astype(float), np.ravel(cols).astype(float)
    grid = np.arange(h_range[0], h_range[1] + 0.5 * step_m, step_m)
    rr, cc, hh = np.broadcast_arrays(rows[:, None], cols[:, None], grid[None, :])
    lon, lat = sar_model.localize(rr, cc, hh, **_kwargs(sar_model.localize, True))
    f = hh - surface(lon, lat)
    roots = []
    for i in range(rows.size):
        fi = f[i]
        ok = np.isfinite(fi[:-1]) & np.isfinite(fi[1:])
        k = np.flatnonzero(ok & (np.sign(fi[:-1]) != np.sign(fi[1:])))
        t = fi[k] / (fi[k] - fi[k + 1])
        r: list[float] = []
        smooth: list[bool] = []
        # the surface's own change along the ray at the crossing, dz/dh = 1 - df/dh: small
        # on a roof or the ground, large where the ray crosses a step edge
        dz_dh = 1.0 - (fi[k + 1] - fi[k]) / step_m
        for x, sl in zip(grid[k] + t * step_m, dz_dh):  # a node root shows up twice
            if not any(abs(x - y) < 0.5 * step_m for y in r):
                r.append(float(x))
                smooth.append(bool(abs(sl) <= EDGE_SLOPE))
        # touching roots (a ray grazing a step edge): local minima of |f| near zero
        a = np.abs(fi)
        m = np.flatnonzero((a[1:-1] <= a[:-2]) & (a[1:-1] <= a[2:]) & (a[1:-1] < TOUCH_TOL_M))
        for j in m:
            if not any(abs(grid[j + 1] - x) < 2 * step_m for x in r):
                r.append(float(grid[j + 1]))
                smooth.append(False)
        r_arr, sm = np.asarray(r, dtype=float), np.asarray(smooth, dtype=bool)
        # an edge crossing next to a root on the smooth surface beside it is the same
        # surface seen through the blurred edge: keep only the smooth one
        near = np.array([np.any(sm & (np.abs(r_arr - x) < EDGE_MERGE_M)) for x in r_arr],
                        dtype=bool)
        roots.append(np.sort(r_arr[sm | ~near]))
    heights = np.full(rows.size, np.nan)
    for i, r in enumerate(roots):
        if r.size:
            if hint is not None and np.isfinite(hint[i]):
                heights[i] = r[np.argmin(np.abs(r - hint[i]))]
            else:
                heights[i] = r[-1]
    return heights, roots


def point_heights(sar_model, opt_model, sar_row, sar_col, opt_row, opt_col, *,
                  mean_height_m: float, surface=None, h_range=None, given=None,
                  max_hint_diff_m: float | None = None):
    """Height of each SAR-optical point pair [m above the ellipsoid].

    Order of precedence: ``given`` (e.g. a ``height_m`` column; NaN = not given); else,
    with a ``surface``, the ray-surface root (:func:`ray_surface_heights`) nearest to the
    height triangulated from the two image points (so the right one of several layover
    roots is taken); else, and where the ray meets no surface, ``mean_height_m``. With
    ``max_hint_diff_m``, a surface root farther than that from the triangulated height is
    not trusted: the point gets NaN and source 'unresolved' (near walls the ray can meet
    only the wrong side of an edge).

    Returns
    -------
    heights : (n,) [m]; source : (n,) str array, 'given', 'surface', 'mean' or 'unresolved'.
    """
    from saropt.triangulate import triangulate

    n = np.size(sar_row)
    h = np.full(n, float(mean_height_m))
    src = np.full(n, "mean", dtype=object)
    if surface is not None and n:
        _, _, h_tri, _ = triangulate([sar_model, opt_model], [sar_row, opt_row],
                                     [sar_col, opt_col], h0=mean_height_m)
        hs, _ = ray_surface_heights(sar_model, sar_row, sar_col, surface, h_range,
                                    hint=np.asarray(h_tri))
        ok = np.isfinite(hs)
        h[ok], src[ok] = hs[ok], "surface"
        if max_hint_diff_m is not None:
            far = ok & ~(np.abs(hs - np.asarray(h_tri)) <= max_hint_diff_m)
            h[far], src[far] = np.nan, "unresolved"
    if given is not None:
        g = np.asarray(given, dtype=float)
        ok = np.isfinite(g)
        h[ok], src[ok] = g[ok], "given"
    log.info("point heights: %s", {k: int(np.sum(src == k)) for k in ("given", "surface",
                                                                      "mean", "unresolved")})
    return h, src.astype(str)


# ------------------------------------------------------------------------- descriptors
def sar_corners(image, n: int, *, min_distance_px: float = 15.0, border_px: int = 0,
                quality: float = 0.01):
    """(rows, cols) of up to ``n`` Shi-Tomasi corners of a SAR amplitude image.

    Corners are found on the smoothed log amplitude (speckle is multiplicative), at least
    ``min_distance_px`` apart and ``border_px`` from the image edge.
    """
    img = np.log1p(np.maximum(np.nan_to_num(np.asarray(image, np.float64)), 0.0))
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), CORNER_SIGMA_PX)
    mask = np.zeros(img.shape, np.uint8)
    b = int(border_px)
    mask[b:img.shape[0] - b, b:img.shape[1] - b] = 1
    pts = cv2.goodFeaturesToTrack(img, maxCorners=int(n), qualityLevel=quality,
                                  minDistance=float(min_distance_px), mask=mask)
    if pts is None:
        return np.zeros(0), np.zeros(0)
    pts = pts.reshape(-1, 2)
    return pts[:, 1].astype(float), pts[:, 0].astype(float)


def orientation_descriptor(image, *, log_amplitude: bool = False,
                           sigma_px: float = DESCRIPTOR_SIGMA_PX) -> np.ndarray:
    """Dense gradient-orientation descriptor, (rows, cols, N_ORIENT) float32.

    Channel j holds |gx cos(t_j) + gy sin(t_j)| (t_j = j * 180 / N_ORIENT deg), so a contrast
    reversal (bright roof in SAR, dark in optical) gives the same descriptor; channels are
    Gaussian-smoothed and normalised to unit length per pixel.
    """
    img = np.nan_to_num(np.asarray(image, np.float64))
    if log_amplitude:
        img = np.log1p(np.maximum(img, 0.0))
    img = img.astype(np.float32)
    gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3)
    th = np.arange(N_ORIENT) * np.pi / N_ORIENT
    d = np.abs(gx[..., None] * np.cos(th) + gy[..., None] * np.sin(th)).astype(np.float32)
    for j in range(N_ORIENT):
        d[..., j] = cv2.GaussianBlur(d[..., j], (0, 0), sigma_px)
    norm = np.sqrt(np.sum(d**2, axis=-1, keepdims=True))
    return d / np.maximum(norm, 1e-12)


def mutual_information(a, b, bins: int = MI_BINS) -> float:
    """Mutual information [bits] of two equally shaped arrays, equal-count quantisation."""
    def quant(x):
        x = np.ravel(x)
        edges = np.quantile(x, np.linspace(0, 1, bins + 1)[1:-1])
        return np.searchsorted(edges, x)
    qa, qb = quant(a), quant(b)
    joint = np.bincount(qa * bins + qb, minlength=bins * bins).reshape(bins, bins)
    p = joint / joint.sum()
    pa, pb = p.sum(1, keepdims=True), p.sum(0, keepdims=True)
    nz = p > 0
    return float(np.sum(p[nz] * np.log2(p[nz] / (pa @ pb)[nz])))


# ------------------------------------------------------------------------- matching
@dataclass(frozen=True)
class AutoTiePoints:
    """Automatic tie points (all arrays (n,)).

    sar_row, sar_col : the SAR candidates [px]; opt_row, opt_col : their optical match
    [px] (in the optical model's frame, bias included); height_m : the height hypothesis
    the match was found at [m]; score : the similarity at the peak; n_candidates : how
    many SAR corners were tried.
    """

    sar_row: np.ndarray
    sar_col: np.ndarray
    opt_row: np.ndarray
    opt_col: np.ndarray
    height_m: np.ndarray
    score: np.ndarray
    n_candidates: int

    def __len__(self) -> int:
        return int(self.sar_row.size)


def _peak(score, border_ok: bool = False):
    """(di, dj) sub-pixel peak offset from the map centre, best, second-best (3x3 masked)."""
    s = score.shape[0] // 2
    i, j = np.unravel_index(np.nanargmax(score), score.shape)
    best = float(score[i, j])
    if not border_ok and (i in (0, score.shape[0] - 1) or j in (0, score.shape[1] - 1)):
        return None
    masked = score.copy()
    masked[max(i - 2, 0):i + 3, max(j - 2, 0):j + 3] = -np.inf
    second = float(np.nanmax(masked)) if np.isfinite(masked).any() else -np.inf

    def sub(a, b, c):
        den = a - 2 * b + c
        return 0.0 if den >= 0 else 0.5 * (a - c) / den

    di = sub(score[i - 1, j], best, score[i + 1, j]) if 0 < i < score.shape[0] - 1 else 0.0
    dj = sub(score[i, j - 1], best, score[i, j + 1]) if 0 < j < score.shape[1] - 1 else 0.0
    return i - s + di, j - s + dj, best, second


def ncc_map(image, templ):
    """Normalised cross-correlation of a multi-channel template at every offset.

    image : (H, W, C); templ : (h, w, C). Returns (H - h + 1, W - w + 1): the correlation
    of the mean-free stacked vectors (means per channel), in [-1, 1].
    """
    image = np.ascontiguousarray(image, np.float32)
    t = np.asarray(templ, np.float64)
    t = t - t.mean(axis=(0, 1))
    num = cv2.matchTemplate(image, t.astype(np.float32), cv2.TM_CCORR).astype(np.float64)
    th, tw = t.shape[:2]

    def window_sum(a):  # sums over every th x tw window, by an integral image
        c = np.zeros((a.shape[0] + 1, a.shape[1] + 1) + a.shape[2:])
        c[1:, 1:] = a.cumsum(0).cumsum(1)
        return c[th:, tw:] - c[:-th, tw:] - c[th:, :-tw] + c[:-th, :-tw]

    img = image.astype(np.float64)
    s1 = window_sum(img)
    s2 = window_sum(img**2)
    n = th * tw
    var = np.maximum((s2 - s1**2 / n).sum(axis=-1), 0.0)
    return num / np.maximum(np.sqrt(var) * np.sqrt(np.sum(t**2)), 1e-12)


def _quantize(x, bins: int = MI_BINS):
    """Equal-count quantisation of an array into ``bins`` levels (NaN-free input)."""
    edges = np.quantile(x, np.linspace(0, 1, bins + 1)[1:-1])
    return np.searchsorted(edges, x)


def mi_map(image, templ, bins: int = MI_BINS):
    """Mutual information [bits] of a 2-D template at every offset in a 2-D image.

    Both are quantised once (equal-count levels over the whole template / image); the
    joint histograms of all offsets come from one ``bincount``.
    """
    th, tw = templ.shape
    qt = _quantize(np.ravel(templ), bins).reshape(th, tw)
    qi = _quantize(np.ravel(image), bins).reshape(image.shape)
    win = np.lib.stride_tricks.sliding_window_view(qi, (th, tw))
    oh, ow = win.shape[:2]
    idx = (np.arange(oh * ow).reshape(oh, ow, 1, 1) * bins * bins + qt * bins + win)
    joint = np.bincount(idx.ravel(), minlength=oh * ow * bins * bins)
    p = joint.reshape(oh, ow, bins, bins) / float(th * tw)
    pa = p.sum(axis=3, keepdims=True)
    pb = p.sum(axis=2, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(p > 0, p * np.log2(p / (pa * pb)), 0.0)
    return terms.sum(axis=(2, 3))


def _score_map(sar_patch, opt_patch, similarity: str, w: int, s: int):
    """Similarity of the SAR template (centre of sar_patch) at every offset in opt_patch."""
    t = sar_patch[s:s + 2 * w + 1, s:s + 2 * w + 1]
    if similarity == "orientation":
        return ncc_map(opt_patch, t)
    return mi_map(opt_patch, t)


def match_tie_points(sar_image, opt_image, sar_model, opt_model, rows, cols, hypotheses, *,
                     similarity: str = "mi", template_px: int = 20,
                     search_px: int = 12, min_score: float = 0.3, min_gap: float = 0.02,
                     consistency_px: float = 1.0) -> AutoTiePoints:
    """Match SAR points into the optical image through the models (steps 3-5 above).

    Parameters
    ----------
    sar_image, opt_image : 2-D arrays (SAR amplitude, optical intensity).
    sar_model, opt_model : their SensorModels (the optical one as delivered, biased).
    rows, cols : (n,) integer SAR candidate positions [px].
    hypotheses : list of n arrays of heights [m] to try per candidate.
    similarity : 'mi' (Mutual Information of the intensities, the default: on the test
        pair of tests/test_36_tiepoints.py it recovers the bias within 0.05 px) or
        'orientation' (gradient-orientation descriptor with NCC; more matches on weak
        texture but measured 0.2 px less accurate there).
    template_px : half size of the SAR template [px]; search_px : half size of the search
        in the SAR geometry [px]; min_score, min_gap : acceptance of the peak (score and
        its lead over the second peak); consistency_px : tolerance of the reverse match.
    """
    if similarity not in ("orientation", "mi"):
        raise ValueError(f"similarity {similarity!r}; expected 'orientation' or 'mi'")
    w, s = int(template_px), int(search_px)
    half = w + s
    sar_d = (orientation_descriptor(sar_image, log_amplitude=True)
             if similarity == "orientation" else
             np.log1p(np.maximum(np.nan_to_num(np.asarray(sar_image, float)), 0)))
    opt_img = np.asarray(opt_image, np.float32)
    g = np.arange(-half - w, half + w + 1, dtype=float)  # patch with descriptor margin
    gr, gc = np.meshgrid(g, g, indexing="ij")
    cg = np.linspace(g[0], g[-1], PATCH_MAP_NODES)
    cr, cc = np.meshgrid(cg, cg, indexing="ij")

    def basis(r, c):
        r, c = np.ravel(r) / half, np.ravel(c) / half
        return np.column_stack([np.ones_like(r), r, c, r * r, r * c, c * c])

    coarse_basis = basis(cr, cc)

    # the exact SAR -> optical mapping on a coarse grid around every candidate at every
    # height hypothesis, in one batch; a quadratic polynomial in between (the models are
    # smooth over a patch) and evaluated at any sub-pixel shift of the patch
    rows_i, cols_i = np.asarray(rows, int), np.asarray(cols, int)
    hyps = [np.atleast_1d(np.asarray(hh, float)) for hh in hypotheses]
    cand = np.repeat(np.arange(rows_i.size), [hh.size for hh in hyps])
    hflat = np.concatenate(hyps) if hyps else np.zeros(0)
    lon, lat = sar_model.localize(rows_i[cand, None] + cr.ravel(), cols_i[cand, None] +
                                  cc.ravel(), hflat[:, None], **_kwargs(sar_model.localize, True))
    er, ec = opt_model.project(lon, lat, hflat[:, None], **_kwargs(opt_model.project, True))
    pinv = np.linalg.pinv(coarse_basis)
    coefs = np.einsum("kn,mnj->mkj", pinv, np.stack([er, ec], -1))  # (M, 6, 2)
    first = np.concatenate([[0], np.cumsum([hh.size for hh in hyps])])

    def optical_patch(coef, dr=0.0, dc=0.0):
        """Optical image resampled onto the SAR grid of a candidate shifted by (dr, dc)."""
        qr, qc = (basis(gr + dr, gc + dc) @ coef).T.reshape(2, *gr.shape)
        pat = cv2.remap(opt_img, qc.astype(np.float32), qr.astype(np.float32),
                        cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                        borderValue=float("nan"))
        if not np.all(np.isfinite(pat)):
            return None
        return (orientation_descriptor(pat)[w:-w, w:-w] if similarity == "orientation"
                else pat[w:-w, w:-w])

    out = []
    for ci, (r0, c0) in enumerate(zip(rows_i, cols_i)):
        if r0 - half < 0 or c0 - half < 0 or r0 + half >= sar_d.shape[0] \
                or c0 + half >= sar_d.shape[1]:
            continue
        sar_patch = sar_d[r0 - half:r0 + half + 1, c0 - half:c0 + half + 1]
        best = None
        for m in range(first[ci], first[ci + 1]):
            opt_patch = optical_patch(coefs[m])
            if opt_patch is None:
                continue
            pk = _peak(_score_map(sar_patch, opt_patch, similarity, w, s))
            if pk is None:
                continue
            di, dj, sc, second = pk
            if sc >= min_score and sc - second >= min_gap and (best is None or sc > best[2]):
                best = (di, dj, sc, m)
        if best is None:
            continue
        di, dj, sc, m = best
        # sub-pixel refinement without pixel locking: resample the optical patch at the
        # current match and re-measure the (now small) offset, a few times
        ok = True
        for _ in range(REFINE_ITER):
            opt_patch = optical_patch(coefs[m], di, dj)
            pk = None if opt_patch is None else _peak(_score_map(sar_patch, opt_patch,
                                                                 similarity, w, s))
            if pk is None or max(abs(pk[0]), abs(pk[1])) > 1.0:
                ok = False
                break
            di, dj, sc = di + pk[0], dj + pk[1], pk[2]
            if np.hypot(pk[0], pk[1]) < REFINE_TOL_PX:
                break
        if not ok or max(abs(di), abs(dj)) > s:
            continue
        # consistency: the optical template at the match, searched in the SAR around the
        # candidate, must come back to the candidate
        t_opt = opt_patch[s:s + 2 * w + 1, s:s + 2 * w + 1]
        rev = (ncc_map(sar_patch, t_opt) if similarity == "orientation"
               else mi_map(sar_patch, t_opt))
        # (the patch is resampled at the match, so its centre shows the candidate: the
        # reverse peak must sit at offset 0)
        pk = _peak(rev, border_ok=True)
        if pk is None or np.hypot(pk[0], pk[1]) > consistency_px:
            continue
        out.append((r0, c0, r0 + di, c0 + dj, hflat[m], sc))
    a = np.array(out, dtype=float).reshape(-1, 6)
    # the optical point: the matched SAR-grid position through the exact models
    lon, lat = sar_model.localize(a[:, 2], a[:, 3], a[:, 4], **_kwargs(sar_model.localize, True))
    a[:, 2], a[:, 3] = opt_model.project(lon, lat, a[:, 4], **_kwargs(opt_model.project, True))
    log.info("automatic tie points: %d of %d candidates matched", a.shape[0], len(rows))
    return AutoTiePoints(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], a[:, 5], len(rows))


def smooth_log_amplitude(image, sigma_px: float) -> np.ndarray:
    """Gaussian smoothing of the SAR log amplitude [sigma in px] (multi-looking for the
    template similarity: single-look speckle dominates a 41 x 41 px MI histogram)."""
    a = np.asarray(image, np.float32)
    if sigma_px <= 0:
        return a
    pos = a > 0
    floor = float(a[pos].min()) if pos.any() else 1.0
    la = np.log(np.where(pos, a, floor))
    return np.exp(cv2.GaussianBlur(la, (0, 0), float(sigma_px))).astype(np.float32)


def tie_point_candidates(sar_image, n_candidates: int, *, sar_smoothing_px: float = 0.0,
                         template_px: int = 20, search_px: int = 12):
    """SAR pixels that :func:`find_tie_points` tries: (rows, cols), integer-valued [px].

    Shi-Tomasi corners of the (optionally smoothed) SAR image, far enough from its edge for
    a template of ``template_px`` plus a search of ``search_px``, rounded to whole pixels.
    Known before any surface: the LiDAR near their rays can be read alone.
    """
    return _candidates(smooth_log_amplitude(sar_image, sar_smoothing_px), n_candidates,
                       template_px, search_px)


def _candidates(smoothed, n_candidates, template_px, search_px):
    w = template_px + search_px
    rows, cols = sar_corners(smoothed, n_candidates, border_px=2 * w + 1)
    return np.round(rows), np.round(cols)


def find_tie_points(sar_image, opt_image, sar_model, opt_model, *, n_candidates: int,
                    h_range, surface=None, height_step_m: float = 2.0,
                    max_hypotheses: int = 4, sar_smoothing_px: float = 0.0,
                    candidates=None, **kwargs) -> AutoTiePoints:
    """Corners of the SAR image matched into the optical image (the whole pipeline).

    Parameters
    ----------
    n_candidates : SAR corners to try.
    h_range : (h_min, h_max) [m] of the scene.
    surface : callable (lon, lat) -> h [m] (LiDAR or SRTM); its ray intersections are the
        height hypotheses (at most ``max_hypotheses``, the highest first). Without it the
        hypotheses are a grid over ``h_range`` in ``height_step_m`` steps.
    sar_smoothing_px : Gaussian sigma on the SAR log amplitude before the similarity
        (:func:`smooth_log_amplitude`), for the corners and the similarity alike [px].
    candidates : (rows, cols) from :func:`tie_point_candidates` with the same image,
        ``n_candidates``, ``sar_smoothing_px``, ``template_px`` and ``search_px``, when the
        caller already has them (default: found here, the same way).
    kwargs : passed to :func:`match_tie_points`.
    """
    sar_image = smooth_log_amplitude(sar_image, sar_smoothing_px)
    if candidates is None:
        rows, cols = _candidates(sar_image, n_candidates, kwargs.get("template_px", 20),
                                 kwargs.get("search_px", 12))
    else:
        rows, cols = (np.asarray(a, float) for a in candidates)
    if surface is not None:
        _, roots = ray_surface_heights(sar_model, rows, cols, surface, h_range)
        hyps = [r[::-1][:max_hypotheses] for r in roots]
    else:
        grid = np.arange(h_range[0], h_range[1] + 0.5 * height_step_m, height_step_m)
        hyps = [grid] * rows.size
    return match_tie_points(sar_image, opt_image, sar_model, opt_model, rows, cols, hyps,
                            **kwargs)
