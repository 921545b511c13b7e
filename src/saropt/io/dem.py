"""DEMs (SRTM-like GeoTIFF, SRTM .hgt) read as heights above the WGS84 ellipsoid.

How a DEM declares its vertical datum (checked in this order)
-------------------------------------------------------------
1. ``vertical_datum=`` given by the caller ("egm96", "egm2008" or "ellipsoid") overrides
   the file (a real area's ``products.dem_vertical_datum``).
2. SRTM ``.hgt`` tiles (GDAL driver SRTMHGT) are EGM96 heights by definition of SRTM.
3. The CRS of a GeoTIFF: a compound CRS whose vertical part is "EGM96 height"
   (EPSG:5773, GeoTIFF ``VerticalCSTypeGeoKey`` = 5773), e.g. EPSG:9707 "WGS 84 + EGM96
   height" -> geoid heights, converted; a 3-D geographic CRS (EPSG:4979) or a compound CRS
   with an ellipsoidal vertical part -> ellipsoidal heights, kept; "EGM2008 height"
   (EPSG:3855, Copernicus DEM GLO-30) -> EGM2008 heights. A compound CRS with any other
   vertical datum (NAVD88 ...) is refused.
4. A 2-D CRS with the default-domain metadata tag ``VERTICAL_DATUM`` = ``EGM96``,
   ``EGM2008`` or ``WGS84_ELLIPSOID`` (case-insensitive).
5. Otherwise :class:`~saropt.errors.InputError`: a DEM whose datum is not declared is
   never guessed.

:func:`write_dem` writes the convention of 3 (float32, nodata -32768), which
:func:`read_dem` reads back.

Conversion: h_ellipsoid = H + N(lon, lat) at each post's centre; EGM96's N from the shipped
grid (:func:`saropt.geoid.egm96_undulation`), EGM2008's from PROJ's grid where one is
installed offline (:func:`saropt.geoid_proj.proj_undulation`; none: an
:class:`~saropt.errors.InputError` saying how to convert the DEM first, never an
approximation). Voids (nodata, SRTM -32768) become NaN.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pyproj
from affine import Affine

from saropt.errors import InputError
from saropt.geoid import egm96_undulation

log = logging.getLogger(__name__)

#: SRTM void value [int16]
SRTM_VOID = -32768
#: metadata tag that declares the vertical datum of a DEM whose CRS is 2-D
DATUM_TAG = "VERTICAL_DATUM"
EGM96 = "egm96"
EGM2008 = "egm2008"
ELLIPSOID = "ellipsoid"
#: the vertical datums a DEM may be declared in
VERTICAL_DATUMS = (EGM96, EGM2008, ELLIPSOID)
_TAG_VALUES = {"egm96": EGM96, "egm96_geoid": EGM96, "egm2008": EGM2008, "egm08": EGM2008,
               "egm2008_geoid": EGM2008, "wgs84_ellipsoid": ELLIPSOID,
               "ellipsoid": ELLIPSOID, "ellipsoidal": ELLIPSOID}
#: EPSG code of the vertical CRS "EGM96 height"
EPSG_EGM96_HEIGHT = 5773
#: EPSG code of the vertical CRS "EGM2008 height"
EPSG_EGM2008_HEIGHT = 3855
#: EPSG code of the compound CRS "WGS 84 + EGM96 height"
EPSG_WGS84_EGM96 = 9707


class DEM(NamedTuple):
    """A DEM in memory: unpacks as ``heights, transform, crs``.

    heights : (rows, cols) float64, metres above the WGS84 ellipsoid, NaN for voids.
    transform : affine.Affine from (col, row) of pixel corners to CRS (x, y); the centre of
        pixel (r, c) is ``transform * (c + 0.5, r + 0.5)``.
    crs : the horizontal pyproj.CRS of (x, y).
    """

    heights: np.ndarray
    transform: Affine
    crs: pyproj.CRS


def read_dem(path: str | os.PathLike, *, vertical_datum: str | None = None) -> DEM:
    """Read a DEM as ellipsoidal heights (see the module docstring for the datum rules).

    Parameters
    ----------
    path : GeoTIFF or SRTM .hgt (anything GDAL reads).
    vertical_datum : "egm96", "egm2008" or "ellipsoid" to override what the file declares.

    Returns
    -------
    DEM(heights [m above WGS84 ellipsoid, NaN voids], transform, horizontal crs)
    """
    import rasterio

    path = Path(path)
    if not path.is_file():
        raise InputError("DEM file not found", path=path)
    try:
        with rasterio.open(path) as src:
            raw = src.read(1).astype(np.float64)
            nodata = src.nodata
            transform = src.transform
            driver = src.driver
            wkt = src.crs.to_wkt() if src.crs else None
            tags = {k.upper(): v for k, v in src.tags().items()}
    except Exception as exc:
        raise InputError(f"cannot read DEM ({exc})", path=path) from exc
    if wkt is None:
        raise InputError("the DEM has no CRS", path=path, field="crs")
    crs = pyproj.CRS.from_wkt(wkt)
    datum, horizontal = file_vertical_datum(crs, driver, tags, vertical_datum, path)
    if driver == "SRTMHGT" or nodata is None and path.suffix.lower() == ".hgt":
        nodata = SRTM_VOID
    heights = raw
    if nodata is not None:
        heights[raw == nodata] = np.nan
    heights[~np.isfinite(heights)] = np.nan
    if datum != ELLIPSOID:
        lon, lat = _post_lonlat(transform, heights.shape, horizontal)
        heights = heights + undulation(datum, lon, lat, path=path)
    log.info("%s: %s heights (%s), %d voids%s", path, datum, crs.name,
             int(np.isnan(heights).sum()), ", converted to ellipsoidal" if datum != ELLIPSOID else "")
    return DEM(heights, transform, horizontal)


def undulation(datum: str, lon, lat, *, path=None) -> np.ndarray:
    """Geoid undulation N [m] of ``datum`` ("egm96", "egm2008") at lon, lat [deg]."""
    if datum == EGM96:
        return egm96_undulation(lon, lat)
    from saropt.geoid_proj import proj_undulation

    try:
        return proj_undulation(EGM2008, lon, lat)
    except InputError as exc:
        raise InputError(exc.reason, path=path, field="vertical_datum") from None


def declared_vertical_datum(path: str | os.PathLike) -> str | None:
    """The vertical datum a DEM file declares (module docstring, rules 2-4), or None where
    it declares none (an error is for the caller to raise)."""
    import rasterio

    try:
        with rasterio.open(path) as src:
            driver, wkt = src.driver, src.crs.to_wkt() if src.crs else None
            tags = {k.upper(): v for k, v in src.tags().items()}
    except Exception as exc:
        raise InputError(f"cannot read DEM ({exc})", path=path) from exc
    if wkt is None:
        raise InputError("the DEM has no CRS", path=path, field="crs")
    try:
        return file_vertical_datum(pyproj.CRS.from_wkt(wkt), driver, tags, None, path)[0]
    except InputError as exc:
        if exc.field == "crs" and "does not declare" in exc.reason:
            return None
        raise


def file_vertical_datum(crs: pyproj.CRS, driver: str, tags: dict, override, path):
    """(datum, horizontal CRS) from the rules of the module docstring."""
    horizontal = crs.sub_crs_list[0] if crs.is_compound else crs
    if len(horizontal.axis_info) == 3:  # e.g. EPSG:4979 -> EPSG:4326
        horizontal = horizontal.to_2d()
    if override is not None:
        key = str(override).lower()
        if key not in VERTICAL_DATUMS:
            raise InputError(f"vertical_datum must be one of {', '.join(VERTICAL_DATUMS)}, got "
                             f"{override!r}", path=path, field="vertical_datum")
        return key, horizontal
    if driver == "SRTMHGT":
        return EGM96, horizontal
    if crs.is_compound:
        vert = crs.sub_crs_list[1]
        if vert.to_epsg() == EPSG_EGM96_HEIGHT or (vert.datum is not None and
                                                   "egm96" in vert.datum.name.lower()):
            return EGM96, horizontal
        if vert.to_epsg() == EPSG_EGM2008_HEIGHT or (vert.datum is not None and
                                                     "egm2008" in vert.datum.name.lower()):
            return EGM2008, horizontal
        if vert.is_geographic or "ellipsoid" in vert.name.lower():
            return ELLIPSOID, horizontal
        raise InputError(f"vertical CRS {vert.name!r} is not supported; expected EGM96 height "
                         f"(EPSG:{EPSG_EGM96_HEIGHT}), EGM2008 height (EPSG:"
                         f"{EPSG_EGM2008_HEIGHT}) or ellipsoidal heights",
                         path=path, field="crs")
    if len(crs.axis_info) == 3:  # 3-D geographic: ellipsoidal heights
        return ELLIPSOID, horizontal
    tag = tags.get(DATUM_TAG)
    if tag is not None:
        key = _TAG_VALUES.get(tag.strip().lower())
        if key is None:
            raise InputError(f"unknown vertical datum {tag!r}; expected EGM96, EGM2008 or "
                             "WGS84_ELLIPSOID", path=path, field=DATUM_TAG)
        return key, horizontal
    raise InputError(
        f"the DEM does not declare its vertical datum: use a compound CRS with EGM96 height "
        f"(EPSG:{EPSG_WGS84_EGM96}) or EPSG:4979, a {DATUM_TAG} tag, or pass vertical_datum=",
        path=path, field="crs",
    )


def _post_lonlat(transform: Affine, shape, crs: pyproj.CRS):
    """Longitude, latitude [deg] of every post centre, each of ``shape``."""
    rows, cols = shape
    c, r = np.meshgrid(np.arange(cols) + 0.5, np.arange(rows) + 0.5)
    x, y = _apply(transform, c, r)
    if crs.is_geographic:
        return np.asarray(x), np.asarray(y)
    t = pyproj.Transformer.from_crs(crs, 4326, always_xy=True)
    return t.transform(x, y)


def _apply(tr: Affine, u, v):
    """Apply an affine transform elementwise to arrays (u, v) -> (x, y)."""
    return tr.a * u + tr.b * v + tr.c, tr.d * u + tr.e * v + tr.f


def dem_extent_lonlat(dem: DEM) -> tuple[float, float, float, float]:
    """(lon_min, lon_max, lat_min, lat_max) [deg] of the DEM's post centres."""
    rows, cols = dem.heights.shape
    c = np.array([0.5, cols - 0.5, 0.5, cols - 0.5])
    r = np.array([0.5, 0.5, rows - 0.5, rows - 0.5])
    x, y = _apply(dem.transform, c, r)
    if not dem.crs.is_geographic:
        x, y = pyproj.Transformer.from_crs(dem.crs, 4326, always_xy=True).transform(x, y)
    return float(np.min(x)), float(np.max(x)), float(np.min(y)), float(np.max(y))


