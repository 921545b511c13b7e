"""The 3-D CRS of saropt's heights: UTM easting, northing [m] and height above the WGS84
ellipsoid [m].

EPSG has no code for it (ellipsoidal heights are not a vertical CRS): it is the projected
CRS promoted to 3-D over WGS 84's geographic 3-D CRS (EPSG:4979), which PROJ writes only
as WKT2:2019 (``proj_as_wkt``: "Projected 3D CRS can only be exported since WKT2:2019").
Where each file format can hold it (measured with GDAL 3.6.2 / PROJ 9.1 and rasterio's
GDAL 3.10):

- LAS 1.4: the WKT VLR holds the WKT2:2019 text (:mod:`saropt.io.las_write`).
- GeoTIFF: the GeoKeys cannot (GDAL 3.6 writes the 2-D EPSG keys and keeps the 3-D CRS in
  a ``.aux.xml`` sidecar; rasterio's GDAL 3.10 writes no keys at all, only the sidecar).
  So a GeoTIFF here keeps its 2-D EPSG keys, which every reader understands, and
  :func:`write_pam_crs` writes the 3-D CRS in GDAL's PAM sidecar ``<file>.aux.xml``, which
  GDAL (``gdalinfo``: ``CS[Cartesian,3]``, ``AXIS["ellipsoidal height (h)",up``) and QGIS
  read over the keys; without the sidecar the file is still correct in 2-D, and its band
  unit and ``VERTICAL_DATUM`` tag still say what the heights are.
"""

from __future__ import annotations

import os
from pathlib import Path
from xml.sax.saxutils import escape

import pyproj

from saropt.errors import InputError
from saropt.io.atomic import write_text

#: the WKT version of 3-D projected CRSs (the only one PROJ writes for them)
WKT_3D = "WKT2_2019"


def ellipsoidal_crs(epsg: int) -> pyproj.CRS:
    """The projected CRS ``epsg`` (e.g. 32632) with a third axis: ellipsoidal height [m]."""
    try:
        crs = pyproj.CRS.from_epsg(int(epsg))
    except pyproj.exceptions.CRSError as exc:
        raise InputError(f"unknown EPSG code {epsg!r} ({exc})", field="epsg") from exc
    if not crs.is_projected:
        raise InputError(f"EPSG:{epsg} ({crs.name}) is not a projected CRS", field="epsg")
    return crs.to_3d()


def horizontal_epsg(crs) -> int | None:
    """The EPSG code of a CRS's horizontal part (a 3-D projected CRS has none of its own);
    ``crs``: a pyproj or rasterio CRS, or anything pyproj reads."""
    if crs is None:
        return None
    if not isinstance(crs, pyproj.CRS):
        crs = pyproj.CRS.from_user_input(crs.to_wkt() if hasattr(crs, "to_wkt") else crs)
    return crs.to_2d().to_epsg()


def raster_epsg(meta: dict) -> int:
    """The EPSG code of the UTM zone of a raster read by :func:`saropt.io.raster.read_raster`
    (its 2-D keys, or the horizontal part of its 3-D CRS)."""
    epsg = horizontal_epsg(meta.get("crs"))
    if epsg is None:
        raise InputError("expected a raster in a projected CRS with an EPSG code (the area's "
                         "UTM zone)", path=meta.get("path"), field="crs")
    return int(epsg)


def write_pam_crs(raster: str | os.PathLike, crs: pyproj.CRS) -> Path:
    """Write ``<raster>.aux.xml`` (GDAL PAM) holding ``crs``, atomically; returns its path."""
    path = Path(f"{raster}.aux.xml")
    axes = ",".join(str(i + 1) for i in range(len(crs.axis_info)))
    text = (f'<PAMDataset>\n  <SRS dataAxisToSRSAxisMapping="{axes}">'
            f"{escape(crs.to_wkt(WKT_3D))}</SRS>\n</PAMDataset>\n")
    write_text(path, text)
    return path
