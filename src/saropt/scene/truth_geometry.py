"""The geometry of the truth resampling shared by the whole-DSM and the block versions
(:func:`saropt.scene.truth_reference.optical_in_sar`, :mod:`saropt.scene.truth_blocks`): the cubic
fits between the SAR image, the DSM grid and the optical image, and the visibility
tolerance."""

from __future__ import annotations

import numpy as np

#: occlusion tolerance of the visibility tests [m]
VIS_EPS_M = 0.3


def truth_maps(grid, sar_model, optical_model, h_range):
    """The SAR (row, col, h) -> DSM (i, j) and DSM (i, j, h) -> optical (row, col) cubic
    fits of :func:`saropt.scene.truth_reference.optical_in_sar` (they depend on the grid, not on the DSM's values)."""
    from saropt.scene.geometry import LocalPolynomial, inverse_poly

    rows, cols = sar_model.shape
    inv = inverse_poly(sar_model, grid, ((-0.5, rows - 0.5), (-0.5, cols - 0.5)), h_range,
                       "SAR (row, col, h) -> (i, j)")
    # the part of the DSM the SAR sub-scene sees, where the optical model must be valid
    rr = np.array([0, 0, rows - 1, rows - 1] * 2, float)
    cc = np.array([0, cols - 1, 0, cols - 1] * 2, float)
    hh = np.repeat(h_range, 4)
    ii, jj = inv(rr, cc, hh)
    i0, i1 = max(float(ii.min()) - 20, 0.0), min(float(ii.max()) + 20, grid.shape[0] - 1.0)
    j0, j1 = max(float(jj.min()) - 20, 0.0), min(float(jj.max()) + 20, grid.shape[1] - 1.0)

    def func(i, j, h):
        lon, lat = grid.ij_to_lonlat(i, j)
        return optical_model.project(lon, lat, h, check_validity=False)

    fwd = LocalPolynomial.fit(func, ((i0, i1), (j0, j1), h_range), what="optical forward")
    return inv, fwd
