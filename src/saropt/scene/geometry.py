"""Acquisition geometry of the synthetic study areas (paper Table 1) and fast local mappings.

- :class:`GridSpec`: the UTM grid of the scene DSM; fractional grid coordinates (i, j) are
  (row, col) of cell centres, i increasing southwards, j eastwards.
- :func:`build_sar_model`: a TerraSAR-X-like zero-Doppler range-Doppler model (circular
  Keplerian orbit with Earth rotation, ~514 km, 97.44 deg, right-looking) whose image covers
  the DSM, with the scene centre at the requested off-nadir angle.
- :func:`build_pushbroom_model`: a WorldView-2-like pushbroom camera (~770 km, 97.2 deg,
  descending) viewing the scene centre at the requested off-nadir angle and look azimuth
  (direction from the satellite's nadir towards the scene, clockwise from north).
- :class:`LocalPolynomial`: a cubic polynomial fitted to a rigorous model over the scene
  box, e.g. (i, j, h) -> (row, col). The renderers project millions of cells through it; its
  fit residual (checked on an independent grid, :data:`LOCAL_POLY_MAX_ERR_PX`) is what
  makes the rendered images agree with the rigorous models.
- :func:`sun_position`: solar azimuth / elevation (NOAA's low-precision algorithm, ~0.1 deg).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numba import njit

from saropt.errors import ConfigError
from saropt.geodesy import (
    ecef_to_geodetic,
    enu_basis,
    geodetic_to_ecef,
    lonlat_to_utm,
    utm_to_lonlat,
)

log = logging.getLogger(__name__)

#: largest accepted fit residual of a local polynomial on its check grid [px]
LOCAL_POLY_MAX_ERR_PX = 2e-3
#: WorldView-2 orbit inclination [deg]
WV2_INCLINATION_DEG = 97.2
#: TerraSAR-X orbit inclination [deg]
TSX_INCLINATION_DEG = 97.44
#: speed of light [m/s]
_C = 299792458.0


@dataclass(frozen=True)
class GridSpec:
    """A north-up UTM raster: edges of the top-left cell and a square posting.

    Attributes
    ----------
    east0, north0 : easting of the left edge and northing of the top edge [m].
    posting_m : cell size [m].
    shape : (rows, cols).
    epsg : EPSG code of the UTM zone.
    """

    east0: float
    north0: float
    posting_m: float
    shape: tuple[int, int]
    epsg: int

    def ij_to_en(self, i, j):
        """Fractional grid (row i, col j) at cell centres to (easting, northing) [m]."""
        e = self.east0 + (np.asarray(j, float) + 0.5) * self.posting_m
        n = self.north0 - (np.asarray(i, float) + 0.5) * self.posting_m
        return e, n

    def en_to_ij(self, e, n):
        """(easting, northing) [m] to fractional grid (row i, col j)."""
        j = (np.asarray(e, float) - self.east0) / self.posting_m - 0.5
        i = (self.north0 - np.asarray(n, float)) / self.posting_m - 0.5
        return i, j

    def ij_to_lonlat(self, i, j):
        e, n = self.ij_to_en(i, j)
        return utm_to_lonlat(e, n, self.epsg)

    def lonlat_to_ij(self, lon, lat):
        e, n = lonlat_to_utm(lon, lat, self.epsg)
        return self.en_to_ij(e, n)

    @property
    def transform(self):
        """Affine geotransform (rasterio) of the grid."""
        from affine import Affine

        return Affine(self.posting_m, 0.0, self.east0, 0.0, -self.posting_m, self.north0)

    def to_dict(self):
        return {"east0": self.east0, "north0": self.north0, "posting_m": self.posting_m,
                "shape": list(self.shape), "epsg": self.epsg}


# ----------------------------------------------------------------------------- polynomials
def _monomials(u, v, w):
    """The 20 cubic monomials of normalised (u, v, w), stacked on the last axis."""
    return np.stack([np.ones_like(u), u, v, w, u * v, u * w, v * w, u * u, v * v, w * w,
                     u * v * w, u ** 3, u * v * v, u * w * w, u * u * v, v ** 3, v * w * w,
                     u * u * w, v * v * w, w ** 3], axis=-1)


# one signature (issue 19): integer or float32 coordinates convert exactly to float64
@njit("float64(float64[::1], float64[::1], float64[::1], float64, float64, float64)", cache=True)
def poly_eval(c, off, sc, x, y, z):
    """Evaluate a cubic :class:`LocalPolynomial` output (coeffs c (20,)) at one point."""
    u = (x - off[0]) / sc[0]
    v = (y - off[1]) / sc[1]
    w = (z - off[2]) / sc[2]
    return (c[0] + c[1] * u + c[2] * v + c[3] * w + c[4] * u * v + c[5] * u * w + c[6] * v * w
            + c[7] * u * u + c[8] * v * v + c[9] * w * w + c[10] * u * v * w + c[11] * u * u * u
            + c[12] * u * v * v + c[13] * u * w * w + c[14] * u * u * v + c[15] * v * v * v
            + c[16] * v * w * w + c[17] * u * u * w + c[18] * v * v * w + c[19] * w * w * w)


@dataclass(frozen=True)
class LocalPolynomial:
    """Cubic map (x, y, z) -> (a, b) over a box, e.g. DSM (i, j, h) -> image (row, col).

    Attributes
    ----------
    coeffs : (2, 20) coefficients of outputs a and b.
    offset, scale : (3,) normalisation of the inputs.
    max_error : largest residual on the independent check grid (output units).
    """

    coeffs: np.ndarray
    offset: np.ndarray
    scale: np.ndarray
    max_error: float

    def __call__(self, x, y, z):
        x, y, z = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float),
                                      np.asarray(z, float))
        m = _monomials((x - self.offset[0]) / self.scale[0], (y - self.offset[1]) / self.scale[1],
                       (z - self.offset[2]) / self.scale[2])
        return m @ self.coeffs[0], m @ self.coeffs[1]

    @classmethod
    def fit(cls, func, box, *, n: int = 13, nz: int = 7, what: str = "mapping",
            max_error: float = LOCAL_POLY_MAX_ERR_PX) -> "LocalPolynomial":
        """Fit to ``func(x, y, z) -> (a, b)`` over box ((x0, x1), (y0, y1), (z0, z1)).

        The residual is checked on a staggered grid between the fit nodes; above
        ``max_error`` a :class:`ConfigError` names the mapping (the scene box is too large
        for one cubic, which never happens for the few-kilometre scenes of this project).
        """
        (x0, x1), (y0, y1), (z0, z1) = box
        if z1 <= z0:
            z1 = z0 + 1.0
        off = np.array([(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2])
        sc = np.array([max((x1 - x0) / 2, 1e-9), max((y1 - y0) / 2, 1e-9), (z1 - z0) / 2])

        def grid(k, kz, stagger):
            s = 0.5 if stagger else 0.0
            gx = x0 + (np.arange(k) + s) / (k - 1 + 2 * s) * (x1 - x0)
            gy = y0 + (np.arange(k) + s) / (k - 1 + 2 * s) * (y1 - y0)
            gz = z0 + (np.arange(kz) + s) / (kz - 1 + 2 * s) * (z1 - z0)
            return [a.ravel() for a in np.meshgrid(gx, gy, gz, indexing="ij")]

        gx, gy, gz = grid(n, nz, False)
        a, b = func(gx, gy, gz)
        m = _monomials((gx - off[0]) / sc[0], (gy - off[1]) / sc[1], (gz - off[2]) / sc[2])
        coeffs = np.stack([np.linalg.lstsq(m, np.asarray(a, float), rcond=None)[0],
                           np.linalg.lstsq(m, np.asarray(b, float), rcond=None)[0]])
        cx, cy, cz = grid(n - 1, max(nz - 1, 2), True)
        ca, cb = func(cx, cy, cz)
        poly = cls(coeffs, off, sc, 0.0)
        pa, pb = poly(cx, cy, cz)
        err = float(max(np.max(np.abs(pa - ca)), np.max(np.abs(pb - cb))))
        if err > max_error:
            raise ConfigError(f"{what}: cubic fit residual {err:.2e} exceeds {max_error:.1e}; "
                              "the scene box is too large", field="city.extent_m")
        log.debug("local polynomial %s: max residual %.2e", what, err)
        return cls(coeffs, off, sc, err)


def forward_poly(model, grid: GridSpec, h_range, what: str = "forward") -> LocalPolynomial:
    """Fit DSM grid (i, j, h) -> image (row, col) of a SensorModel over the whole grid."""
    def func(i, j, h):
        lon, lat = grid.ij_to_lonlat(i, j)
        return model.project(lon, lat, h)

    rows, cols = grid.shape
    return LocalPolynomial.fit(func, ((-0.5, rows - 0.5), (-0.5, cols - 0.5), h_range), what=what)


def inverse_poly(model, grid: GridSpec, box_rc, h_range, what: str = "inverse") -> LocalPolynomial:
    """Fit image (row, col, h) -> DSM grid (i, j) of a SensorModel over an image box."""
    def func(r, c, h):
        lon, lat = model.localize(r, c, h)
        return grid.lonlat_to_ij(lon, lat)

    (r0, r1), (c0, c1) = box_rc
    # the image <-> grid map is near-linear; the error is judged in DSM cells here
    return LocalPolynomial.fit(func, ((r0, r1), (c0, c1), h_range), what=what)


# ----------------------------------------------------------------------------- angles
def look_angles(sensor_ecef, lon: float, lat: float, h: float) -> tuple[float, float, np.ndarray]:
    """Off-nadir [deg], look azimuth [deg] and unit ENU vector ground->sensor.

    Off-nadir is measured at the sensor from its geodetic nadir; the look azimuth is the
    direction (clockwise from north) of the horizontal line of sight from the sensor
    towards the ground point, at the ground point.
    """
    p = np.array(geodetic_to_ecef(lon, lat, h))
    s = np.asarray(sensor_ecef, float)
    d = p - s
    slon, slat, _ = ecef_to_geodetic(*s)
    up_s = enu_basis(float(slon), float(slat))[2]
    off = np.degrees(np.arccos(np.clip(-d @ up_s / np.linalg.norm(d), -1, 1)))
    enu = enu_basis(lon, lat) @ (-d / np.linalg.norm(d))
    az = np.degrees(np.arctan2(-enu[0], -enu[1])) % 360.0
    return float(off), float(az), enu


def sun_position(lon: float, lat: float, when) -> tuple[float, float]:
    """Solar azimuth (clockwise from north) and elevation [deg] at a UTC time.

    NOAA general solar position (Spencer 1971 series), accurate to ~0.1 deg, ample for
    cast shadows of a synthetic scene. ``when``: numpy.datetime64 or ISO string (UTC).
    """
    t = np.datetime64(str(when).rstrip("Z"), "s")
    year = t.astype("datetime64[Y]")
    doy = (t.astype("datetime64[D]") - year).astype(int) + 1
    hours = (t - t.astype("datetime64[D]")).astype(float) / 3600.0
    g = 2 * np.pi / 365.0 * (doy - 1 + (hours - 12) / 24)
    eqt = 229.18 * (0.000075 + 0.001868 * np.cos(g) - 0.032077 * np.sin(g)
                    - 0.014615 * np.cos(2 * g) - 0.040849 * np.sin(2 * g))
    decl = (0.006918 - 0.399912 * np.cos(g) + 0.070257 * np.sin(g) - 0.006758 * np.cos(2 * g)
            + 0.000907 * np.sin(2 * g) - 0.002697 * np.cos(3 * g) + 0.00148 * np.sin(3 * g))
    tst = hours * 60 + eqt + 4 * lon
    ha = np.radians(tst / 4 - 180)
    la = np.radians(lat)
    cz = np.sin(la) * np.sin(decl) + np.cos(la) * np.cos(decl) * np.cos(ha)
    el = np.degrees(np.arcsin(np.clip(cz, -1, 1)))
    az = np.degrees(np.arctan2(np.sin(ha), np.cos(ha) * np.sin(la) - np.tan(decl) * np.cos(la)))
    return float((az + 180.0) % 360.0), float(el)


def offset_lonlat(lon: float, lat: float, de: float, dn: float) -> tuple[float, float]:
    """A point moved by (de, dn) metres east / north in the local UTM zone."""
    from saropt.geodesy import utm_epsg

    epsg = utm_epsg(lon, lat)
    e, n = lonlat_to_utm(lon, lat, epsg)
    lo, la = utm_to_lonlat(e + de, n + dn, epsg)
    return float(lo), float(la)


def incidence_from_off_nadir(off_nadir_deg: float, altitude_m: float, radius_m: float) -> float:
    """Incidence angle [deg] on a sphere of radius_m seen from altitude_m at an off-nadir angle."""
    s = (radius_m + altitude_m) / radius_m * np.sin(np.radians(off_nadir_deg))
    if s >= 1.0:
        raise ConfigError(f"off-nadir angle {off_nadir_deg} deg looks past the horizon from "
                          f"{altitude_m / 1e3:.0f} km", field="off_nadir_deg")
    return float(np.degrees(np.arcsin(s)))
