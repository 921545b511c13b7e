"""Rigorous SAR range-Doppler sensor model (zero-Doppler or with a Doppler centroid).

Geometry (Curlander and McDonough 1991, ch. 8; paper 2.1 Eqs. 1-2): a ground point T (ECEF)
is imaged at azimuth time t and slant range R where

- range sphere:   |T - S(t)| = R
- Doppler cone:   f_D = (2 / lambda) V(t) . (T - S(t)) / R       (f_D = 0 for zero-Doppler
  products, or the Doppler-centroid polynomial of the two-way slant-range time)

with S(t), V(t) the sensor position and velocity from :class:`saropt.sensors.orbit.Orbit`
(Earth-fixed frame, so no Earth-rotation term is needed). Image coordinates:

- row = (t - first_line_time) / line_interval
- col = (R - near_range) / range_pixel_spacing          (slant-range products), or
  col = (g - ground_range_origin) / ground_range_spacing, R = grsr(g)  (ground-range products,
  see :class:`GroundRangeConversion`)

``project`` solves the Doppler equation for t by Newton's method (derivative from the orbit's
acceleration); ``localize`` intersects the range sphere, the Doppler cone and the ellipsoid
raised by h (semi-axes a + h, b + h) by Newton in ECEF, then corrects the ellipsoid offset
until the geodetic height is h exactly. Both are vectorised and converge to
:data:`ROW_TOL` / :data:`COL_TOL`. No atmospheric or solid-Earth correction is applied.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from saropt.errors import ConvergenceError, InputError, LocalizationError
from saropt.geodesy import (
    SPEED_OF_LIGHT,
    WGS84_A,
    WGS84_B,
    ecef_to_geodetic,
    geodetic_to_ecef,
)
from saropt.sensors.base import SensorModel
from saropt.sensors.orbit import Orbit
from saropt.sensors.sar_polynomials import GroundRangeConversion, Polynomial1D

log = logging.getLogger(__name__)

#: convergence of project / localize in rows [px]
ROW_TOL = 1e-6
#: convergence of project / localize in columns [px]
COL_TOL = 1e-5
#: Newton iterations before giving up [-]
MAX_ITER = 30
#: geodetic-height accuracy of localize [m]; 1e-6 m moves a point by < 2e-6 m on the
#: ground, far below 1e-5 of any SAR pixel
HEIGHT_TOL_M = 1e-6


@dataclass(frozen=True)
class OrbitGeometry:
    """Sensor position [m], velocity [m/s] and unit look vector of image points (ECEF)."""

    position: np.ndarray
    velocity: np.ndarray
    look: np.ndarray
    slant_range: np.ndarray


class RangeDopplerModel(SensorModel):
    """Range-Doppler model of one SAR image, built in memory (no file needed).

    Parameters
    ----------
    orbit : the platform orbit; all times below are seconds from ``orbit.epoch``.
    first_line_time : zero-Doppler azimuth time of row 0 [s from orbit.epoch].
    line_interval : azimuth time between rows [s] (may be negative for reversed images).
    rows, cols : image size [px].
    wavelength_m : radar wavelength [m] (c / centre frequency).
    near_range_m : slant range of column 0 [m] (slant-range products); or give
        ``first_pixel_time_s`` (two-way range time of column 0 [s]).
    range_pixel_spacing_m : slant-range spacing of columns [m]; or give
        ``range_sampling_rate_hz`` (spacing = c / (2 fs)).
    look_side : "right" or "left".
    doppler_centroid : optional :class:`Polynomial1D` of the two-way slant-range time [s]
        giving the Doppler frequency [Hz] of the imaged geometry; None for zero-Doppler.
    ground_range : optional :class:`GroundRangeConversion` for ground-range products; then
        near_range / spacing are not used for columns.
    height_range : (h_min, h_max) [m] the model is meant for, or None.
    """

    shape: tuple[int, int]  # always known (SensorModel allows None)

    def __init__(self, orbit: Orbit, *, first_line_time: float, line_interval: float,
                 rows: int, cols: int, wavelength_m: float, near_range_m: float | None = None,
                 range_pixel_spacing_m: float | None = None,
                 first_pixel_time_s: float | None = None,
                 range_sampling_rate_hz: float | None = None, look_side: str = "right",
                 doppler_centroid: Polynomial1D | None = None,
                 ground_range: GroundRangeConversion | None = None,
                 height_range: tuple[float, float] | None = None):
        if near_range_m is None and first_pixel_time_s is not None:
            near_range_m = 0.5 * SPEED_OF_LIGHT * float(first_pixel_time_s)
        if range_pixel_spacing_m is None and range_sampling_rate_hz is not None:
            range_pixel_spacing_m = 0.5 * SPEED_OF_LIGHT / float(range_sampling_rate_hz)
        if ground_range is None and (near_range_m is None or range_pixel_spacing_m is None):
            raise InputError("a slant-range model needs near_range_m (or first_pixel_time_s) "
                             "and range_pixel_spacing_m (or range_sampling_rate_hz)",
                             field="range")
        if look_side not in ("right", "left"):
            raise InputError(f"look side {look_side!r}; expected 'right' or 'left'",
                             field="look_side")
        for name, val in (("line_interval", line_interval), ("wavelength_m", wavelength_m)):
            if not np.isfinite(val) or val == 0:
                raise InputError(f"{name} = {val!r}; expected a finite non-zero number",
                                 field=name)
        if int(rows) < 1 or int(cols) < 1:
            raise InputError(f"image size {rows} x {cols}; expected positive", field="shape")
        self.orbit = orbit
        self.first_line_time = float(first_line_time)
        self.line_interval = float(line_interval)
        self.shape = (int(rows), int(cols))
        self.wavelength_m = float(wavelength_m)
        self.near_range_m = None if near_range_m is None else float(near_range_m)
        self.range_pixel_spacing_m = (None if range_pixel_spacing_m is None
                                      else float(range_pixel_spacing_m))
        self.look_side = look_side
        self.doppler_centroid = doppler_centroid
        self.ground_range = ground_range
        self.height_range = (None if height_range is None  # type: ignore[assignment]  # a (min, max) pair
                             else tuple(map(float, height_range)))
        t_last = self.azimuth_time(self.shape[0] - 1)
        orbit.check_times(np.array([self.first_line_time, t_last]), "image line time")

    # -- image <-> (time, range) -----------------------------------------------------------
    @property
    def rows(self) -> int:
        return self.shape[0]

    @property
    def cols(self) -> int:
        return self.shape[1]

    def azimuth_time(self, row):
        """Zero-Doppler azimuth time [s from orbit.epoch] of rows."""
        return self.first_line_time + np.asarray(row, np.float64) * self.line_interval

    def row_of_time(self, t):
        """Row [px] of azimuth times [s from orbit.epoch]."""
        return (np.asarray(t, np.float64) - self.first_line_time) / self.line_interval

    def slant_range(self, col, row=None):
        """Slant range [m] of columns (row needed only for azimuth-varying GRD polynomials)."""
        if self.ground_range is None:
            return self.near_range_m + np.asarray(col, np.float64) * self.range_pixel_spacing_m
        t = self.azimuth_time(0.5 * (self.rows - 1) if row is None else row)
        return self.ground_range.slant_range(col, t)[0]

    def col_of_range(self, rng, t):
        """Column [px] of slant ranges [m] at azimuth times t (Newton for GRD products)."""
        rng = np.asarray(rng, np.float64)
        if self.ground_range is None:
            return (rng - self.near_range_m) / self.range_pixel_spacing_m
        rng, t = np.broadcast_arrays(rng, np.asarray(t, np.float64))
        r_near, drdc = self.ground_range.slant_range(np.zeros(rng.shape), t)
        col = (rng - r_near) / drdc
        for _ in range(MAX_ITER):
            r, drdc = self.ground_range.slant_range(col, t)
            step = (rng - r) / drdc
            col = col + step
            if np.all(np.abs(step) < 0.01 * COL_TOL):
                return col
        raise ConvergenceError("ground-range polynomial inversion did not converge",
                               np.flatnonzero(np.abs(step) >= 0.01 * COL_TOL))

    def _doppler_hz(self, rng):
        if self.doppler_centroid is None:
            return np.zeros(np.shape(rng))
        return self.doppler_centroid(2.0 * rng / SPEED_OF_LIGHT)

    # -- ground -> image -------------------------------------------------------------------
    def _kernel_args(self):
        dc = self.doppler_centroid
        dop = ((np.zeros(0), 0.0, 1.0) if dc is None else
               (np.asarray(dc.coefficients, float), float(dc.reference), float(dc.scale)))
        return self.orbit.kernel_arrays(), dop

    def project(self, lon, lat, h, *, use_numba: bool = True):
        """Ground (lon [deg], lat [deg], h [m]) to image (row, col) [px].

        Newton on the azimuth time t of f(t) = V.(T - S) - lambda f_D R / 2 = 0, with
        f'(t) = A.(T - S) - |V|^2 (Doppler-range coupling neglected in f', which only slows
        convergence slightly when a Doppler centroid is given). ``use_numba`` runs the
        per-point kernel of :mod:`range_doppler_kernels`; False the numpy reference.
        """
        x, y, z = geodetic_to_ecef(lon, lat, h)
        if use_numba:
            return self._project_numba(*np.broadcast_arrays(x, y, z))
        tgt = np.stack(np.broadcast_arrays(x, y, z), axis=-1)
        t = np.full(tgt.shape[:-1], self.azimuth_time(0.5 * (self.rows - 1)))
        lo, hi = self.orbit.interval
        dt_tol = ROW_TOL * abs(self.line_interval) * 1e-2
        done = False
        for _ in range(MAX_ITER):
            st = self.orbit.state(np.clip(t, lo, hi), check=False)
            d = tgt - st.position
            rng = np.linalg.norm(d, axis=-1)
            f = np.einsum("...i,...i", st.velocity, d) - 0.5 * self.wavelength_m * \
                self._doppler_hz(rng) * rng
            fp = np.einsum("...i,...i", st.acceleration, d) - \
                np.einsum("...i,...i", st.velocity, st.velocity)
            step = -f / fp
            t = t + step
            if np.all(np.abs(step) < dt_tol):
                done = True
                break
        if not done:
            bad = np.flatnonzero(~(np.abs(step) < dt_tol))
            raise ConvergenceError(f"zero-Doppler time did not converge for {bad.size} points",
                                   bad)
        self.orbit.check_times(t, "zero-Doppler time of a ground point")
        st = self.orbit.state(t)
        rng = np.linalg.norm(tgt - st.position, axis=-1)
        return self.row_of_time(t), self.col_of_range(rng, t)

    def _project_numba(self, x, y, z):
        from saropt.sensors.range_doppler_kernels import zero_doppler_kernel

        (times, mid, half, pc, vc, order, single), (dc, dref, dscale) = self._kernel_args()
        lo, hi = self.orbit.interval
        shape = x.shape
        t, rng = zero_doppler_kernel(
            np.ascontiguousarray(x, float).ravel(), np.ascontiguousarray(y, float).ravel(),
            np.ascontiguousarray(z, float).ravel(),
            float(self.azimuth_time(0.5 * (self.rows - 1))), lo, hi, times, mid, half, pc, vc,
            order, single, self.wavelength_m, dc, dref, dscale,
            ROW_TOL * abs(self.line_interval) * 1e-2, MAX_ITER)
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise ConvergenceError(f"zero-Doppler time did not converge for {bad.size} points",
                                   bad)
        self.orbit.check_times(t, "zero-Doppler time of a ground point")
        t, rng = t.reshape(shape), rng.reshape(shape)
        return self.row_of_time(t), self.col_of_range(rng, t)

    # -- image -> ground -------------------------------------------------------------------
    def sensor_state(self, row):
        """Sensor (position [m], velocity [m/s]) in ECEF at rows, each shape row.shape+(3,)."""
        st = self.orbit.state(self.azimuth_time(row))
        return st.position, st.velocity

    def localize(self, row, col, h, *, use_numba: bool = True):
        """Image (row, col) [px] at height h [m] to ground (lon [deg], lat [deg]).

        ``use_numba`` runs the per-point kernel; False the numpy reference.
        """
        x, y, z = self._localize_xyz(row, col, h, use_numba)
        lon, lat, _ = ecef_to_geodetic(x, y, z)
        return lon, lat

    def localize_ecef(self, row, col, h, *, use_numba: bool = True):
        """Image point at height h [m] to ECEF (x, y, z) [m]."""
        return self._localize_xyz(row, col, h, use_numba)

    def _localize_xyz(self, row, col, h, use_numba: bool = True):
        row, col, h = np.broadcast_arrays(np.asarray(row, np.float64),
                                          np.asarray(col, np.float64),
                                          np.asarray(h, np.float64))
        t = self.azimuth_time(row)
        if use_numba:
            return self._localize_numba(t, col, h)
        st = self.orbit.state(t)
        s, v = st.position, st.velocity
        if self.ground_range is None:
            rng = self.slant_range(col)
        else:
            rng = self.ground_range.slant_range(col, t)[0]
        dop = 0.5 * self.wavelength_m * self._doppler_hz(rng) * rng  # = V.(T - S)
        tgt = self._initial_guess(s, v, rng, h)
        h_eff = h.copy()
        for _ in range(MAX_ITER):
            tgt = self._intersect(s, v, rng, dop, h_eff, tgt)
            _, _, h_now = ecef_to_geodetic(tgt[..., 0], tgt[..., 1], tgt[..., 2])
            dh = h - h_now
            if np.all(np.abs(dh) < HEIGHT_TOL_M):
                break
            h_eff = h_eff + dh
        else:
            bad = np.flatnonzero(~(np.abs(dh) < HEIGHT_TOL_M))
            raise LocalizationError(f"height correction did not converge for {bad.size} "
                                    "points", bad)
        side = np.einsum("...i,...i", tgt - s, self._right(s, v))
        wrong = side * (1.0 if self.look_side == "right" else -1.0) <= 0
        if np.any(wrong):
            raise LocalizationError("localization converged on the wrong look side",
                                    np.flatnonzero(wrong))
        return tgt[..., 0], tgt[..., 1], tgt[..., 2]

    def _localize_numba(self, t, col, h):
        from saropt.sensors.range_doppler_kernels import localize_kernel

        self.orbit.check_times(t, "image line time")
        if self.ground_range is None:
            rng = self.slant_range(col)
        else:
            rng = self.ground_range.slant_range(col, t)[0]
        (times, mid, half, pc, vc, order, single), (dc, dref, dscale) = self._kernel_args()
        shape = t.shape
        xyz = localize_kernel(
            np.ascontiguousarray(t).ravel(), np.ascontiguousarray(rng, float).ravel(),
            np.ascontiguousarray(h).ravel(), times, mid, half, pc, vc, order, single,
            self.wavelength_m, dc, dref, dscale, 1.0 if self.look_side == "right" else -1.0,
            HEIGHT_TOL_M, MAX_ITER)
        bad = np.flatnonzero(~np.isfinite(xyz[:, 0]))
        if bad.size:
            raise LocalizationError(f"range-Doppler localization failed for {bad.size} "
                                    "points (no intersection on the look side)", bad)
        return (xyz[:, 0].reshape(shape), xyz[:, 1].reshape(shape), xyz[:, 2].reshape(shape))

    @staticmethod
    def _right(s, v):
        down = -s / np.linalg.norm(s, axis=-1, keepdims=True)
        r = np.cross(down, v)
        return r / np.linalg.norm(r, axis=-1, keepdims=True)

    def _initial_guess(self, s, v, rng, h):
        """A point at range R on the look side, on a sphere of the local Earth radius + h."""
        rs = np.linalg.norm(s, axis=-1)
        down = -s / rs[..., None]
        sign = 1.0 if self.look_side == "right" else -1.0
        side = sign * self._right(s, v)
        earth = WGS84_B + (WGS84_A - WGS84_B) * np.hypot(s[..., 0], s[..., 1]) / rs + h
        # off-nadir angle from the triangle (sensor, Earth centre, target)
        cos_look = np.clip((rs**2 + rng**2 - earth**2) / (2 * rs * rng), -1.0, 1.0)
        sin_look = np.sqrt(1.0 - cos_look**2)
        return s + rng[..., None] * (cos_look[..., None] * down + sin_look[..., None] * side)

    @staticmethod
    def _intersect(s, v, rng, dop, h, tgt):
        """Newton on T for |T-S|^2 = R^2, V.(T-S) = dop, x^2/A^2+y^2/A^2+z^2/B^2 = 1."""
        a2 = (WGS84_A + h) ** 2
        b2 = (WGS84_B + h) ** 2
        for _ in range(MAX_ITER):
            d = tgt - s
            f = np.stack([
                np.einsum("...i,...i", d, d) - rng**2,
                np.einsum("...i,...i", v, d) - dop,
                (tgt[..., 0] ** 2 + tgt[..., 1] ** 2) / a2 + tgt[..., 2] ** 2 / b2 - 1.0,
            ], axis=-1)
            jac = np.stack([
                2.0 * d,
                v,
                np.stack([2 * tgt[..., 0] / a2, 2 * tgt[..., 1] / a2, 2 * tgt[..., 2] / b2],
                         axis=-1),
            ], axis=-2)
            step = np.linalg.solve(jac, -f[..., None])[..., 0]
            tgt = tgt + step
            if np.all(np.linalg.norm(step, axis=-1) < 1e-6):
                return tgt
        bad = np.flatnonzero(~(np.linalg.norm(step, axis=-1) < 1e-6))
        raise LocalizationError(f"range-Doppler intersection did not converge for {bad.size} "
                                "points", bad)

    # -- line of sight ---------------------------------------------------------------------
    def look_geometry(self, row, col, h) -> OrbitGeometry:
        """Sensor state and unit look vector (sensor -> ground point at height h), ECEF.

        The SAR renderer uses it for incidence angle, layover and shadow.
        """
        x, y, z = self._localize_xyz(row, col, h)
        tgt = np.stack([x, y, z], axis=-1)
        t = self.azimuth_time(np.broadcast_to(row, x.shape))
        st = self.orbit.state(t)
        d = tgt - st.position
        rng = np.linalg.norm(d, axis=-1)
        return OrbitGeometry(st.position, st.velocity, d / rng[..., None], rng)

    def incidence_angle(self, row, col, h):
        """Incidence angle [deg] on the ellipsoid normal at the ground point."""
        x, y, z = self._localize_xyz(row, col, h)
        lon, lat, _ = ecef_to_geodetic(x, y, z)
        lo, la = np.radians(lon), np.radians(lat)
        normal = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], -1)
        look = self.look_geometry(row, col, h).look
        return np.degrees(np.arccos(np.clip(-np.einsum("...i,...i", look, normal), -1, 1)))

    def __repr__(self) -> str:
        kind = "ground-range" if self.ground_range is not None else "slant-range"
        return (f"RangeDopplerModel({self.rows}x{self.cols} {kind}, {self.look_side}-looking, "
                f"lambda={self.wavelength_m:.4f} m, {self.orbit!r})")