def sample_dem(dem: DEM, lon, lat) -> np.ndarray:
    """Bilinear sample of a DEM at ground positions.

    Parameters
    ----------
    dem : a :class:`DEM` (from :func:`read_dem`).
    lon, lat : array_like, degrees (WGS84), broadcast together.

    Returns
    -------
    h : ndarray of the broadcast shape [m, ellipsoidal]; NaN outside the post grid (beyond
        the outermost post centres) or where any of the four neighbouring posts is void.
    """
    lon_b, lat_b = np.broadcast_arrays(np.asarray(lon, dtype=np.float64),
                                       np.asarray(lat, dtype=np.float64))
    if dem.crs.is_geographic:
        x, y = lon_b, lat_b
    else:
        t = pyproj.Transformer.from_crs(4326, dem.crs, always_xy=True)
        x, y = (np.asarray(v) for v in t.transform(lon_b, lat_b))
    posts = bilinear_posts(dem.transform, dem.heights.shape, x, y)
    return bilinear_blend(dem.heights, posts)


def bilinear_posts(transform: Affine, shape, x, y):
    """The four posts around each (x, y) in the grid's CRS and their weights.

    Returns (inside, r0, r1, c0, c1, tr, tc): ``inside`` is False beyond the outermost post
    centres; r*/c* are post indices (clipped into the grid), tr/tc the fractional offsets
    (0 outside). :func:`bilinear_blend` turns them into heights.
    """
    col, row = _apply(~transform, x, y)
    fc = np.asarray(col) - 0.5  # fractional index of post centres
    fr = np.asarray(row) - 0.5
    rows, cols = shape
    inside = (fr >= 0) & (fr <= rows - 1) & (fc >= 0) & (fc <= cols - 1)
    r0 = np.clip(np.floor(fr), 0, max(rows - 2, 0)).astype(np.int64)
    c0 = np.clip(np.floor(fc), 0, max(cols - 2, 0)).astype(np.int64)
    r1 = np.minimum(r0 + 1, rows - 1)
    c1 = np.minimum(c0 + 1, cols - 1)
    tr = np.where(inside, fr - r0, 0.0)
    tc = np.where(inside, fc - c0, 0.0)
    return inside, r0, r1, c0, c1, tr, tc


