"""RPC stereo of a real optical pair against a peer's DSM (target ``validation``).

The s2p test pair (two Pleiades crops with RPCs, s2p's ROI in the first image, s2p's 0.5 m
UTM DSM) goes through:

1. :func:`roi_window`: s2p's ROI ``x, y, w, h`` as a window of the reference image; read it
   with ``saropt.io.raster.read_raster(window=)``, whose RPC is shifted exactly to the crop.
2. :func:`dsm_of_pair`: SIFT matches (:mod:`saropt.stereo.sparse`), the relative pointing
   shift of the secondary image across the epipolar curves, the height search range from
   the matches, dense matching along epipolar curves in the reference geometry
   (:func:`saropt.matching.epipolar_volume.match_epipolar`, or the rectified cross-check
   :func:`saropt.stereo.rectified.match_locally_rectified`), and the height map onto the
   peer's grid (:func:`saropt.stereo.grid.height_map_to_dsm`).
3. :func:`compare_with_target`: median |dz|, NMAD, valid-cell counts
   (:func:`saropt.reconstruction.points.compare_dsms`) and the issue's target: median |dz| below
   0.5 m over at least as many cells as the peer's DSM has valid.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from saropt.errors import InputError
from saropt.reconstruction.points import compare_dsms
from saropt.sensors.base import SensorModel
from saropt.sensors.bias import BiasCorrectedModel, ImageBias
from saropt.stereo import sparse
from saropt.stereo.grid import height_map_to_dsm

log = logging.getLogger(__name__)

#: the issue's target: median |ours - peer| below this [m]
TARGET_MEDIAN_ABS_M = 0.5
#: largest two-ray residual of a sparse match in the first, uncorrected pass [px]; the
#: pointing error is not yet removed there
FIRST_PASS_RESIDUAL_PX = 5.0
#: dense matchers of :func:`dsm_of_pair`
METHODS = ("epipolar", "rectified")


def roi_window(roi: Mapping, shape) -> tuple[int, int, int, int]:
    """s2p's ROI ``{"x": col0, "y": row0, "w": cols, "h": rows}`` as (row0, row1, col0, col1).

    Raises InputError (naming the field) when a key is missing, not a non-negative integer
    (w, h positive), or when the window leaves the image of ``shape`` (rows, cols).
    """
    vals = {}
    for key in ("x", "y", "w", "h"):
        if key not in roi:
            raise InputError(f"ROI lacks {key!r}; expected keys x, y, w, h [px]", field=f"roi.{key}")
        v = roi[key]
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer)) or int(v) != v \
                or v < 0 or (key in "wh" and v == 0):
            raise InputError(f"ROI {key}={v!r}; expected a non-negative integer (w, h > 0)",
                             field=f"roi.{key}")
        vals[key] = int(v)
    r0, c0 = vals["y"], vals["x"]
    r1, c1 = r0 + vals["h"], c0 + vals["w"]
    if r1 > shape[0] or c1 > shape[1]:
        raise InputError(f"ROI rows {r0}:{r1}, cols {c0}:{c1} leave the {shape[0]} x {shape[1]} "
                         "image", field="roi")
    return r0, r1, c0, c1


@dataclass(frozen=True)
class PairDSM:
    """Result of :func:`dsm_of_pair`.

    dsm : (rows, cols) float64 on the requested grid [m above the ellipsoid], NaN empty.
    height : the height map in the reference geometry [m], NaN where unmatched.
    secondary : the secondary model as matched (pointing-corrected when asked).
    report : JSON-ready dict of every step (matches, pointing shift, search range,
        matching figures, timings [s]).
    """

    dsm: np.ndarray
    height: np.ndarray
    secondary: SensorModel
    report: dict


def _start_height(model: SensorModel) -> float:
    """A first height guess: the middle of the model's height range, else 0 m."""
    hr = getattr(model, "height_range", None)
    if hr is not None:
        return 0.5 * (float(hr[0]) + float(hr[1]))
    off = getattr(model, "height_off", None)
    return float(off) if off is not None else 0.0


