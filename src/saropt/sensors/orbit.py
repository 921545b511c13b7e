"""Satellite orbit from ECEF state vectors, interpolated at any time.

An :class:`Orbit` holds state vectors (ECEF position [m] and velocity [m/s], Earth-fixed
frame, e.g. the ``orbitList`` of a Sentinel-1 annotation or ``platform/orbit/stateVec`` of a
TerraSAR-X L1B annotation) at times given in float64 seconds from a stated ``epoch``
(``numpy.datetime64``); datetimes are only converted at the boundary (:func:`to_seconds`,
:func:`to_datetime64`). Float64 seconds keep 1e-9 s (0.15 m of slant range, far below
the 1e-6 line asked of the range-Doppler solver) over +-1e6 s from the epoch.

Two interpolators:

- ``"lagrange"`` (default, ``order=8`` points): position and velocity are each interpolated
  by the Lagrange polynomial through the ``order`` state vectors nearest in time; the
  acceleration is the time derivative of the velocity polynomial. This is the scheme the
  reference check in ``shared/data/PROVENANCE.md`` used (8-point Lagrange of 14 Sentinel-1
  vectors at 10 s spacing) and ESA's Sentinel-1 orbit guidance recommends.
- ``"hermite"`` (``order=4`` points): the Hermite polynomial of degree 2*order-1 that matches
  positions and velocities at the nodes; velocity and acceleration are its derivatives, so
  the three quantities are mutually consistent.

- ``"polyfit"`` (``order=5``, the degree): one least-squares polynomial of the given degree
  fitted to all positions and velocities jointly (velocity equations are the derivative of
  the position polynomial, weighted by the ratio of the position and velocity residual
  RMS, estimated from the data). For dense orbits over a few seconds (ICEYE: 81 vectors at
  0.1 s) whose vectors carry sub-millimetre / 1e-5 m/s noise: interpolating the noisy
  velocities makes the zero-Doppler time wiggle by 1e-7 s (0.002 rows of ICEYE), which no
  smooth RPC can follow; the fitted polynomial is smooth and leaves 0.3 mm / 1.3e-5 m/s
  residuals on the ICEYE vectors (measured).

Each polynomial is built once per window of nodes in a centred, scaled time variable
(``u = (t - t_mid) / half_span`` in [-1, 1]), so the Vandermonde systems stay well
conditioned, and evaluated by Horner's scheme for any array of times (vectorised).

Reference: ESA, "Sentinel-1 Product Definition" (S1-RS-MDA-52-7440), orbit state vectors;
Schubert et al. (2015), "Sentinel-1A product geolocation accuracy", Remote Sens. 7(7).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from saropt.errors import InputError, OutsideValidityError

log = logging.getLogger(__name__)

#: default number of state vectors in the Lagrange window [-]
LAGRANGE_ORDER = 8
#: default number of state vectors in the Hermite window [-]
HERMITE_ORDER = 4
#: Earth rotation rate [rad/s] (WGS84)
EARTH_ROTATION_RAD_S = 7.2921151467e-5
#: Earth's gravitational constant GM [m^3/s^2] (WGS84)
GM_EARTH = 3.986004418e14
#: default degree of the least-squares "polyfit" orbit [-]
POLYFIT_DEGREE = 5
#: tolerance on the end of the covered interval [s]; 1 us is 7 mm of along-track motion
COVERAGE_SLACK_S = 1e-6
_NS_PER_S = 1_000_000_000


def to_seconds(times, epoch) -> np.ndarray:
    """Datetimes (``numpy.datetime64`` or ISO strings) to float64 seconds from ``epoch``.

    Works in integer nanoseconds first, so no precision is lost before the subtraction.
    """
    t = np.asarray(times, dtype="datetime64[ns]")
    e = np.datetime64(epoch, "ns")
    return (t - e).astype(np.int64).astype(np.float64) / _NS_PER_S


def to_datetime64(seconds, epoch) -> np.ndarray:
    """Float64 seconds from ``epoch`` back to ``datetime64[ns]`` (rounded to 1 ns)."""
    s = np.asarray(seconds, dtype=np.float64)
    whole = np.floor(s)
    ns = np.round((s - whole) * _NS_PER_S).astype(np.int64) + whole.astype(np.int64) * _NS_PER_S
    return np.datetime64(epoch, "ns") + ns.astype("timedelta64[ns]")


@dataclass(frozen=True)
class OrbitState:
    """Position [m], velocity [m/s] and acceleration [m/s^2], each of shape (..., 3)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class Orbit:
    """Orbit interpolated from ECEF state vectors.

    Parameters
    ----------
    times : (n,) float64 seconds from ``epoch``, strictly increasing.
    positions : (n, 3) ECEF positions [m].
    velocities : (n, 3) ECEF (Earth-fixed) velocities [m/s].
    epoch : numpy.datetime64 (or ISO string) that ``times`` count from.
    method : "lagrange", "hermite" or "polyfit".
    order : number of state vectors per interpolation window (default 8 for Lagrange,
        4 for Hermite); for "polyfit" the polynomial degree (default 5, needing at least
        degree + 1 vectors). Too few state vectors is an :class:`InputError`.
    source : where the vectors came from (a file path), named in error messages.

    Raises
    ------
    InputError
        Too few state vectors, times not strictly increasing, non-finite values or
        physically impossible states (radius below the Earth's).
    """

    def __init__(self, times, positions, velocities, epoch, *, method: str = "lagrange",
                 order: int | None = None, source: str | None = None):
        t = np.asarray(times, dtype=np.float64)
        p = np.asarray(positions, dtype=np.float64)
        v = np.asarray(velocities, dtype=np.float64)
        self.source = source
        if method not in ("lagrange", "hermite", "polyfit"):
            raise InputError(f"orbit interpolation method {method!r}; expected 'lagrange', "
                             "'hermite' or 'polyfit'", path=source, field="method")
        if order is None:
            order = {"lagrange": LAGRANGE_ORDER, "hermite": HERMITE_ORDER,
                     "polyfit": POLYFIT_DEGREE}[method]
        if t.ndim != 1 or p.shape != (t.size, 3) or v.shape != (t.size, 3):
            raise InputError(f"state vectors: times {t.shape}, positions {p.shape}, "
                             f"velocities {v.shape}; expected (n,), (n, 3), (n, 3)",
                             path=source, field="stateVectors")
        if order < 2:
            raise InputError(f"interpolation order {order}; expected at least 2",
                             path=source, field="order")
        need = order + 1 if method == "polyfit" else order
        if t.size < need:
            raise InputError(f"{t.size} state vectors, but the {method} interpolator needs "
                             f"at least {need}", path=source, field="stateVectors")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p)) and np.all(np.isfinite(v))):
            raise InputError("state vectors hold non-finite values", path=source,
                             field="stateVectors")
        if np.any(np.diff(t) <= 0):
            bad = int(np.argmax(np.diff(t) <= 0))
            raise InputError(f"state vector times not strictly increasing at index {bad + 1} "
                             f"({t[bad]!r} s then {t[bad + 1]!r} s)", path=source,
                             field="stateVectors.time")
        radius = np.linalg.norm(p, axis=1)
        if np.any(radius < 6.3e6):
            raise InputError(f"state vector radius {radius.min():.1f} m is below the Earth's "
                             "surface; expected ECEF metres", path=source,
                             field="stateVectors.position")
        self.times = t
        self.positions = p
        self.velocities = v
        self.epoch = np.datetime64(epoch, "ns")
        self.method = method
        self.order = int(order)
        self._build()

    @classmethod
    def from_datetimes(cls, times, positions, velocities, *, epoch=None, **kwargs) -> Orbit:
        """Build from ``datetime64`` times; ``epoch`` defaults to the first state vector."""
        t64 = np.asarray(times, dtype="datetime64[ns]")
        if epoch is None:
            epoch = t64.min() if t64.size else np.datetime64("2000-01-01", "ns")
        return cls(to_seconds(t64, epoch), positions, velocities, epoch, **kwargs)

    # -- construction of the per-window polynomials --------------------------------------
    def _build(self) -> None:
        if self.method == "polyfit":
            self._build_polyfit()
            return
        n, k = self.times.size, self.order
        starts = np.arange(n - k + 1)
        self._starts = starts
        self._mid = np.empty(starts.size)
        self._half = np.empty(starts.size)
        deg = k if self.method == "lagrange" else 2 * k
        self._pos_c = np.empty((starts.size, deg, 3))
        self._vel_c = np.empty((starts.size, deg, 3))
        for w, i0 in enumerate(starts):
            tw = self.times[i0:i0 + k]
            mid = 0.5 * (tw[0] + tw[-1])
            half = 0.5 * (tw[-1] - tw[0])
            u = (tw - mid) / half
            self._mid[w], self._half[w] = mid, half
            if self.method == "lagrange":
                vander = np.vander(u, k, increasing=True)
                self._pos_c[w] = np.linalg.solve(vander, self.positions[i0:i0 + k])
                self._vel_c[w] = np.linalg.solve(vander, self.velocities[i0:i0 + k])
            else:
                powers = np.arange(2 * k)
                vander = u[:, None] ** powers
                dvander = np.zeros_like(vander)
                dvander[:, 1:] = powers[1:] * u[:, None] ** (powers[1:] - 1)
                system = np.vstack([vander, dvander / half])
                rhs = np.vstack([self.positions[i0:i0 + k], self.velocities[i0:i0 + k]])
                pc = np.linalg.solve(system, rhs)
                self._pos_c[w] = pc
                # velocity polynomial = derivative of the position polynomial (in t)
                vc = np.zeros_like(pc)
                vc[:-1] = (powers[1:, None] * pc[1:]) / half
                self._vel_c[w] = vc

    def _build_polyfit(self) -> None:
        t, deg = self.times, self.order
        mid, half = 0.5 * (t[0] + t[-1]), 0.5 * (t[-1] - t[0])
        u = (t - mid) / half
        powers = np.arange(deg + 1)
        vander = u[:, None] ** powers
        dvander = np.zeros_like(vander)
        dvander[:, 1:] = powers[1:] * u[:, None] ** (powers[1:] - 1) / half
        # weighted least squares with the velocity rows weighted by sigma_p / sigma_v,
        # the two variance components estimated from the residuals (3 passes)
        w_v = 1.0
        for _ in range(3):
            coef = np.linalg.lstsq(np.vstack([vander, w_v * dvander]),
                                   np.vstack([self.positions, w_v * self.velocities]),
                                   rcond=None)[0]
            sp = np.sqrt(np.mean((vander @ coef - self.positions) ** 2))
            sv = np.sqrt(np.mean((dvander @ coef - self.velocities) ** 2))
            if sp == 0 or sv == 0:
                break
            w_v = sp / sv
        vc = np.zeros_like(coef)
        vc[:-1] = powers[1:, None] * coef[1:] / half
        self._starts = np.zeros(1, int)
        self._mid, self._half = np.array([mid]), np.array([half])
        self._pos_c, self._vel_c = coef[None], vc[None]
        self.fit_residual_m = float(np.sqrt(np.mean((vander @ coef - self.positions) ** 2)))

    # -- evaluation ------------------------------------------------------------------------
    @property
    def interval(self) -> tuple[float, float]:
        """(first, last) covered time [s from epoch]."""
        return float(self.times[0]), float(self.times[-1])

    def check_times(self, t, what: str = "time") -> np.ndarray:
        """Return ``t`` as float64, raising :class:`OutsideValidityError` outside the orbit."""
        t = np.asarray(t, dtype=np.float64)
        lo, hi = self.interval
        bad = ~((t >= lo - COVERAGE_SLACK_S) & (t <= hi + COVERAGE_SLACK_S))
        if np.any(bad):
            idx = np.flatnonzero(bad)
            raise OutsideValidityError(
                f"{idx.size} {what}(s) outside the orbit's state vectors "
                f"[{lo:.6f}, {hi:.6f}] s from {self.epoch} (e.g. {t.ravel()[idx[0]]:.6f} s)"
                + (f" in {self.source}" if self.source else ""), idx)
        return t

    def _window(self, t: np.ndarray) -> np.ndarray:
        if self.method == "polyfit":
            return np.zeros(np.shape(t), int)
        k = self.order
        i = np.searchsorted(self.times, t) - k // 2
        return np.clip(i, 0, self.times.size - k)

    @staticmethod
    def _horner(coef: np.ndarray, u: np.ndarray, deriv: int) -> np.ndarray:
        """Evaluate sum_j coef[..., j, :] u^j (or its first / second u-derivative)."""
        deg = coef.shape[-2]
        out = np.zeros(u.shape + (3,))
        for j in range(deg - 1, deriv - 1, -1):
            if deriv == 0:
                f = 1.0
            elif deriv == 1:
                f = float(j)
            else:
                f = float(j * (j - 1))
            out = out * u[..., None] + f * coef[..., j, :]
        return out

    def state(self, t, *, check: bool = True) -> OrbitState:
        """Position, velocity and acceleration at times ``t`` [s from epoch], any shape."""
        t = self.check_times(t) if check else np.asarray(t, dtype=np.float64)
        w = self._window(t)
        half = self._half[w]
        u = (t - self._mid[w]) / half
        pc, vc = self._pos_c[w], self._vel_c[w]
        pos = self._horner(pc, u, 0)
        vel = self._horner(vc, u, 0)
        acc = self._horner(vc, u, 1) / half[..., None]
        return OrbitState(pos, vel, acc)

    def kernel_arrays(self) -> tuple:
        """(times, mid, half, pos_coef, vel_coef, order, single_window) for numba kernels."""
        return (self.times, self._mid, self._half, np.ascontiguousarray(self._pos_c),
                np.ascontiguousarray(self._vel_c), self.order, self.method == "polyfit")

    def position(self, t) -> np.ndarray:
        """ECEF position [m], shape t.shape + (3,)."""
        return self.state(t).position

    def velocity(self, t) -> np.ndarray:
        """ECEF velocity [m/s], shape t.shape + (3,)."""
        return self.state(t).velocity

    def acceleration(self, t) -> np.ndarray:
        """ECEF acceleration [m/s^2], shape t.shape + (3,)."""
        return self.state(t).acceleration

    def datetimes(self) -> np.ndarray:
        """State vector times as ``datetime64[ns]``."""
        return to_datetime64(self.times, self.epoch)

    def __repr__(self) -> str:
        lo, hi = self.interval
        return (f"Orbit({self.times.size} vectors, {self.method} order {self.order}, "
                f"[{lo:.3f}, {hi:.3f}] s from {self.epoch})")


