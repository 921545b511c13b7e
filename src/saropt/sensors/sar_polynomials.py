"""Polynomials of SAR annotations: Doppler centroid and ground-to-slant range (GRD).

Used by :class:`saropt.sensors.range_doppler.RangeDopplerModel` (and importable from
there): a 1-D polynomial with reference and scale, and the azimuth-dependent
ground-range -> slant-range conversion of ground-range products (Sentinel-1
``coordinateConversionList``, ICEYE ``GRSR_COEFFICIENTS``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Polynomial1D:
    """p(x) = sum_i coefficients[i] * ((x - reference) / scale) ** i."""

    coefficients: tuple[float, ...]
    reference: float = 0.0
    scale: float = 1.0

    def __call__(self, x):
        u = (np.asarray(x, dtype=np.float64) - self.reference) / self.scale
        out = np.zeros_like(u)
        for c in self.coefficients[::-1]:
            out = out * u + c
        return out

    def derivative(self, x):
        """dp/dx at x."""
        u = (np.asarray(x, dtype=np.float64) - self.reference) / self.scale
        out = np.zeros_like(u)
        coef = self.coefficients
        for i in range(len(coef) - 1, 0, -1):
            out = out * u + i * coef[i]
        return out / self.scale


@dataclass(frozen=True)
class GroundRangeConversion:
    """Ground-range -> slant-range polynomials of a ground-range (GRD) product.

    slant_range [m] = grsr[k](g), g = ground_range_origin_m + col * ground_range_spacing_m;
    with several polynomials (Sentinel-1 ``coordinateConversionList``), the slant range is
    interpolated linearly in azimuth time between the two nearest ``times`` (clamped).

    Parameters
    ----------
    times : (k,) azimuth times [s from the orbit epoch] of the polynomials, increasing.
    grsr : k polynomials of ground range [m] giving slant range [m].
    ground_range_spacing_m : ground-range pixel spacing [m].
    ground_range_origin_m : ground range of column 0 [m] (0 for Sentinel-1 and ICEYE).
    """

    times: tuple[float, ...]
    grsr: tuple[Polynomial1D, ...]
    ground_range_spacing_m: float
    ground_range_origin_m: float = 0.0

    def _weights(self, t):
        tt = np.asarray(self.times)
        t = np.asarray(t, dtype=np.float64)
        if tt.size == 1:
            return np.zeros(t.shape, int), np.zeros(t.shape, int), np.zeros(t.shape)
        j = np.clip(np.searchsorted(tt, t) - 1, 0, tt.size - 2)
        w = np.clip((t - tt[j]) / (tt[j + 1] - tt[j]), 0.0, 1.0)
        return j, j + 1, w

    def slant_range(self, col, t):
        """Slant range [m] (and dR/dcol [m/px]) of columns ``col`` at azimuth times ``t``."""
        g = self.ground_range_origin_m + np.asarray(col, float) * self.ground_range_spacing_m
        j0, j1, w = self._weights(t)
        g, j0, j1, w = np.broadcast_arrays(g, j0, j1, w)
        r0 = np.empty(g.shape)
        r1 = np.empty(g.shape)
        d0 = np.empty(g.shape)
        d1 = np.empty(g.shape)
        for k, poly in enumerate(self.grsr):
            m0, m1 = j0 == k, j1 == k
            r0[m0], d0[m0] = poly(g[m0]), poly.derivative(g[m0])
            r1[m1], d1[m1] = poly(g[m1]), poly.derivative(g[m1])
        rng = (1 - w) * r0 + w * r1
        drdc = ((1 - w) * d0 + w * d1) * self.ground_range_spacing_m
        return rng, drdc
