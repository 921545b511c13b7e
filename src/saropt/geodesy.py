"""WGS84 geodesy: geodetic <-> ECEF, UTM zones and transforms.

Conventions: ground coordinates are (lon, lat, h) in degrees and metres above the WGS84
ellipsoid, in that order. ECEF is (x, y, z) in metres. UTM is (easting, northing) in metres,
always passed to pyproj with ``always_xy=True``.

ECEF -> geodetic uses Bowring's closed form followed by two Newton refinements of the
latitude, which is sub-millimetre for heights from -10 km to +100 000 km, poles included
(the height formula p cos(lat) + z sin(lat) - a^2 / N needs no special case there). Reference: NIMA TR8350.2 (WGS84 definition); Bowring (1976).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from pyproj import CRS, Transformer

#: WGS84 semi-major axis [m]
WGS84_A = 6378137.0
#: WGS84 flattening [-]
WGS84_F = 1.0 / 298.257223563
#: WGS84 semi-minor axis [m]
WGS84_B = WGS84_A * (1.0 - WGS84_F)
#: first eccentricity squared [-]
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
#: second eccentricity squared [-]
WGS84_EP2 = WGS84_E2 / (1.0 - WGS84_E2)
#: speed of light in vacuum [m/s]
SPEED_OF_LIGHT = 299792458.0


def geodetic_to_ecef(lon, lat, h):
    """Geodetic (lon, lat in degrees, h in metres) to ECEF (x, y, z) in metres.

    Vectorised with numpy broadcasting; returns float64 arrays (0-d for scalars).
    """
    lon = np.radians(np.asarray(lon, dtype=np.float64))
    lat = np.radians(np.asarray(lat, dtype=np.float64))
    h = np.asarray(h, dtype=np.float64)
    sl, cl = np.sin(lat), np.cos(lat)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * sl * sl)
    x = (n + h) * cl * np.cos(lon)
    y = (n + h) * cl * np.sin(lon)
    z = (n * (1.0 - WGS84_E2) + h) * sl
    return x, y, z


def ecef_to_geodetic(x, y, z):
    """ECEF (x, y, z) in metres to geodetic (lon, lat in degrees, h in metres).

    Longitude is in (-180, 180]. Bowring's initial latitude refined by Newton steps on
    the exact relation; round trip below 1 mm for |h| < 1e7 m, poles included.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    x, y, z = np.broadcast_arrays(x, y, z)
    p = np.hypot(x, y)
    lon = np.arctan2(y, x)
    # Bowring's parametric-latitude start
    theta = np.arctan2(z * WGS84_A, p * WGS84_B)
    st, ct = np.sin(theta), np.cos(theta)
    lat = np.arctan2(z + WGS84_EP2 * WGS84_B * st**3, p - WGS84_E2 * WGS84_A * ct**3)
    for _ in range(2):
        sl = np.sin(lat)
        n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * sl * sl)
        lat = np.arctan2(z + WGS84_E2 * n * sl, p)
    sl, cl = np.sin(lat), np.cos(lat)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * sl * sl)
    # height: stable form valid at all latitudes (poles included)
    h = p * cl + z * sl - WGS84_A * WGS84_A / n
    lon = np.degrees(lon)
    # arctan2 gives -180 for y = -0.0 (e.g. lon = -180 on the way in): keep (-180, 180]
    lon = np.where(lon <= -180.0, lon + 360.0, lon)
    return lon, np.degrees(lat), h


def utm_zone(lon: float, lat: float) -> int:
    """UTM zone number (1-60) of a point, with the Norway / Svalbard exceptions."""
    lon = ((float(lon) + 180.0) % 360.0) - 180.0
    zone = int((lon + 180.0) // 6.0) + 1
    zone = min(zone, 60)
    if 56.0 <= lat < 64.0 and 3.0 <= lon < 12.0:
        zone = 32
    if 72.0 <= lat < 84.0:
        if 0.0 <= lon < 9.0:
            zone = 31
        elif 9.0 <= lon < 21.0:
            zone = 33
        elif 21.0 <= lon < 33.0:
            zone = 35
        elif 33.0 <= lon < 42.0:
            zone = 37
    return zone


def utm_epsg(lon: float, lat: float) -> int:
    """EPSG code of the WGS84 / UTM zone containing (lon, lat): 326xx north, 327xx south."""
    zone = utm_zone(lon, lat)
    return (32600 if lat >= 0 else 32700) + zone


@lru_cache(maxsize=64)
def _transformer(src: int | str, dst: int | str) -> Transformer:
    return Transformer.from_crs(CRS.from_user_input(src), CRS.from_user_input(dst), always_xy=True)


def lonlat_to_utm(lon, lat, epsg: int):
    """(lon, lat) in degrees to (easting, northing) in metres in the given UTM EPSG."""
    return _transformer(4326, int(epsg)).transform(np.asarray(lon, float), np.asarray(lat, float))


def utm_to_lonlat(easting, northing, epsg: int):
    """(easting, northing) in metres in the given UTM EPSG to (lon, lat) in degrees."""
    return _transformer(int(epsg), 4326).transform(
        np.asarray(easting, float), np.asarray(northing, float)
    )


def transform_xy(x, y, src, dst):
    """Transform horizontal coordinates between any two CRSs (axis order x/east first)."""
    return _transformer(src, dst).transform(np.asarray(x, float), np.asarray(y, float))


def enu_basis(lon: float, lat: float) -> np.ndarray:
    """3x3 matrix whose rows are the East, North, Up unit vectors in ECEF at (lon, lat)."""
    lo, la = np.radians(lon), np.radians(lat)
    return np.array(
        [
            [-np.sin(lo), np.cos(lo), 0.0],
            [-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)],
            [np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)],
        ]
    )
