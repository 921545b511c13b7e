"""Builders shared by the matching tests: a synthetic camera whose epipolar curves are known
in closed form (:class:`TiltedCamera`) and a 12-bit-like random texture to image with it."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter

from saropt.sensors.base import SensorModel

#: degrees per metre near the equator (a local tangent plane is enough here)
DEG_PER_M = 1.0 / 111_320.0


class TiltedCamera(SensorModel):
    """Image (row, col) of ground (x east, y north) metres seen with parallax
    (x, y) = (col * gsd + px * h + q * h^2, -row * gsd + py * h); q bends the curves."""

    def __init__(self, gsd, px, py, q=0.0, shape=(60, 80), x0=0.0, y0=0.0):
        self.gsd, self.px, self.py, self.q = gsd, px, py, q
        self.shape, self.x0, self.y0 = shape, x0, y0

    def localize(self, row, col, h):
        row, col, h = np.broadcast_arrays(*(np.asarray(v, float) for v in (row, col, h)))
        x = self.x0 + col * self.gsd + self.px * h + self.q * h ** 2
        y = self.y0 - row * self.gsd + self.py * h
        return x * DEG_PER_M, y * DEG_PER_M

    def project(self, lon, lat, h):
        lon, lat, h = np.broadcast_arrays(*(np.asarray(v, float) for v in (lon, lat, h)))
        x, y = lon / DEG_PER_M, lat / DEG_PER_M
        col = (x - self.x0 - self.px * h - self.q * h ** 2) / self.gsd
        row = (self.y0 + self.py * h - y) / self.gsd
        return row, col


def texture(shape, seed, sigma=1.0):
    """Smoothed uniform noise of ``shape`` stretched to 0-4000, uint16 (12-bit-like)."""
    t = gaussian_filter(np.random.default_rng(seed).random(shape), sigma)
    return ((t - t.min()) / np.ptp(t) * 4000).astype(np.uint16)   # 12-bit-like
