"""The optical image resampled into the SAR geometry through a surface model (the common
geometry of the automatic registration, :mod:`saropt.adjustment.registration_pair`).

Each SAR pixel p is put on the surface: its ground point at height h is, to well below a
centimetre over the heights of a city, the straight line X(p, h) = A(p) + h B(p) in a
projected CRS (the iso-range circle's curvature over 100 m of height at 600 km of range is
below 1 cm), where A and B come from the SAR model localized at two heights on a grid of
``step_px`` pixels and interpolated between (smooth in p). The height is the fixed point of
h = S(X(p, h)) on the surface grid S (the LiDAR's highest point per cell, or the DEM
resampled), from the mean height; a pixel whose height does not settle (a facade's layover:
the surface rises along the ray faster than the ray) is marked. The ground point is then
projected into the optical image with the optical model, and the optical grey values are
sampled there (bilinear).

Where the surface model describes what both sensors see (no layover, no shadow, nothing
hiding the point from the optical sensor: :mod:`saropt.adjustment.ground_mask`), a SAR pixel
and its resampled optical pixel show one ground point, up to the optical model's bias: the
registration measures that bias.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from pyproj import Transformer

from saropt.epipolar import projection_kwargs
from saropt.errors import InputError
from saropt.streaming.readers import is_reader

#: SAR pixels between the localized posts of the line maps A, B [px]
MAP_STEP_PX = 8
#: rounds of the height fixed point at most, and the change that counts as settled [m]
HEIGHT_ROUNDS = 12
HEIGHT_TOL_M = 0.25
#: optical pixels read beyond the maps' reach (bilinear neighbours and rounding) [px]
READ_MARGIN_PX = 2
#: cell of a DEM resampled to a grid in the projected CRS [m], and its margin around the
#: footprint it is made for (a SAR pixel's ground moves about 2.4 m per m of height at 23 deg
#: incidence) [m]
DEM_CELL_M = 5.0
DEM_MARGIN_M = 300.0


@dataclass(frozen=True)
class HeightGrid:
    """Heights [m] on a north-up grid in a projected CRS: ``grid`` (rows south from ``y1``,
    columns east from ``x0``, cells of ``cell_m``), NaN where unknown."""

    grid: np.ndarray
    x0: float
    y1: float
    cell_m: float
    crs: object

    def __call__(self, x, y, *, nearest: bool = True):
        """Heights at (x, y): the cell's (``nearest``) or bilinear between cell centres;
        NaN outside."""
        u = (np.asarray(x, np.float64) - self.x0) / self.cell_m
        v = (self.y1 - np.asarray(y, np.float64)) / self.cell_m
        if not nearest:
            u, v = u - 0.5, v - 0.5
            m = cv2.remap(self.grid.astype(np.float32), u.astype(np.float32),
                          v.astype(np.float32), cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
            return m.astype(np.float64)
        c, r = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
        inside = (r >= 0) & (r < self.grid.shape[0]) & (c >= 0) & (c < self.grid.shape[1])
        out = np.full(np.shape(u), np.nan)
        out[inside] = self.grid[r[inside], c[inside]]
        return out


def utm_crs(lon: float, lat: float) -> str:
    """The WGS 84 / UTM zone of a point, as an EPSG string."""
    zone = int((lon + 180.0) // 6.0) % 60 + 1
    return f"EPSG:{(32600 if lat >= 0 else 32700) + zone}"


def dem_grid(dem_fn, lon, lat, crs, *, cell_m: float = DEM_CELL_M,
             margin_m: float = DEM_MARGIN_M) -> HeightGrid:
    """A DEM (lon, lat -> height) resampled to a :class:`HeightGrid` over the points
    (lon, lat) with a margin of ``margin_m``."""
    to_xy = Transformer.from_crs(4326, crs, always_xy=True)
    x, y = to_xy.transform(np.ravel(lon), np.ravel(lat))
    x0, x1 = float(np.nanmin(x)) - margin_m, float(np.nanmax(x)) + margin_m
    y0, y1 = float(np.nanmin(y)) - margin_m, float(np.nanmax(y)) + margin_m
    gx = x0 + (np.arange(int((x1 - x0) / cell_m) + 1) + 0.5) * cell_m
    gy = y1 - (np.arange(int((y1 - y0) / cell_m) + 1) + 0.5) * cell_m
    xx, yy = np.meshgrid(gx, gy)
    glon, glat = Transformer.from_crs(crs, 4326, always_xy=True).transform(xx, yy)
    return HeightGrid(np.asarray(dem_fn(glon, glat), np.float64), x0, y1, cell_m, crs)


@dataclass(frozen=True)
class SarGround:
    """Every SAR pixel on the surface: ``height`` [m] (NaN off the surface), ``x``, ``y``
    its ground point [m] in ``crs``, ``bx``, ``by`` the ground point's displacement per
    metre of height, ``settled`` (the height converged), and ``opt_row``, ``opt_col`` where
    the optical model sees the ground point [px]; (H, W) arrays."""

    height: np.ndarray
    x: np.ndarray
    y: np.ndarray
    bx: np.ndarray
    by: np.ndarray
    settled: np.ndarray
    opt_row: np.ndarray
    opt_col: np.ndarray
    crs: object


def _upsample(posts, pr, pc, h, w):
    """Bilinear interpolation of values on the post grid (pr x pc) to every pixel."""
    ir = np.interp(np.arange(h), pr, np.arange(pr.size))
    ic = np.interp(np.arange(w), pc, np.arange(pc.size))
    r0 = np.clip(ir.astype(int), 0, max(pr.size - 2, 0))
    c0 = np.clip(ic.astype(int), 0, max(pc.size - 2, 0))
    r1, c1 = np.minimum(r0 + 1, pr.size - 1), np.minimum(c0 + 1, pc.size - 1)
    fr, fc = (ir - r0)[:, None], (ic - c0)[None, :]
    p = posts
    return ((1 - fr) * ((1 - fc) * p[np.ix_(r0, c0)] + fc * p[np.ix_(r0, c1)])
            + fr * ((1 - fc) * p[np.ix_(r1, c0)] + fc * p[np.ix_(r1, c1)]))


def sar_ground(sar_model, opt_model, shape, surface: HeightGrid, h0: float, *,
               step_px: int = MAP_STEP_PX, source=None) -> SarGround:
    """:class:`SarGround` of a SAR image of ``shape`` (rows, cols) on ``surface`` (read from
    the file ``source``, named in the error when it holds no height under the image)."""
    h, w = (int(v) for v in shape)
    pr = np.unique(np.r_[np.arange(0, h, step_px), h - 1]).astype(np.float64)
    pc = np.unique(np.r_[np.arange(0, w, step_px), w - 1]).astype(np.float64)
    rr, cc = np.meshgrid(pr, pc, indexing="ij")
    to_xy = Transformer.from_crs(4326, surface.crs, always_xy=True)
    kw = projection_kwargs(sar_model.localize, True)
    lo, hi = float(h0) - 50.0, float(h0) + 50.0
    xa, ya = to_xy.transform(*sar_model.localize(rr, cc, np.full(rr.shape, lo), **kw))
    xb, yb = to_xy.transform(*sar_model.localize(rr, cc, np.full(rr.shape, hi), **kw))
    bx = (np.asarray(xb) - np.asarray(xa)) / (hi - lo)
    by = (np.asarray(yb) - np.asarray(ya)) / (hi - lo)
    ax, ay = np.asarray(xa) - lo * bx, np.asarray(ya) - lo * by
    ax, ay, bx, by = (_upsample(a, pr, pc, h, w) for a in (ax, ay, bx, by))
    z = np.full((h, w), float(h0))
    settled = np.zeros((h, w), bool)
    for _ in range(HEIGHT_ROUNDS):
        new = surface(ax + z * bx, ay + z * by, nearest=False)
        settled = np.abs(new - z) < HEIGHT_TOL_M
        z = np.where(np.isfinite(new), new, z)
        if settled.all():
            break
    x, y = ax + z * bx, ay + z * by
    z = np.where(np.isfinite(surface(x, y, nearest=False)), z, np.nan)
    if not np.any(np.isfinite(z)):
        raise InputError("no height under the SAR image (the file covers another place, or "
                         "holds voids only there)", path=source)
    lon, lat = Transformer.from_crs(surface.crs, 4326, always_xy=True).transform(x, y)
    fin = np.isfinite(z)
    orow, ocol = opt_model.project(np.asarray(lon), np.asarray(lat), np.where(fin, z, h0),
                                   **projection_kwargs(opt_model.project, True))
    orow = np.where(fin, orow, np.nan)
    ocol = np.where(fin, ocol, np.nan)
    return SarGround(z, x, y, bx, by, settled & fin, orow, ocol, surface.crs)


def resample_optical(opt_image, opt_row, opt_col) -> np.ndarray:
    """The optical image sampled at (``opt_row``, ``opt_col``) (bilinear): float32, NaN
    outside the image and where the maps are NaN.

    ``opt_image``: a 2-D array or a reader (``read(r0, r1, c0, c1)``, ``shape``); only the
    maps' bounding box is read."""
    qr = np.asarray(opt_row, np.float64)
    qc = np.asarray(opt_col, np.float64)
    shape = opt_image.shape if is_reader(opt_image) else np.shape(opt_image)
    fin = np.isfinite(qr) & np.isfinite(qc)
    inside = fin & (qr >= 0) & (qr <= shape[0] - 1) & (qc >= 0) & (qc <= shape[1] - 1)
    out = np.full(qr.shape, np.nan, np.float32)
    if not inside.any():
        return out
    r0 = max(int(np.floor(qr[inside].min())) - READ_MARGIN_PX, 0)
    r1 = min(int(np.ceil(qr[inside].max())) + READ_MARGIN_PX + 1, shape[0])
    c0 = max(int(np.floor(qc[inside].min())) - READ_MARGIN_PX, 0)
    c1 = min(int(np.ceil(qc[inside].max())) + READ_MARGIN_PX + 1, shape[1])
    window = (opt_image(r0, r1, c0, c1) if is_reader(opt_image)
              else np.asarray(opt_image)[r0:r1, c0:c1])
    window = np.asarray(window, np.float32)
    mx = np.where(inside, qc - c0, -1).astype(np.float32)
    my = np.where(inside, qr - r0, -1).astype(np.float32)
    sampled = cv2.remap(window, mx, my, interpolation=cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    out[inside] = sampled[inside]
    return out
