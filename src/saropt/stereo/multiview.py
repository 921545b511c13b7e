"""A multi-view height map from the pair height maps of one reference image.

Each pair (reference, secondary k) gives a height map h_k in the reference geometry; a
reference pixel p at height h_k(p) has its conjugate in secondary k at
``sec_k.project(ref.localize(p, h_k(p)), h_k(p))``. :func:`multiview_height_map` intersects
the reference ray with the rays of all those conjugates at once, by least squares
(:func:`saropt.triangulate.triangulate`): one ground point per pixel from V views.

Why it matters on real images: a pointing error of the reference image *along* the epipolar
direction is invisible to the cross-curve correction of every pair
(:func:`saropt.stereo.sparse.relative_pointing_shift`) and moves each pair's heights by that
error over the pair's parallax per metre. Secondaries on opposite sides of the reference
(a tri-stereo acquisition) get opposite signs (s2p's Pleiades triplet: -2.37 m and +2.32 m
against s2p's DSM, 0.54 px along track at 0.227 px/m); intersecting all rays at once weighs
the reference ray against two that agree with each other, and the offset cancels.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np

from saropt.errors import InputError
from saropt.sensors.base import SensorModel
from saropt.streaming import sizes

log = logging.getLogger(__name__)

#: pixels triangulated per call of :func:`saropt.triangulate.triangulate` (bounds memory)
CHUNK_PIXELS = sizes.MULTIVIEW_CHUNK_PIXELS


def conjugate_pixels(ref: SensorModel, sec: SensorModel, rows, cols, heights):
    """(row, col) in ``sec`` of reference pixels (``rows``, ``cols``) at ``heights`` [m].

    NaN heights give NaN pixels. All arrays share one shape.
    """
    h = np.asarray(heights, dtype=np.float64)
    ok = np.isfinite(h)
    out_r, out_c = np.full(h.shape, np.nan), np.full(h.shape, np.nan)
    if ok.any():
        r, c = np.asarray(rows, np.float64)[ok], np.asarray(cols, np.float64)[ok]
        lon, lat = ref.localize(r, c, h[ok])
        qr, qc = sec.project(lon, lat, h[ok])
        out_r[ok], out_c[ok] = qr, qc
    return out_r, out_c


def multiview_height_map(ref: SensorModel, secondaries: Sequence[SensorModel],
                         heights: Sequence[np.ndarray], *, min_views: int | None = None,
                         chunk: int = CHUNK_PIXELS):
    """Least-squares intersection of the reference ray with every pair's conjugate ray.

    Parameters
    ----------
    ref : the reference model (coordinates of the height maps' image).
    secondaries : K secondary models, each as its pair matched it (pointing-corrected).
    heights : K (rows, cols) pair height maps in the reference geometry [m above the
        ellipsoid], NaN where the pair did not match.
    min_views : views (the reference counted) a pixel needs; default all, 1 + K.

    Returns
    -------
    height : (rows, cols) float64 [m], NaN where fewer than ``min_views`` views.
    info : dict with ``views`` (1 + K), ``min_views``, ``pixels`` (triangulated),
        ``median_residual_px`` (of the worst view per pixel) and
        ``median_residual_rowcol_px`` per view ((row, col) medians, signed: observed minus
        projected; a reference pointing error along the curves shows up here).
    """
    from saropt.triangulate import triangulate

    maps = [np.asarray(h, dtype=np.float64) for h in heights]
    k = len(maps)
    if k < 1 or len(secondaries) != k:
        raise InputError(f"{len(secondaries)} secondaries and {k} height maps; expected the "
                         "same number, at least one", field="heights")
    shape = maps[0].shape
    if any(m.shape != shape for m in maps) or len(shape) != 2:
        raise InputError(f"height maps of shapes {[m.shape for m in maps]}; expected one 2-D "
                         "shape", field="heights")
    need = 1 + k if min_views is None else int(min_views)
    if not 2 <= need <= 1 + k:
        raise InputError(f"min_views={need}; expected 2 .. {1 + k}", field="min_views")
    seen = np.sum([np.isfinite(m) for m in maps], axis=0) + 1
    rr, cc = np.nonzero(seen >= need)
    out = np.full(shape, np.nan)
    worst_all, resid_rc = [], []
    for s in range(0, rr.size, int(chunk)):
        r, c = rr[s:s + chunk].astype(np.float64), cc[s:s + chunk].astype(np.float64)
        rows, cols = [r], [c]
        for sec, m in zip(secondaries, maps):
            qr, qc = conjugate_pixels(ref, sec, r, c, m[rr[s:s + chunk], cc[s:s + chunk]])
            rows.append(qr)
            cols.append(qc)
        h0 = float(np.nanmedian(np.stack([m[rr[s:s + chunk], cc[s:s + chunk]] for m in maps])))
        lon, lat, h, res = triangulate([ref, *secondaries], rows, cols, h0=h0)
        out[rr[s:s + chunk], cc[s:s + chunk]] = h
        worst_all.append(np.nanmax(res, axis=0))
        per_view = []
        for model, pr, pc in zip([ref, *secondaries], rows, cols):
            er, ec = model.project(lon, lat, h)
            per_view.append(np.stack([pr - np.asarray(er), pc - np.asarray(ec)]))
        resid_rc.append(np.stack(per_view))  # (views, 2, n)
    info: dict = {"views": 1 + k, "min_views": need, "pixels": int(rr.size)}
    if rr.size:
        rc = np.concatenate(resid_rc, axis=2)
        info["median_residual_px"] = float(np.nanmedian(np.concatenate(worst_all)))
        info["median_residual_rowcol_px"] = [[float(v) for v in np.nanmedian(rc[i], axis=1)]
                                             for i in range(rc.shape[0])]
    log.info("multi-view heights: %d pixels with >= %d of %d views, median worst residual "
             "%s px", rr.size, need, 1 + k, info.get("median_residual_px"))
    return out, info
