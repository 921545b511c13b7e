"""Orthoimages: an image resampled onto a north-up UTM grid through its sensor model and a
surface, and the offset between two images by phase correlation.

:func:`orthorectify` localizes nothing: each grid cell centre (easting, northing) with the
surface height there is projected into the image (``model.project``, the one sensor
interface) and the image is sampled bilinearly there, as ``gdalwarp -rpc -to RPC_DEM=``
does. :func:`phase_correlation_shift` measures the shift between two images of the same
grid (the cross-power spectrum's peak, refined by an upsampled DFT around it, Guizar-Sicairos
et al., Opt. Lett. 33 (2008)).
"""

from __future__ import annotations

import numpy as np
import pyproj

from saropt.errors import InputError

#: upsampling of the phase-correlation peak refinement (1/100 px) [-]
PHASE_UPSAMPLE = 100
#: the window (the same in both images) pulls a single estimate towards zero (1.3 px
#: measured as 1.2 with a Hann window); at zero shift it is unbiased, so the moving image is
#: shifted back by the estimate and the rest measured again, until it is below this [px]
PHASE_RESIDUAL_PX = 0.005
#: at most this many such rounds [-]
PHASE_ROUNDS = 8


def cell_centres(transform, shape) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) easting, northing [m] of the cell centres of a north-up grid (GDAL
    geotransform (x_left, res, 0, y_top, 0, -res))."""
    x0, dx, _, y0, _, dy = (float(v) for v in transform)
    rows, cols = (int(v) for v in shape)
    x = x0 + (np.arange(cols) + 0.5) * dx
    y = y0 + (np.arange(rows) + 0.5) * dy
    return np.meshgrid(x, y)


def grid_lonlat(transform, shape, epsg: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) longitude, latitude [deg] of the cell centres of a grid in ``epsg``."""
    x, y = cell_centres(transform, shape)
    t = pyproj.Transformer.from_crs(int(epsg), 4326, always_xy=True)
    lon, lat = t.transform(x, y)
    return np.asarray(lon), np.asarray(lat)


def bilinear(image: np.ndarray, row: np.ndarray, col: np.ndarray) -> np.ndarray:
    """Image values at fractional (row, col) (pixel centres at integers), NaN outside the
    pixel centres' hull or where a neighbour is NaN."""
    img = np.asarray(image, dtype=np.float64)
    r, c = np.asarray(row, dtype=np.float64), np.asarray(col, dtype=np.float64)
    out = np.full(r.shape, np.nan)
    ok = np.isfinite(r) & np.isfinite(c) & (r >= 0) & (c >= 0) & \
        (r <= img.shape[0] - 1) & (c <= img.shape[1] - 1)
    r0 = np.minimum(np.floor(r[ok]).astype(np.int64), img.shape[0] - 2)
    c0 = np.minimum(np.floor(c[ok]).astype(np.int64), img.shape[1] - 2)
    fr, fc = r[ok] - r0, c[ok] - c0
    out[ok] = ((1 - fr) * (1 - fc) * img[r0, c0] + (1 - fr) * fc * img[r0, c0 + 1]
               + fr * (1 - fc) * img[r0 + 1, c0] + fr * fc * img[r0 + 1, c0 + 1])
    return out


def orthorectify(model, image: np.ndarray, lon: np.ndarray, lat: np.ndarray,
                 height: np.ndarray) -> np.ndarray:
    """The image on a ground grid: (rows, cols) float64, NaN where the height is NaN or the
    cell projects outside the image.

    model : any sensor model (``project(lon, lat, h) -> (row, col)``) of ``image``.
    lon, lat [deg], height [m, ellipsoidal] : (rows, cols) of the grid's cell centres.
    """
    h = np.asarray(height, dtype=np.float64)
    ok = np.isfinite(h)
    row = np.full(h.shape, np.nan)
    col = np.full(h.shape, np.nan)
    if ok.any():
        r, c = model.project(lon[ok], lat[ok], h[ok])
        row[ok], col[ok] = r, c
    return bilinear(image, row, col)


def _upsampled_dft(spec: np.ndarray, centre_row: float, centre_col: float, size: int,
                   upsample: int) -> np.ndarray:
    """Inverse DFT of ``spec`` on a size x size grid of step 1/upsample px around a point."""
    rows, cols = spec.shape
    kr = np.fft.ifftshift(np.arange(rows)) - rows // 2
    kc = np.fft.ifftshift(np.arange(cols)) - cols // 2
    tr = centre_row + (np.arange(size) - size // 2) / upsample
    tc = centre_col + (np.arange(size) - size // 2) / upsample
    er = np.exp(2j * np.pi * np.outer(tr, kr) / rows)
    ec = np.exp(2j * np.pi * np.outer(kc, tc) / cols)
    return er @ spec @ ec


def phase_correlation_shift(moving: np.ndarray, reference: np.ndarray, *,
                            upsample: int = PHASE_UPSAMPLE) -> tuple[float, float, float]:
    """(drow, dcol, peak) such that ``moving`` ~ ``reference`` shifted by (drow, dcol) [px]
    (a feature at reference[r, c] appears at moving[r + drow, c + dcol]); peak: the
    normalised correlation peak (1: identical up to the shift). NaNs are replaced by the
    image mean; a Hann window tapers the borders, and the estimate is refined by shifting
    ``moving`` back (cubic splines) and measuring again (:data:`PHASE_RESIDUAL_PX`).
    """
    a, b = np.asarray(moving, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 2 or min(a.shape) < 8:
        raise InputError(f"expected two 2-D images of one shape (>= 8 px), got {a.shape}, "
                         f"{b.shape}", field="image")
    from scipy.ndimage import shift as spline_shift

    ims = []
    for im in (a, b):
        m = np.isfinite(im)
        if not m.any():
            raise InputError("an image has no finite value", field="image")
        ims.append(np.where(m, im, im[m].mean()))
    total_r = total_c = 0.0
    peak = 0.0
    for _ in range(PHASE_ROUNDS):
        moved = spline_shift(ims[0], (-total_r, -total_c), order=3, mode="nearest")
        dr, dc, peak = _phase_peak(moved, ims[1], upsample)
        total_r, total_c = total_r + dr, total_c + dc
        if max(abs(dr), abs(dc)) < PHASE_RESIDUAL_PX:
            break
    return total_r, total_c, peak


def _phase_peak(a: np.ndarray, b: np.ndarray, upsample: int) -> tuple[float, float, float]:
    """One phase-correlation estimate (Hann-windowed, upsampled peak)."""
    win = np.outer(np.hanning(a.shape[0]), np.hanning(a.shape[1]))
    fa = np.fft.fft2((a - a.mean()) * win)
    fb = np.fft.fft2((b - b.mean()) * win)
    cross = fa * np.conj(fb)
    cross /= np.maximum(np.abs(cross), 1e-30)
    corr = np.real(np.fft.ifft2(cross))
    pr, pc = np.unravel_index(np.argmax(corr), corr.shape)
    rows, cols = corr.shape
    r0 = int(pr - rows if pr > rows // 2 else pr)
    c0 = int(pc - cols if pc > cols // 2 else pc)
    size = 3 * upsample + 1
    up = np.real(_upsampled_dft(cross, r0, c0, size, upsample)) / cross.size
    ur, uc = np.unravel_index(np.argmax(up), up.shape)
    return (float(r0 + (ur - size // 2) / upsample), float(c0 + (uc - size // 2) / upsample),
            float(up[ur, uc]))
