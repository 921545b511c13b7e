"""Builders shared by the evaluation tests: a LiDAR-like cloud with two boxes and a gap
(:func:`make_lidar`) and reconstructed-like clouds near it (:func:`make_clouds`)."""

from __future__ import annotations

import numpy as np

#: UTM origin of the synthetic clouds [m] (multiples of the block sizes the tests use)
E0, N0 = 690_000.0, 5_334_000.0
#: the report's keys the blockwise path adds to the whole-cloud one
BLOCK_KEYS = ("blocks",)


def make_lidar(seed=0, size=(240.0, 160.0), spacing=1.0, hole=True):
    """LiDAR-like ground with a slope, two flat-roofed boxes and (``hole``) a gap of 30 m."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(0, size[0], spacing), np.arange(0, size[1], spacing))
    x = x.ravel() + rng.uniform(-0.3, 0.3, x.size) * spacing
    y = y.ravel() + rng.uniform(-0.3, 0.3, y.size) * spacing
    z = 500.0 + 0.02 * x + 0.01 * y
    for x0, y0, w, d, h in ((30, 30, 40, 30, 18.0), (150, 80, 35, 45, 30.0)):
        z[(x > x0) & (x < x0 + w) & (y > y0) & (y < y0 + d)] += h
    z += rng.normal(0, 0.03, z.size)
    keep = ~((x > 90) & (x < 120) & (y > 20) & (y < 50)) if hole else np.ones(x.size, bool)
    return np.column_stack([x[keep] + E0, y[keep] + N0, z[keep]])


def make_clouds(ref, seed=1, n=4000, block=40.0):
    """Reconstructed-like points near the LiDAR (noise, 5 % gross outliers up to 40 m high,
    some far outside), exactly on block borders, a filtered subset and SRTM-like heights."""
    rng = np.random.default_rng(seed)
    pts = ref[rng.integers(0, len(ref), n)] + rng.normal(0, [0.4, 0.4, 0.6], (n, 3))
    out = rng.random(n) < 0.05
    pts[out, 2] += rng.uniform(5.0, 40.0, out.sum())
    # on block borders and corners of a ``block`` lattice (E0, N0 are multiples of it)
    pts[:40, 0] = E0 + block * rng.integers(1, 5, 40)
    pts[20:60, 1] = N0 + block * rng.integers(1, 3, 40)
    pts[60:80, :2] += [400.0, 0.0]  # beyond the LiDAR: outside coverage
    # anywhere over the area and 10 m around it: the coverage test is decided in the hole,
    # at the outer edges and on both sides of block borders
    lo, hi = ref[:, :2].min(axis=0) - 10.0, ref[:, :2].max(axis=0) + 10.0
    pts[80:680, :2] = rng.uniform(lo, hi, (600, 2))
    filtered = pts[rng.random(n) < 0.6]
    srtm_z = pts[:, 2] - 0.5 + rng.normal(0, 2.0, n)
    srtm_z[rng.random(n) < 0.02] = np.nan  # SRTM voids
    return pts, filtered, srtm_z
