"""Rigorous pushbroom (line scanner) sensor model: collinearity with time-dependent exterior
orientation (paper Eq. 8; Poli 2005; Kratky 1989).

Each image row is exposed at its own time ``t = (row - row0) * line_interval_s`` [s]. At that
time the camera centre is ``S(t)`` (a polynomial in t, ECEF metres) and the camera-to-ECEF
rotation is ``R(t) = R0 @ rot(theta(t))`` with ``theta(t)`` a rotation-vector polynomial
[rad] in the camera frame (Rodrigues). The camera frame is x along-track (the direction in
which rows advance on the ground), z the boresight (towards the ground), y = z cross x.
The linear array lies along y; column ``col`` looks along

    d_cam = (0, -(col - col0) * ifov, 1)              (columns increase towards -y)

so that, with rows advancing along-track, columns increase to the right of the image as a
map-like display shows it. Collinearity (Eq. 8):

    R(t)^T (X - S(t)) = lambda * d_cam(col),    i.e.  x_cam(t) = 0  and  col from y/z.

``project`` solves x_cam(t) = 0 for t by Newton's method (derivative by a central
difference); ``localize`` intersects the ray with the ellipsoid raised by h and corrects
until the geodetic height is h. Both are vectorised with broadcasting.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from saropt.errors import ConvergenceError, InputError, LocalizationError
from saropt.geodesy import WGS84_A, WGS84_B, ecef_to_geodetic, geodetic_to_ecef
from saropt.sensors.base import SensorModel

log = logging.getLogger(__name__)

#: Newton tolerance of the exposure time in project [s]; 1e-9 s is ~7 um along-track
TIME_TOL_S = 1e-9
#: time step of the central difference in project [s]
TIME_DIFF_S = 1e-3
#: iterations of project / localize before giving up [-]
MAX_ITER = 30
#: geodetic-height accuracy of localize [m]
HEIGHT_TOL_M = 1e-5


def _polyval_t(coeffs: np.ndarray, t: np.ndarray) -> np.ndarray:
    """sum_k coeffs[k] * t**k for coeffs (K, 3) and t (...) -> (..., 3)."""
    out = np.zeros(t.shape + (3,))
    for c in coeffs[::-1]:
        out = out * t[..., None] + c
    return out


def rodrigues(theta: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of rotation vectors theta (..., 3) [rad]."""
    theta = np.asarray(theta, dtype=np.float64)
    ang = np.linalg.norm(theta, axis=-1)
    small = ang < 1e-12
    safe = np.where(small, 1.0, ang)
    k = theta / safe[..., None]
    kx, ky, kz = k[..., 0], k[..., 1], k[..., 2]
    zero = np.zeros_like(kx)
    K = np.stack([np.stack([zero, -kz, ky], -1), np.stack([kz, zero, -kx], -1),
                  np.stack([-ky, kx, zero], -1)], -2)
    s = np.where(small, 0.0, np.sin(ang))[..., None, None]
    c = np.where(small, 0.0, 1.0 - np.cos(ang))[..., None, None]
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + s * K + c * (K @ K)


