"""Plane masks of the census tie-point similarity (:func:`saropt.adjustment.tiepoints.match.match_tie_points`):
which template pixels lie, at a height hypothesis, on the reference surface (the LiDAR),
and where the surface must be known for them.

A template is resampled from the optical image at one height per hypothesis; in a city most
of its pixels lie on another plane (a roof above, a wall, the street beside a building), so
census compares only the pixels whose ground point at the hypothesis lies on the surface.
"""

from __future__ import annotations

import numpy as np

from saropt.epipolar import projection_kwargs


def plane_weights(sar_model, surface, rows, cols, heights, w, tol_m):
    """Per (candidate, height): a (2w+1, 2w+1) 0/1 mask of the template pixels whose ground
    point at that height lies on the surface within ``tol_m`` (the pixels the one-height
    mapping of the patch is right for), and the median surface height of those pixels [m]
    (NaN where none)."""
    t = np.arange(-w, w + 1, dtype=float)
    tr, tc = (a.ravel() for a in np.meshgrid(t, t, indexing="ij"))
    masks, plane = [], np.full(len(heights), np.nan)
    for i, (r0, c0, h) in enumerate(zip(rows, cols, heights)):
        lon, lat = sar_model.localize(r0 + tr, c0 + tc, np.full(tr.size, h),
                                      **projection_kwargs(sar_model.localize, True))
        z = surface(np.asarray(lon), np.asarray(lat))
        on = np.abs(z - h) <= tol_m
        masks.append(on.astype(np.float64).reshape(t.size, t.size))
        if on.any():
            plane[i] = float(np.median(z[on]))
    return masks, plane


def template_ground_points(sar_model, rows, cols, hypotheses, template_px: int):
    """Ground points of every template pixel at every height hypothesis: (lon, lat) [deg],
    each (n_lines, 2 * template_px + 1), one line per template row and hypothesis: where the
    plane masks of :func:`saropt.adjustment.tiepoints.match.match_tie_points` query the surface (a LiDAR read for them needs
    only the points near these, :func:`saropt.io.las_subset.read_points_near`)."""
    t = np.arange(-int(template_px), int(template_px) + 1, dtype=float)
    tr, tc = np.meshgrid(t, t, indexing="ij")
    rr, cc, hh = [], [], []
    for r0, c0, hyp in zip(np.ravel(rows), np.ravel(cols), hypotheses):
        for h in np.atleast_1d(hyp):
            rr.append(r0 + tr)
            cc.append(c0 + tc)
            hh.append(np.full(tr.shape, h))
    if not rr:
        return np.zeros((0, t.size)), np.zeros((0, t.size))
    rr, cc, hh = (np.concatenate(a) for a in (rr, cc, hh))
    lon, lat = sar_model.localize(rr, cc, hh, **projection_kwargs(sar_model.localize, True))
    return np.asarray(lon, float).reshape(rr.shape), np.asarray(lat, float).reshape(rr.shape)
