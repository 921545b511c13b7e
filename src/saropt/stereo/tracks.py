"""Sparse heights of every image combination, without a dense matcher (the independent check).

SIFT matches of the reference image against each secondary
(:func:`saropt.stereo.sparse.sparse_matches`) that share their reference keypoint form
tracks seen in every image. Each track is triangulated with the images' own RPCs (no
pointing correction, no dense matcher) by every pair and by all views at once
(:func:`saropt.triangulate.triangulate`), and the heights are compared with a peer's DSM at
the triangulated positions. A pointing error of one image along the epipolar direction
shows as opposite height offsets of the pairs that contain it, none in the pairs that do
not, and as that image's residual in the all-view intersection.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Sequence

import numpy as np

from saropt.errors import InputError
from saropt.sensors.base import SensorModel
from saropt.stereo import sparse
from saropt.stereo.grid import sample_dsm
from saropt.triangulate import triangulate

log = logging.getLogger(__name__)

#: tracks whose largest reprojection residual exceeds this are left out [px]; loose: the
#: pointing errors are not removed here
TRACK_RESIDUAL_PX = 3.0
#: keypoints of the reference image coincide when their (row, col) agree to this [px]
SAME_KEYPOINT_PX = 1e-3
#: the NMAD scale factor of a normal distribution [-]
NMAD_SCALE = 1.4826


def tracks(ref_image, sec_images: Sequence) -> list[np.ndarray]:
    """(N, 2) (row, col) of the tracks in the reference and in each secondary image.

    A track is a reference SIFT keypoint matched in every secondary (ratio test per pair).
    Returns ``[ref_rc, sec1_rc, ...]``.
    """
    per_pair = [sparse.sparse_matches(ref_image, img) for img in sec_images]
    keys = [{tuple(np.round(a / SAME_KEYPOINT_PX).astype(np.int64)): i for i, a in enumerate(rc)}
            for rc, _ in per_pair]
    common = set(keys[0]).intersection(*keys[1:])
    order = sorted(common)
    if len(order) < 3:
        raise InputError(f"{len(order)} SIFT tracks seen in all {1 + len(sec_images)} images; "
                         "at least 3 are needed", field="matches")
    ref_rc = per_pair[0][0][[keys[0][k] for k in order]]
    return [ref_rc] + [sec[[kk[k] for k in order]] for (_, sec), kk in zip(per_pair, keys)]


def _stats(d: np.ndarray) -> dict:
    d = d[np.isfinite(d)]
    if d.size == 0:
        return {"compared": 0}
    med = float(np.median(d))
    return {"compared": int(d.size), "median_diff_m": med,
            "median_abs_diff_m": float(np.median(np.abs(d))),
            "nmad_m": float(NMAD_SCALE * np.median(np.abs(d - med)))}


def sparse_height_check(models: Sequence[SensorModel], track_rc: Sequence[np.ndarray], names,
                        dsm: np.ndarray, transform, epsg: int, *,
                        max_residual_px: float = TRACK_RESIDUAL_PX) -> dict:
    """Heights of the tracks by every pair and by all views, against a peer's DSM.

    Parameters
    ----------
    models : V >= 2 sensor models, as delivered (no pointing correction).
    track_rc : V (N, 2) (row, col) arrays of the same N tracks (:func:`tracks`).
    names : V image names (keys of the result: ``"a+b"`` per pair, all names joined for
        the all-view intersection).
    dsm, transform, epsg : the peer's DSM grid (:func:`saropt.stereo.grid.sample_dsm`).

    Returns
    -------
    dict: per combination ``tracks`` (inliers), ``median_residual_px``, and ``vs_peer``
    (``median_diff_m`` = ours minus the peer's, ``median_abs_diff_m``, ``nmad_m``,
    ``compared``); for the all-view one also ``median_residual_rowcol_px`` per image.
    """
    v = len(models)
    if v < 2 or len(track_rc) != v or len(names) != v:
        raise InputError(f"{len(models)} models, {len(track_rc)} track arrays, {len(names)} "
                         "names; expected the same number, at least 2", field="models")
    h0 = float(getattr(models[0], "height_off", 0.0))
    out: dict = {}
    combos = [c for n in range(2, v + 1) for c in itertools.combinations(range(v), n)]
    for combo in combos:
        ms = [models[i] for i in combo]
        rows = [track_rc[i][:, 0] for i in combo]
        cols = [track_rc[i][:, 1] for i in combo]
        lon, lat, h, res = triangulate(ms, rows, cols, h0=h0)
        worst = np.nanmax(res, axis=0)
        ok = np.isfinite(h) & (worst <= max_residual_px)
        z = sample_dsm(dsm, transform, epsg, lon[ok], lat[ok])
        vs_peer = _stats(h[ok] - z)
        entry: dict = {"tracks": int(ok.sum()),
                       "median_residual_px": float(np.median(worst[ok])) if ok.any() else None,
                       "vs_peer": vs_peer}
        if len(combo) == v and ok.any():
            per_view: dict = {}
            for i, m, r, c in zip(combo, ms, rows, cols):
                pr, pc = m.project(lon[ok], lat[ok], h[ok])
                per_view[names[i]] = [float(np.median(r[ok] - np.asarray(pr))),
                                      float(np.median(c[ok] - np.asarray(pc)))]
            entry["median_residual_rowcol_px"] = per_view
        out["+".join(names[i] for i in combo)] = entry
        log.info("sparse heights %s: %d tracks, median dz vs peer %s m", "+".join(
            names[i] for i in combo), entry["tracks"], vs_peer.get("median_diff_m"))
    return out
