"""Numba ray-casting kernels against their plain numpy references on a random city DSM."""

from __future__ import annotations

import numpy as np

from saropt.scene import raycast as R

#: hit position of the numba march (skipping, bisection / secant to ~1e-7 of the ray) vs
#: the plain half-cell march with bisection [cells / m]
HIT_TOL = 1e-3


def _dsm():
    rng = np.random.default_rng(4)
    dsm = np.full((120, 140), 100.0, np.float32)
    for _ in range(25):
        i, j = rng.integers(0, 110), rng.integers(0, 130)
        dsm[i:i + rng.integers(3, 12), j:j + rng.integers(3, 12)] += rng.uniform(3, 40)
    return dsm


def test_bilinear_matches_numpy():
    dsm = _dsm()
    rng = np.random.default_rng(0)
    i, j = rng.uniform(-2, 122, 200), rng.uniform(-2, 142, 200)
    ref = R.bilinear_numpy(dsm, i, j)
    got = np.array([R.bilinear(dsm, a, b) for a, b in zip(i, j)])
    assert np.allclose(got, ref, atol=1e-4)


def test_first_hit_matches_the_plain_march():
    dsm = _dsm()
    zmax = R.local_max_map(dsm)
    rng = np.random.default_rng(1)
    for _ in range(60):
        top = (rng.uniform(10, 110), rng.uniform(10, 130), 145.0)
        bot = (top[0] + rng.uniform(-60, 60), top[1] + rng.uniform(-60, 60), 99.0)
        (ri, rj, rz), rok = R.first_hit_numpy(dsm, top, bot)
        i, j, z, ok = R.first_hit(dsm, zmax, *top, *bot)
        assert ok == rok
        if ok:
            assert abs(i - ri) < HIT_TOL and abs(j - rj) < HIT_TOL and abs(z - rz) < HIT_TOL


def test_occluded_matches_the_step_by_step_reference():
    dsm = _dsm()
    zmax = R.local_max_map(dsm)
    rng = np.random.default_rng(2)
    agree = 0
    for _ in range(200):
        i, j = rng.uniform(0, 119), rng.uniform(0, 139)
        z = R.bilinear_numpy(dsm, i, j) + 0.05
        az, el = rng.uniform(0, 2 * np.pi), rng.uniform(np.radians(20), np.radians(70))
        di, dj, rise = R.march_direction((np.sin(az) * np.cos(el), np.cos(az) * np.cos(el),
                                          np.sin(el)), 0.5)
        ref = R.occluded_numpy(dsm, i, j, z, di, dj, rise, float(dsm.max()) + 1.0, 0.2)
        got = R.occluded(dsm, zmax, i, j, z, di, dj, rise, float(dsm.max()) + 1.0, 0.2)
        agree += ref == got
    assert agree == 200