def circular_orbit_states(times, *, altitude_m: float, inclination_deg: float,
                          raan_deg: float, arg_latitude0_deg: float,
                          radius_m: float = 6378137.0):
    """ECEF state vectors of a circular Keplerian orbit (no perturbations), for synthetic scenes.

    The orbit is circular in an inertial frame that coincides with ECEF at t = 0 and in
    which the Earth turns at :data:`EARTH_ROTATION_RAD_S`; ECEF velocity includes the
    -omega x r term, so the states look like a real product's "Earth Fixed" vectors.

    Parameters
    ----------
    times : (n,) seconds from the orbit epoch.
    altitude_m : height of the circle above ``radius_m`` [m] (TerraSAR-X: about 514 km).
    inclination_deg : orbit inclination [deg] (TerraSAR-X: 97.44, sun-synchronous).
    raan_deg : right ascension of the ascending node at t = 0 [deg], i.e. its ECEF longitude.
    arg_latitude0_deg : argument of latitude at t = 0 [deg] (0 = ascending node).

    Returns
    -------
    positions, velocities : (n, 3) arrays [m], [m/s].
    """
    t = np.asarray(times, dtype=np.float64)
    r = radius_m + altitude_m
    n = np.sqrt(GM_EARTH / r**3)
    u = np.radians(arg_latitude0_deg) + n * t
    inc, raan = np.radians(inclination_deg), np.radians(raan_deg)
    p_orb = np.stack([np.cos(u), np.sin(u), np.zeros_like(u)], -1) * r
    v_orb = np.stack([-np.sin(u), np.cos(u), np.zeros_like(u)], -1) * (r * n)
    rot = np.array([[np.cos(raan), -np.sin(raan), 0], [np.sin(raan), np.cos(raan), 0],
                    [0, 0, 1]]) @ np.array([[1, 0, 0], [0, np.cos(inc), -np.sin(inc)],
                                            [0, np.sin(inc), np.cos(inc)]])
    p_eci, v_eci = p_orb @ rot.T, v_orb @ rot.T
    th = EARTH_ROTATION_RAD_S * t
    c, s = np.cos(th), np.sin(th)
    pos = np.stack([c * p_eci[:, 0] + s * p_eci[:, 1], -s * p_eci[:, 0] + c * p_eci[:, 1],
                    p_eci[:, 2]], -1)
    vel = np.stack([c * v_eci[:, 0] + s * v_eci[:, 1], -s * v_eci[:, 0] + c * v_eci[:, 1],
                    v_eci[:, 2]], -1)
    vel = vel - np.cross(np.array([0.0, 0.0, EARTH_ROTATION_RAD_S]), pos)
    return pos, vel