def bilinear_blend(g: np.ndarray, posts) -> np.ndarray:
    """Bilinear heights from post values ``g`` and :func:`bilinear_posts`' output (NaN
    outside the grid or next to a void post)."""
    inside, r0, r1, c0, c1, tr, tc = posts
    h = ((1 - tr) * ((1 - tc) * g[r0, c0] + tc * g[r0, c1])
         + tr * ((1 - tc) * g[r1, c0] + tc * g[r1, c1]))
    return np.where(inside, h, np.nan)


def write_dem(
    path: str | os.PathLike,
    heights: np.ndarray,
    transform: Affine,
    *,
    vertical_datum: str = EGM96,
    crs=4326,
    dtype=np.float32,
) -> Path:
    """Write a DEM as a GeoTIFF (float32 unless ``dtype``) whose CRS declares its vertical datum.

    Parameters
    ----------
    path : destination .tif.
    heights : (rows, cols) heights [m] in ``vertical_datum``; NaN = void (written -32768).
    transform : pixel-corner affine transform in ``crs``.
    vertical_datum : "egm96" (CRS written as compound horizontal + EGM96 height, EPSG:5773;
        with crs=4326 that is EPSG:9707) or "ellipsoid" (a 3-D geographic CRS, EPSG:4979,
        when crs=4326; otherwise the 2-D CRS with tag VERTICAL_DATUM=WGS84_ELLIPSOID).
    crs : horizontal CRS (EPSG code or anything pyproj reads).
    dtype : the sample type written (float32: SRTM's precision and more).
    """
    from saropt.io.raster import write_raster

    horiz = pyproj.CRS.from_user_input(crs)
    tags = {}
    if vertical_datum == EGM96:
        out_crs = (pyproj.CRS.from_epsg(EPSG_WGS84_EGM96) if horiz.to_epsg() == 4326 else
                   pyproj.CRS.from_wkt(pyproj.crs.CompoundCRS(
                       f"{horiz.name} + EGM96 height",
                       [horiz, pyproj.CRS.from_epsg(EPSG_EGM96_HEIGHT)]).to_wkt()))
        tags[DATUM_TAG] = "EGM96"
    elif vertical_datum == ELLIPSOID:
        out_crs = pyproj.CRS.from_epsg(4979) if horiz.to_epsg() == 4326 else horiz
        tags[DATUM_TAG] = "WGS84_ELLIPSOID"
    else:
        raise InputError(f"vertical_datum must be 'egm96' or 'ellipsoid', got {vertical_datum!r}",
                         path=path, field="vertical_datum")
    arr = np.asarray(heights, dtype=np.float64)
    if arr.ndim != 2:
        raise InputError(f"heights must be 2-D, got shape {arr.shape}", path=path, field="heights")
    arr = np.where(np.isfinite(arr), arr, SRTM_VOID).astype(dtype)
    return write_raster(path, arr, crs=out_crs.to_wkt(), transform=transform,
                        nodata=float(SRTM_VOID), tags=tags)


def write_ellipsoidal_dem(src: str | os.PathLike, dst: str | os.PathLike, *,
                          vertical_datum: str) -> DEM:
    """Read a user's DEM in ``vertical_datum`` and write it as ellipsoidal heights (the DEM's
    own grid and horizontal CRS, declared as :func:`write_dem` declares them), so every later
    reader sees one datum; returns the DEM read.

    The copy is float64: the heights exactly as converted, the values a reader converting
    the original on the fly gets. Rounded to float32 (3e-5 m at 500 m) they moved the tiny
    SICD round trip's MI heights by 0.07 m median (MI on the tiny scene reacts to any input
    change), beyond the round trip's 0.01 m criterion, which the float64 copy meets."""
    dem = read_dem(src, vertical_datum=vertical_datum)
    write_dem(dst, dem.heights, dem.transform, vertical_datum=ELLIPSOID, crs=dem.crs,
              dtype=np.float64)
    return dem
