"""Gently undulating bare-earth terrain and multi-scale noise fields (seeded, vectorised).

Terrain = mean height + a slight regional tilt + smooth noise of a given standard deviation,
built by upsampling coarse random grids (cubic) at a few wavelengths: cheap for 10^7 cells.
"""

from __future__ import annotations

import cv2
import numpy as np

#: wavelengths of the terrain undulations [m] and their relative weights
TERRAIN_WAVELENGTHS_M = (1200.0, 500.0, 200.0)
TERRAIN_WEIGHTS = (1.0, 0.5, 0.2)


def smooth_noise(rng: np.random.Generator, shape, wavelength_px: float) -> np.ndarray:
    """Zero-mean, unit-std smooth random field with features of ~wavelength_px pixels."""
    rows, cols = shape
    ny = max(int(np.ceil(rows / wavelength_px)) + 1, 2)
    nx = max(int(np.ceil(cols / wavelength_px)) + 1, 2)
    coarse = rng.standard_normal((ny, nx)).astype(np.float32)
    out: np.ndarray = cv2.resize(coarse, (int(cols), int(rows)), interpolation=cv2.INTER_CUBIC)
    out -= out.mean()  # in place: the same float32 values, one field less in memory
    sd = out.std()
    if sd > 0:
        out /= sd
    return out


def multiscale_noise(rng: np.random.Generator, shape, wavelengths_px, weights) -> np.ndarray:
    """Weighted sum of :func:`smooth_noise` fields, normalised to unit std."""
    acc = np.zeros(shape, np.float32)
    for wl, w in zip(wavelengths_px, weights):
        field = smooth_noise(rng, shape, max(float(wl), 1.5))
        field *= np.float32(w)  # in place: the same float32 products, one field less
        acc += field
        del field
    sd = acc.std()
    if sd > 0:
        acc /= sd
    return acc


def make_terrain(rng: np.random.Generator, shape, posting_m: float, mean_height_m: float,
                 std_m: float, tilt_m_per_km: float) -> np.ndarray:
    """Bare-earth heights [m] (float32, shape) around ``mean_height_m``.

    ``std_m``: standard deviation of the undulations; ``tilt_m_per_km``: regional slope in a
    random direction (Munich's gravel plain falls ~3 m/km to the north).
    """
    rows, cols = shape
    wl = [w / posting_m for w in TERRAIN_WAVELENGTHS_M]
    und = multiscale_noise(rng, shape, wl, TERRAIN_WEIGHTS) * np.float32(std_m)
    az = rng.uniform(0, 2 * np.pi)
    yy = (np.arange(rows, dtype=np.float32) - rows / 2) * posting_m / 1000.0
    xx = (np.arange(cols, dtype=np.float32) - cols / 2) * posting_m / 1000.0
    tilt = tilt_m_per_km * (np.sin(az) * xx[None, :] - np.cos(az) * yy[:, None])
    return (np.float32(mean_height_m) + und + tilt.astype(np.float32)).astype(np.float32)
