"""Numba kernels of the range-Doppler model for slant-range images (the hot loops).

Per point, the same algorithms as the numpy reference in
:mod:`saropt.sensors.range_doppler` (which the tests compare against):

- :func:`zero_doppler_kernel`: Newton on the azimuth time of V.(T - S) - lambda f_D R / 2,
  derivative A.(T - S) - |V|^2 (Doppler term evaluated at the current range);
- :func:`localize_kernel`: Newton on T for the range sphere, Doppler cone and ellipsoid
  raised by h_eff, with h_eff corrected until the geodetic height is h.

The orbit is passed as its per-window polynomial coefficients (see ``Orbit._build``).
A point that does not converge gets NaN; the caller raises with its index.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from saropt.geodesy import SPEED_OF_LIGHT, WGS84_A, WGS84_B, WGS84_E2, WGS84_EP2
from saropt.parallel import PARALLEL_BODY_ERRORS, run_chunks


@njit(cache=True, inline="always")
def _window(times, t, order, single):
    if single:
        return 0
    i = np.searchsorted(times, t) - order // 2
    hi = times.size - order
    if i < 0:
        return 0
    if i > hi:
        return hi
    return i


@njit(cache=True)
def _state(times, mid, half, pos_c, vel_c, order, single, t, out):
    """out[0:3] position, out[3:6] velocity, out[6:9] acceleration at time t."""
    w = _window(times, t, order, single)
    u = (t - mid[w]) / half[w]
    deg = pos_c.shape[1]
    for c in range(3):
        p = 0.0
        v = 0.0
        a = 0.0
        for j in range(deg - 1, -1, -1):
            p = p * u + pos_c[w, j, c]
            v = v * u + vel_c[w, j, c]
            if j >= 1:
                a = a * u + j * vel_c[w, j, c]
        out[c] = p
        out[3 + c] = v
        out[6 + c] = a / half[w]


@njit(cache=True, inline="always")
def _doppler(dop_c, dop_ref, dop_scale, rng):
    if dop_c.size == 0:
        return 0.0
    u = (2.0 * rng / SPEED_OF_LIGHT - dop_ref) / dop_scale
    f = 0.0
    for j in range(dop_c.size - 1, -1, -1):
        f = f * u + dop_c[j]
    return f


def zero_doppler_kernel(x, y, z, t_start, t_lo, t_hi, times, mid, half, pos_c, vel_c, order,
                        single, wavelength, dop_c, dop_ref, dop_scale, dt_tol, max_iter):
    """Zero-Doppler (or Doppler-centroid) time [s] and slant range [m] of ECEF points, the
    points in parallel (:func:`saropt.parallel.run_chunks`)."""
    n = x.size
    t_out = np.empty(n)
    r_out = np.empty(n)
    run_chunks(_zero_doppler_points, n, x, y, z, t_start, t_lo, t_hi, times, mid, half, pos_c,
               vel_c, order, single, wavelength, dop_c, dop_ref, dop_scale, dt_tol, max_iter,
               t_out, r_out)
    return t_out, r_out


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _zero_doppler_points(x, y, z, t_start, t_lo, t_hi, times, mid, half, pos_c, vel_c, order,
                         single, wavelength, dop_c, dop_ref, dop_scale, dt_tol, max_iter,
                         t_out, r_out, i0, i1):
    """Points i0..i1 of :func:`zero_doppler_kernel` into t_out, r_out."""
    for i in range(i0, i1):
        st = np.empty(9)
        t = t_start
        ok = False
        for _ in range(max_iter):
            tc = min(max(t, t_lo), t_hi)
            _state(times, mid, half, pos_c, vel_c, order, single, tc, st)
            dx, dy, dz = x[i] - st[0], y[i] - st[1], z[i] - st[2]
            rng = np.sqrt(dx * dx + dy * dy + dz * dz)
            f = st[3] * dx + st[4] * dy + st[5] * dz - \
                0.5 * wavelength * _doppler(dop_c, dop_ref, dop_scale, rng) * rng
            fp = st[6] * dx + st[7] * dy + st[8] * dz - \
                (st[3] * st[3] + st[4] * st[4] + st[5] * st[5])
            step = -f / fp
            t += step
            if abs(step) < dt_tol:
                ok = True
                break
        if not ok:
            t_out[i] = np.nan
            r_out[i] = np.nan
            continue
        tc = min(max(t, t_lo), t_hi)
        _state(times, mid, half, pos_c, vel_c, order, single, tc, st)
        dx, dy, dz = x[i] - st[0], y[i] - st[1], z[i] - st[2]
        t_out[i] = t
        r_out[i] = np.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, inline="always")
def _height(x, y, z):
    """Geodetic height [m] of an ECEF point (the algorithm of saropt.geodesy)."""
    p = np.hypot(x, y)
    theta = np.arctan2(z * WGS84_A, p * WGS84_B)
    st, ct = np.sin(theta), np.cos(theta)
    lat = np.arctan2(z + WGS84_EP2 * WGS84_B * st**3, p - WGS84_E2 * WGS84_A * ct**3)
    for _ in range(2):
        sl = np.sin(lat)
        nn = WGS84_A / np.sqrt(1.0 - WGS84_E2 * sl * sl)
        lat = np.arctan2(z + WGS84_E2 * nn * sl, p)
    sl, cl = np.sin(lat), np.cos(lat)
    nn = WGS84_A / np.sqrt(1.0 - WGS84_E2 * sl * sl)
    return p * cl + z * sl - WGS84_A * WGS84_A / nn


def localize_kernel(t_arr, rng_arr, h_arr, times, mid, half, pos_c, vel_c, order, single,
                    wavelength, dop_c, dop_ref, dop_scale, look_sign, height_tol, max_iter):
    """ECEF (x, y, z) [m] of (azimuth time, slant range, height) points; NaN if not found.
    The points in parallel (:func:`saropt.parallel.run_chunks`)."""
    n = t_arr.size
    out = np.empty((n, 3))
    run_chunks(_localize_points, n, t_arr, rng_arr, h_arr, times, mid, half, pos_c, vel_c,
               order, single, wavelength, dop_c, dop_ref, dop_scale, look_sign, height_tol,
               max_iter, out)
    return out


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _localize_points(t_arr, rng_arr, h_arr, times, mid, half, pos_c, vel_c, order, single,
                     wavelength, dop_c, dop_ref, dop_scale, look_sign, height_tol, max_iter, out,
                     i0, i1):
    """Points i0..i1 of :func:`localize_kernel` into out."""
    for i in range(i0, i1):
        st = np.empty(9)
        _state(times, mid, half, pos_c, vel_c, order, single, t_arr[i], st)
        sx, sy, sz, vx, vy, vz = st[0], st[1], st[2], st[3], st[4], st[5]
        rng = rng_arr[i]
        h = h_arr[i]
        dop = 0.5 * wavelength * _doppler(dop_c, dop_ref, dop_scale, rng) * rng
        # initial guess: look-side point at range R on a sphere of local radius + h
        rs = np.sqrt(sx * sx + sy * sy + sz * sz)
        ux, uy, uz = -sx / rs, -sy / rs, -sz / rs
        rx, ry, rz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        rn = np.sqrt(rx * rx + ry * ry + rz * rz)
        rx, ry, rz = look_sign * rx / rn, look_sign * ry / rn, look_sign * rz / rn
        earth = WGS84_B + (WGS84_A - WGS84_B) * np.hypot(sx, sy) / rs + h
        cl = (rs * rs + rng * rng - earth * earth) / (2.0 * rs * rng)
        cl = min(max(cl, -1.0), 1.0)
        sl = np.sqrt(1.0 - cl * cl)
        tx = sx + rng * (cl * ux + sl * rx)
        ty = sy + rng * (cl * uy + sl * ry)
        tz = sz + rng * (cl * uz + sl * rz)
        h_eff = h
        ok = False
        for _ in range(max_iter):
            a2 = (WGS84_A + h_eff) ** 2
            b2 = (WGS84_B + h_eff) ** 2
            conv = False
            for _ in range(max_iter):
                dx, dy, dz = tx - sx, ty - sy, tz - sz
                f0 = dx * dx + dy * dy + dz * dz - rng * rng
                f1 = vx * dx + vy * dy + vz * dz - dop
                f2 = (tx * tx + ty * ty) / a2 + tz * tz / b2 - 1.0
                j00, j01, j02 = 2 * dx, 2 * dy, 2 * dz
                j10, j11, j12 = vx, vy, vz
                j20, j21, j22 = 2 * tx / a2, 2 * ty / a2, 2 * tz / b2
                det = (j00 * (j11 * j22 - j12 * j21) - j01 * (j10 * j22 - j12 * j20)
                       + j02 * (j10 * j21 - j11 * j20))
                # Cramer's rule for J step = -f
                d0 = (-f0 * (j11 * j22 - j12 * j21) - j01 * (-f1 * j22 + j12 * f2)
                      + j02 * (-f1 * j21 + j11 * f2)) / det
                d1 = (j00 * (-f1 * j22 + j12 * f2) + f0 * (j10 * j22 - j12 * j20)
                      + j02 * (-j10 * f2 + f1 * j20)) / det
                d2 = (j00 * (-j11 * f2 + f1 * j21) - j01 * (-j10 * f2 + f1 * j20)
                      - f0 * (j10 * j21 - j11 * j20)) / det
                tx += d0
                ty += d1
                tz += d2
                if np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) < 1e-6:
                    conv = True
                    break
            if not conv:
                break
            dh = h - _height(tx, ty, tz)
            if abs(dh) < height_tol:
                ok = True
                break
            h_eff += dh
        side = (tx - sx) * rx + (ty - sy) * ry + (tz - sz) * rz
        if not ok or side <= 0:
            out[i, 0] = np.nan
            out[i, 1] = np.nan
            out[i, 2] = np.nan
        else:
            out[i, 0] = tx
            out[i, 1] = ty
            out[i, 2] = tz