class PushbroomModel(SensorModel):
    """Pushbroom camera with polynomial position and attitude (paper Eq. 8).

    Parameters
    ----------
    position_coeffs : (K, 3) ECEF position polynomial [m, m/s, m/s^2, ...] in t [s].
    attitude_coeffs : (M, 3) rotation-vector polynomial [rad, rad/s, ...] in t [s], applied
        in the camera frame after ``r0``.
    r0 : (3, 3) camera-to-ECEF rotation at t = 0 (columns: camera x, y, z in ECEF).
    line_interval_s : exposure time step between rows [s].
    row0, col0 : row exposed at t = 0 and column on the boresight [px].
    ifov_rad : angular pixel pitch across-track (pixel pitch / focal length) [rad].
    shape : (rows, cols) of the image.
    height_range : (h_min, h_max) [m] the model is meant for, or None.
    """

    shape: tuple[int, int]  # always known (SensorModel allows None)

    def __init__(self, *, position_coeffs, attitude_coeffs, r0, line_interval_s: float,
                 row0: float, col0: float, ifov_rad: float, shape, height_range=None):
        self.position_coeffs = np.atleast_2d(np.asarray(position_coeffs, dtype=np.float64))
        self.attitude_coeffs = np.atleast_2d(np.asarray(attitude_coeffs, dtype=np.float64))
        self.r0 = np.asarray(r0, dtype=np.float64)
        if self.position_coeffs.shape[1] != 3 or self.attitude_coeffs.shape[1] != 3:
            raise InputError("position / attitude coefficients must have shape (K, 3)",
                             field="position_coeffs")
        if self.r0.shape != (3, 3) or not np.allclose(self.r0.T @ self.r0, np.eye(3), atol=1e-9):
            raise InputError("r0 must be a 3x3 rotation matrix", field="r0")
        for name, val in (("line_interval_s", line_interval_s), ("ifov_rad", ifov_rad)):
            if not np.isfinite(val) or val == 0:
                raise InputError(f"{name} = {val!r}; expected a finite non-zero number",
                                 field=name)
        self.line_interval_s = float(line_interval_s)
        self.row0, self.col0 = float(row0), float(col0)
        self.ifov_rad = float(ifov_rad)
        self.shape = (int(shape[0]), int(shape[1]))
        self.height_range = (None if height_range is None  # type: ignore[assignment]  # a (min, max) pair
                             else tuple(map(float, height_range)))

    # ------------------------------------------------------------------ exterior orientation
    def time_of_row(self, row) -> np.ndarray:
        """Exposure time [s] of rows [px]."""
        return (np.asarray(row, np.float64) - self.row0) * self.line_interval_s

    def position(self, t) -> np.ndarray:
        """Camera centre S(t) in ECEF [m], shape t.shape + (3,)."""
        return _polyval_t(self.position_coeffs, np.asarray(t, np.float64))

    def rotation(self, t) -> np.ndarray:
        """Camera-to-ECEF rotation R(t), shape t.shape + (3, 3)."""
        theta = _polyval_t(self.attitude_coeffs, np.asarray(t, np.float64))
        return self.r0 @ rodrigues(theta)

    def _cam(self, tgt: np.ndarray, t: np.ndarray) -> np.ndarray:
        d = tgt - self.position(t)
        return np.einsum("...ji,...j->...i", self.rotation(t), d)

    # ------------------------------------------------------------------ ground -> image
    def project(self, lon, lat, h):
        """Ground (lon [deg], lat [deg], h [m]) to image (row, col) [px] (Eq. 8)."""
        x, y, z = geodetic_to_ecef(lon, lat, h)
        tgt = np.stack(np.broadcast_arrays(x, y, z), axis=-1)
        t = np.zeros(tgt.shape[:-1])
        for _ in range(MAX_ITER):
            f0 = self._cam(tgt, t - TIME_DIFF_S)[..., 0]
            f1 = self._cam(tgt, t + TIME_DIFF_S)[..., 0]
            f = self._cam(tgt, t)[..., 0]
            deriv = (f1 - f0) / (2 * TIME_DIFF_S)
            step = -f / deriv
            t = t + step
            if np.all(np.abs(step) < TIME_TOL_S):
                break
        else:
            bad = np.flatnonzero(~(np.abs(step) < TIME_TOL_S))
            raise ConvergenceError(f"pushbroom exposure time did not converge for {bad.size} "
                                   "points", bad)
        q = self._cam(tgt, t)
        row = self.row0 + t / self.line_interval_s
        col = self.col0 - (q[..., 1] / q[..., 2]) / self.ifov_rad
        return row, col

    # ------------------------------------------------------------------ image -> ground
    def look_vector(self, row, col) -> tuple[np.ndarray, np.ndarray]:
        """Camera centre S [m] and unit look direction (ECEF) of image points."""
        row, col = np.broadcast_arrays(np.asarray(row, np.float64), np.asarray(col, np.float64))
        t = self.time_of_row(row)
        d_cam = np.stack([np.zeros(col.shape), -(col - self.col0) * self.ifov_rad,
                          np.ones(col.shape)], -1)
        d = np.einsum("...ij,...j->...i", self.rotation(t), d_cam)
        return self.position(t), d / np.linalg.norm(d, axis=-1, keepdims=True)

    def localize_ecef(self, row, col, h):
        """Image (row, col) [px] at geodetic height h [m] to ECEF (x, y, z) [m]."""
        row, col, h = np.broadcast_arrays(np.asarray(row, np.float64),
                                          np.asarray(col, np.float64),
                                          np.asarray(h, np.float64))
        s, d = self.look_vector(row, col)
        h_eff = h.copy()
        for _ in range(MAX_ITER):
            a2, b2 = (WGS84_A + h_eff) ** 2, (WGS84_B + h_eff) ** 2
            qa = (d[..., 0] ** 2 + d[..., 1] ** 2) / a2 + d[..., 2] ** 2 / b2
            qb = 2 * ((s[..., 0] * d[..., 0] + s[..., 1] * d[..., 1]) / a2 + s[..., 2] * d[..., 2] / b2)
            qc = (s[..., 0] ** 2 + s[..., 1] ** 2) / a2 + s[..., 2] ** 2 / b2 - 1.0
            disc = qb * qb - 4 * qa * qc
            if np.any(disc < 0):
                bad = np.flatnonzero(disc < 0)
                raise LocalizationError(f"{bad.size} rays miss the Earth", bad)
            lam = (-qb - np.sqrt(disc)) / (2 * qa)
            tgt = s + lam[..., None] * d
            _, _, h_now = ecef_to_geodetic(tgt[..., 0], tgt[..., 1], tgt[..., 2])
            dh = h - h_now
            h_eff = h_eff + dh
            if np.all(np.abs(dh) < HEIGHT_TOL_M):
                break
        else:
            bad = np.flatnonzero(~(np.abs(dh) < HEIGHT_TOL_M))
            raise LocalizationError(f"height correction did not converge for {bad.size} points",
                                    bad)
        return tgt[..., 0], tgt[..., 1], tgt[..., 2]

    def localize(self, row, col, h):
        """Image (row, col) [px] at height h [m] to ground (lon [deg], lat [deg])."""
        x, y, z = self.localize_ecef(row, col, h)
        lon, lat, _ = ecef_to_geodetic(x, y, z)
        return lon, lat

    # ------------------------------------------------------------------ (de)serialisation
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters (inverse of :meth:`from_dict`)."""
        return {
            "position_coeffs": self.position_coeffs.tolist(),
            "attitude_coeffs": self.attitude_coeffs.tolist(),
            "r0": self.r0.tolist(), "line_interval_s": self.line_interval_s,
            "row0": self.row0, "col0": self.col0, "ifov_rad": self.ifov_rad,
            "shape": list(self.shape),
            "height_range": None if self.height_range is None else list(self.height_range),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "PushbroomModel":
        return cls(**d)

    def __repr__(self) -> str:
        return (f"PushbroomModel({self.shape[0]}x{self.shape[1]}, line {self.line_interval_s:.3e}"
                f" s, ifov {self.ifov_rad:.3e} rad)")