def dsm_of_pair(ref_image, sec_image, ref: SensorModel, sec: SensorModel, *, transform, shape,
                epsg: int, params, method: str = "epipolar", correct_pointing: bool = True,
                height_margin_m: float = sparse.HEIGHT_MARGIN_M):
    """DSM of an optical pair on a given UTM grid (step 2 of the module docstring).

    Parameters
    ----------
    ref_image : (rows, cols) reference image (the ROI crop); ``ref`` its model (crop
        coordinates). sec_image, sec : the secondary image and model.
    transform, shape, epsg : the output grid (GDAL 6-tuple or affine.Affine, (rows, cols),
        UTM EPSG code).
    params : :class:`saropt.matching.hierarchy.SGMParams` of the dense matcher.
    method : "epipolar" (the paper's matching along curves) or "rectified" (cross-check).
    correct_pointing : remove the relative pointing error across the curves first.
    height_margin_m : margin around the sparse heights' percentile range [m].

    Returns
    -------
    :class:`PairDSM`
    """
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; expected one of {METHODS}", field="method")
    t0 = time.perf_counter()
    report: dict = {"method": method}
    ref_rc, sec_rc = sparse.sparse_matches(ref_image, sec_image)
    _, _, first = sparse.height_range_from_matches(ref, sec, ref_rc, sec_rc, h0=_start_height(ref),
                                                   max_residual_px=FIRST_PASS_RESIDUAL_PX)
    h0 = first["median_m"]
    if correct_pointing:
        drow, dcol, offsets = sparse.relative_pointing_shift(ref, sec, ref_rc, sec_rc, h0)
        report["pointing"] = {"shift_row_px": drow, "shift_col_px": dcol,
                              "median_cross_offset_px": float(np.median(offsets))}
        # an RPC folds the shift into its offsets exactly (and keeps its keyword arguments)
        sec = (sec.shifted(drow, dcol) if hasattr(sec, "shifted")
               else BiasCorrectedModel(sec, ImageBias.shift(drow, dcol)))
    h_min, h_max, info = sparse.height_range_from_matches(ref, sec, ref_rc, sec_rc, h0=h0,
                                                          margin_m=height_margin_m)
    report["sparse"] = info
    report["height_range_m"] = [h_min, h_max]
    t1 = time.perf_counter()
    if method == "epipolar":
        from saropt.matching.epipolar_volume import match_epipolar

        m = match_epipolar(ref_image, sec_image, ref, sec, base_height=0.5 * (h_min + h_max),
                           halfrange_m=0.5 * (h_max - h_min), params=params)
        height = np.where(m.valid, m.height, np.nan).astype(np.float64)
        report["matching"] = m.info()
    else:
        import dataclasses

        from saropt.stereo.rectified import match_locally_rectified

        kw = {f.name: getattr(params, f.name) for f in dataclasses.fields(params)}
        height, report["matching"] = match_locally_rectified(ref_image, sec_image, ref, sec,
                                                             h_min, h_max, h_ref=h0, **kw)
    t2 = time.perf_counter()
    dsm = height_map_to_dsm(ref, height, transform, shape, epsg)
    t3 = time.perf_counter()
    report["height_map_valid_share"] = float(np.isfinite(height).mean())
    report["timings_s"] = {"sparse": t1 - t0, "dense": t2 - t1, "grid": t3 - t2}
    log.info("pair DSM (%s): %.1f s sparse, %.1f s dense, %.1f s gridding", method, t1 - t0,
             t2 - t1, t3 - t2)
    return PairDSM(dsm, height, sec, report)


def point_cloud_check(ref: SensorModel, sec: SensorModel, height: np.ndarray, *, transform,
                      shape, epsg: int) -> tuple[np.ndarray, dict]:
    """The reconstruction path of the SAR-optical pipeline on the same height map.

    Every valid pixel localized at its height (:func:`saropt.reconstruction.points.points_from_height_map`),
    the points binned into the grid's cells by their mean (:func:`saropt.reconstruction.points.grid_dsm`,
    the way s2p's plyflatten grids with radius 0), and the two-ray check against ``sec``
    (:func:`saropt.reconstruction.points.two_ray_check`). Returns (binned DSM, two-ray figures).
    """
    from saropt.reconstruction.points import grid_dsm, points_from_height_map, two_ray_check
    from saropt.stereo.grid import gdal_geotransform

    cloud = points_from_height_map(ref, height, epsg=int(epsg))
    x_left, res, _, y_top, _, _ = gdal_geotransform(transform)
    binned, _ = grid_dsm(cloud.xyz, res, origin=(x_left, y_top), shape=tuple(shape),
                         statistic="mean")
    return binned, two_ray_check(ref, sec, cloud)


def compare_with_target(dsm: np.ndarray, reference: np.ndarray,
                        target_median_abs_m: float = TARGET_MEDIAN_ABS_M) -> dict:
    """:func:`saropt.reconstruction.points.compare_dsms` plus the issue's target.

    Adds ``target`` = {``median_abs_diff_below_m``, ``met_accuracy`` (median |d| below it),
    ``met_coverage`` (our valid cells >= the reference's), ``met`` (both)}.
    """
    out = compare_dsms(dsm, reference)
    acc = out["median_abs_diff_m"] < target_median_abs_m
    cov = out["cells_valid"] >= out["cells_valid_reference"]
    out["target"] = {"median_abs_diff_below_m": float(target_median_abs_m),
                     "met_accuracy": bool(acc), "met_coverage": bool(cov), "met": bool(acc and cov)}
    return out
