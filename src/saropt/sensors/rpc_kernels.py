"""RPC00B polynomial evaluation: numpy reference and numba kernels.

Term order (normalised L = lon, P = lat, H = height), NIMA STDI-0002 RPC00B as GDAL uses::

    1, L, P, H, LP, LH, PH, L^2, P^2, H^2, PLH, L^3, LP^2, LH^2, L^2P, P^3, PH^2,
    L^2H, P^2H, H^3

The numpy functions work on arrays of any shape; :func:`newton_kernel` is the compiled
per-point twin of :meth:`saropt.sensors.rpc.RPCModel._newton` (tests compare the two).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from saropt.parallel import PARALLEL_BODY_ERRORS, run_chunks


def monomials(L, P, H):
    """The 20 RPC00B monomials of normalised (L=lon, P=lat, H=height), in term order."""
    LP, LH, PH = L * P, L * H, P * H
    L2, P2, H2 = L * L, P * P, H * H
    one = np.ones_like(L)
    return (
        one, L, P, H, LP, LH, PH, L2, P2, H2,
        LP * H, L2 * L, L * P2, L * H2, L2 * P, P2 * P, P * H2, L2 * H, P2 * H, H2 * H,
    )  # fmt: skip


def monomial_derivatives(L, P, H):
    """d(monomials)/dL and d(monomials)/dP, each a tuple of 20 arrays in term order."""
    z = np.zeros_like(L)
    o = np.ones_like(L)
    dL = (
        z, o, z, z, P, H, z, 2 * L, z, z,
        P * H, 3 * L * L, P * P, H * H, 2 * L * P, z, z, 2 * L * H, z, z,
    )  # fmt: skip
    dP = (
        z, z, o, z, L, z, H, z, 2 * P, z,
        L * H, z, 2 * L * P, z, L * L, 3 * P * P, H * H, z, 2 * P * H, z,
    )  # fmt: skip
    return dL, dP


def rpc_poly(coeffs: np.ndarray, mons) -> np.ndarray:
    """Sum of coefficient * monomial over the 20 terms (no stacking: memory stays O(N))."""
    out = coeffs[0] * mons[0]
    for c, m in zip(coeffs[1:], mons[1:]):
        if c != 0.0:
            out = out + c * m
    return out


# --------------------------------------------------------------------------- numba kernels
@njit(cache=True)
def _poly_and_grad(c, L, P, H):
    """Value and d/dL, d/dP of one RPC00B polynomial at a scalar point."""
    LP, LH, PH = L * P, L * H, P * H
    L2, P2, H2 = L * L, P * P, H * H
    v = (c[0] + c[1] * L + c[2] * P + c[3] * H + c[4] * LP + c[5] * LH + c[6] * PH
         + c[7] * L2 + c[8] * P2 + c[9] * H2 + c[10] * LP * H + c[11] * L2 * L
         + c[12] * L * P2 + c[13] * L * H2 + c[14] * L2 * P + c[15] * P2 * P
         + c[16] * P * H2 + c[17] * L2 * H + c[18] * P2 * H + c[19] * H2 * H)  # fmt: skip
    dl = (c[1] + c[4] * P + c[5] * H + 2 * c[7] * L + c[10] * PH + 3 * c[11] * L2
          + c[12] * P2 + c[13] * H2 + 2 * c[14] * LP + 2 * c[17] * LH)  # fmt: skip
    dp = (c[2] + c[4] * L + c[6] * H + 2 * c[8] * P + c[10] * LH + 2 * c[12] * LP
          + c[14] * L2 + 3 * c[15] * P2 + c[16] * H2 + 2 * c[18] * PH)  # fmt: skip
    return v, dl, dp


def newton_kernel(coef, r, c, H, L0, P0, line_scale, samp_scale, stop_px, max_iter):
    """Per-point Newton localization (the numba twin of :meth:`RPCModel._newton`), the
    points in parallel (:func:`saropt.parallel.run_chunks`).

    coef : (4, 20) line num, line den, samp num, samp den. Returns (L, P, err_px) where
    err_px is the reprojection error [px] of the returned point.
    """
    n = r.shape[0]
    L = np.empty(n)
    P = np.empty(n)
    err = np.empty(n)
    run_chunks(_newton_points, n, coef, r, c, H, L0, P0, float(line_scale), float(samp_scale),
               float(stop_px), int(max_iter), L, P, err)
    return L, P, err


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _newton_points(coef, r, c, H, L0, P0, line_scale, samp_scale, stop_px, max_iter, L, P, err,
                   i0, i1):
    """Points i0..i1 of :func:`newton_kernel` into L, P, err."""
    for i in range(i0, i1):
        L[i], P[i], err[i] = _newton_point(coef, r[i], c[i], L0[i], P0[i], H[i], line_scale,
                                           samp_scale, stop_px, max_iter)


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _newton_point(coef, r, c, x, y, z, line_scale, samp_scale, stop_px, max_iter):
    """One point of :func:`newton_kernel`: (L, P, err_px) from the start (x, y) at height z."""
    e = np.inf
    for _ in range(max_iter + 1):
        nl, nl_l, nl_p = _poly_and_grad(coef[0], x, y, z)
        dl, dl_l, dl_p = _poly_and_grad(coef[1], x, y, z)
        ns, ns_l, ns_p = _poly_and_grad(coef[2], x, y, z)
        ds, ds_l, ds_p = _poly_and_grad(coef[3], x, y, z)
        fr = nl / dl - r
        fc = ns / ds - c
        e = np.sqrt((fr * line_scale) ** 2 + (fc * samp_scale) ** 2)
        if not np.isfinite(e) or e < stop_px:
            break
        j11 = (nl_l * dl - nl * dl_l) / (dl * dl)
        j12 = (nl_p * dl - nl * dl_p) / (dl * dl)
        j21 = (ns_l * ds - ns * ds_l) / (ds * ds)
        j22 = (ns_p * ds - ns * ds_p) / (ds * ds)
        det = j11 * j22 - j12 * j21
        x -= (j22 * fr - j12 * fc) / det
        y -= (-j21 * fr + j11 * fc) / det
    return x, y, e
