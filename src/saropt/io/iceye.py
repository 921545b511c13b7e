"""ICEYE product metadata readers: GRD GeoTIFF (GDAL metadata) and SLC HDF5.

Follows the ICEYE SAR Product Format specification (v2.x; field names as in the files):

- orbit: ``STATE_VECTOR_TIME_UTC``, ``POSX/POSY/POSZ``, ``VELX/VELY/VELZ`` (ECEF, 0.1 s
  spacing in precise orbits), by default one least-squares polynomial of degree 5 over the
  few seconds they span (``orbit_method="polyfit"``): the vectors carry 0.3 mm / 1.3e-5 m/s
  noise, which an interpolating Lagrange polynomial turns into 0.002-row wiggles of the
  zero-Doppler time that no RPC can follow (check-point STD 7e-4 px instead of 1e-9 px,
  measured on the GRD below); pass ``orbit_method="lagrange"`` to interpolate instead;
- azimuth: ``ZERODOPPLER_START_UTC`` (row 0) and ``AZIMUTH_TIME_INTERVAL``;
- GRD range: ground range g = ``GRSR_GROUND_RANGE_ORIGIN`` + col * ``RANGE_SPACING`` [m],
  slant range = the ``GRSR_COEFFICIENTS`` polynomial of g (ICEYE GRD are zero-Doppler
  ground-range images with one polynomial at ``GRSR_ZERO_DOPPLER_TIME``);
- SLC range (HDF5): ``slant_range_to_first_pixel``, ``slant_range_spacing``;
- ``CARRIER_FREQUENCY``, ``LOOK_SIDE``;
- the GRD's GCPs (GeoTIFF tie points: zero-based pixel/line at pixel centres, lon, lat and
  terrain height above WGS84) for validation; ``TROPO_RANGE_DELAY`` is reported but not
  applied (the GCPs do not include it). Against its 810 GCPs the model leaves -0.110..-0.003
  GRD px (-0.058..-0.002 in slant range / 0.5 m, the unit of shared/data/PROVENANCE.md's
  figure) and -0.005..+0.004 lines: a per-GCP 1 cm scatter that an independent recipe
  reproduces exactly (tests/io/test_sar_readers.py).

The public test products are "hollow" (a few fake pixels); their metadata keep the original
image size in ``COORD_LAST_FAR`` (1-based column, line of the last far corner), which the
model uses; the raster's own size is in ``meta["raster_shape"]``.
"""

from __future__ import annotations

import ast
import logging
import re
from pathlib import Path

import numpy as np

from saropt.errors import ProductFormatError
from saropt.geodesy import SPEED_OF_LIGHT
from saropt.sensors.orbit import Orbit, to_seconds
from saropt.sensors.range_doppler import (
    GroundRangeConversion,
    Polynomial1D,
    RangeDopplerModel,
)

log = logging.getLogger(__name__)

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


class _Fields:
    """Metadata fields by name (GeoTIFF tags, upper case, or HDF5 datasets, lower case)."""

    def __init__(self, path, getter, upper: bool):
        self.path, self._get, self.upper = Path(path), getter, upper

    def _key(self, name: str) -> str:
        return name.upper() if self.upper else name.lower()

    def raw(self, name: str):
        key = self._key(name)
        val = self._get(key)
        if val is None:
            raise ProductFormatError("field missing", path=self.path, field=key)
        return val

    def text(self, name: str) -> str:
        val = self.raw(name)
        if isinstance(val, bytes):
            val = val.decode()
        if isinstance(val, np.ndarray):
            if val.size == 0:
                raise ProductFormatError("empty; expected a text", path=self.path,
                                         field=self._key(name))
            val = val.ravel()[0]
            val = val.decode() if isinstance(val, bytes) else str(val)
        txt = str(val).strip()
        if txt.startswith("("):  # "('ICEYE-XY',)" in hollowed GeoTIFFs
            try:
                txt = str(ast.literal_eval(txt)[0])
            except (ValueError, SyntaxError, IndexError):
                pass
        return txt

    def floats(self, name: str) -> np.ndarray:
        val = self.raw(name)
        if isinstance(val, (np.ndarray, np.generic, float, int)):
            arr = np.asarray(val, dtype=np.float64).ravel()
        else:
            txt = val.decode() if isinstance(val, bytes) else str(val)
            arr = np.array([float(v) for v in _NUMBER.findall(txt)])
            if arr.size == 0:
                raise ProductFormatError(f"{txt[:60]!r} holds no numbers", path=self.path,
                                         field=self._key(name))
        if not np.all(np.isfinite(arr)):
            raise ProductFormatError("non-finite values", path=self.path,
                                     field=self._key(name))
        return arr

    def float(self, name: str) -> float:
        arr = self.floats(name)
        if arr.size != 1:
            raise ProductFormatError(f"{arr.size} values; expected one number",
                                     path=self.path, field=self._key(name))
        return float(arr[0])

    def times(self, name: str) -> np.ndarray:
        val = self.raw(name)
        if isinstance(val, np.ndarray):
            items = [v.decode() if isinstance(v, bytes) else str(v) for v in val.ravel()]
        else:
            txt = val.decode() if isinstance(val, bytes) else str(val)
            items = re.findall(r"\d{4}-\d\d-\d\dT[\d:.]+", txt)
        if not items:
            raise ProductFormatError(f"{_shown(val)}: no ISO 8601 UTC time; expected e.g. "
                                     "2021-03-04T05:06:07.123456Z", path=self.path,
                                     field=self._key(name))
        try:
            return np.array([np.datetime64(s.strip().rstrip("Z"), "ns") for s in items])
        except ValueError:
            raise ProductFormatError("not ISO 8601 UTC times", path=self.path,
                                     field=self._key(name)) from None


def _shown(value, limit: int = 60) -> str:
    """A dataset's value as quoted in an error, cut to ``limit`` characters."""
    text = value.decode(errors="replace") if isinstance(value, bytes) else str(value)
    return repr(text if len(text) <= limit else text[:limit] + "...")


def _orbit(f: _Fields, method: str) -> Orbit:
    times = f.times("STATE_VECTOR_TIME_UTC")
    cols = [f.floats(n) for n in ("POSX", "POSY", "POSZ", "VELX", "VELY", "VELZ")]
    n = times.size
    for name, c in zip(("POSX", "POSY", "POSZ", "VELX", "VELY", "VELZ"), cols):
        if c.size != n:
            raise ProductFormatError(f"{c.size} values but {n} state vector times",
                                     path=f.path, field=f._key(name))
    pos = np.stack(cols[:3], -1)
    vel = np.stack(cols[3:], -1)
    return Orbit.from_datetimes(times, pos, vel, method=method, source=str(f.path))


def _common(f: _Fields, orbit: Orbit):
    t0 = f.times("ZERODOPPLER_START_UTC")[0]
    look = f.text("LOOK_SIDE").lower()
    if look not in ("left", "right"):
        raise ProductFormatError(f"{look!r}; expected 'left' or 'right'", path=f.path,
                                 field=f._key("LOOK_SIDE"))
    corner = f.floats("COORD_LAST_FAR")
    if corner.size != 4:
        raise ProductFormatError(f"{corner.size} values; expected (col, line, lat, lon)",
                                 path=f.path, field=f._key("COORD_LAST_FAR"))
    kw = {"first_line_time": float(to_seconds(t0, orbit.epoch)),
          "line_interval": f.float("AZIMUTH_TIME_INTERVAL"),
          "rows": round(corner[1]), "cols": round(corner[0]),
          "wavelength_m": SPEED_OF_LIGHT / f.float("CARRIER_FREQUENCY"), "look_side": look}
    return kw, t0


def read_iceye_geotiff(path, *, orbit_method: str = "polyfit"):
    """Read an ICEYE GRD GeoTIFF's metadata into a ground-range range-Doppler model.

    Returns
    -------
    (RangeDopplerModel, meta) ; meta has ``gcps`` (dict of ``row``, ``col``, ``lon``,
    ``lat``, ``height`` arrays), ``raster_shape``, ``product_type``, ``satellite``,
    ``epoch``, ``first_line_time`` (datetime64), ``tropo_range_delay_m``, ``source``.
    """
    import rasterio

    path = Path(path)
    try:
        with rasterio.open(path) as ds:
            tags = ds.tags()
            gcps, _ = ds.gcps
            raster_shape = (ds.height, ds.width)
    except rasterio.errors.RasterioIOError as exc:
        raise ProductFormatError(f"cannot open as GeoTIFF ({exc})", path=path) from None
    f = _Fields(path, tags.get, upper=True)
    orbit = _orbit(f, orbit_method)
    kw, t0 = _common(f, orbit)
    level = f.text("PRODUCT_LEVEL")
    if level != "GRD":
        raise ProductFormatError(f"{level!r}; expected 'GRD'", path=path, field="PRODUCT_LEVEL")
    coef = f.floats("GRSR_COEFFICIENTS")
    order = int(f.float("GRSR_POLY_ORDER"))
    if coef.size != order + 1:
        raise ProductFormatError(f"{coef.size} coefficients for order {order}", path=path,
                                 field="GRSR_COEFFICIENTS")
    t_poly = float(to_seconds(f.times("GRSR_ZERO_DOPPLER_TIME")[0], orbit.epoch))
    conv = GroundRangeConversion(
        (t_poly,), (Polynomial1D(tuple(coef)),), ground_range_spacing_m=f.float("RANGE_SPACING"),
        ground_range_origin_m=f.float("GRSR_GROUND_RANGE_ORIGIN"))
    g = {"row": np.array([p.row for p in gcps]), "col": np.array([p.col for p in gcps]),
         "lon": np.array([p.x for p in gcps]), "lat": np.array([p.y for p in gcps]),
         "height": np.array([p.z for p in gcps])}
    hr = (float(g["height"].min()), float(g["height"].max())) if gcps else None
    model = RangeDopplerModel(orbit, ground_range=conv, height_range=hr, **kw)
    meta = _meta(f, orbit, t0, raster_shape)
    meta["gcps"] = g
    log.info("read ICEYE GRD %s: %s", path.name, model)
    return model, meta


def read_iceye_h5(path, *, orbit_method: str = "polyfit"):
    """Read an ICEYE SLC HDF5 product's metadata into a slant-range range-Doppler model.

    Returns
    -------
    (RangeDopplerModel, meta) as :func:`read_iceye_geotiff`, without GCPs.
    """
    import h5py

    path = Path(path)
    try:
        h5 = h5py.File(path, "r")
    except OSError as exc:
        raise ProductFormatError(f"cannot open as HDF5 ({exc})", path=path) from None
    with h5:
        names = {k.lower(): k for k in h5}

        def get(key):
            k = names.get(key.lower())
            return h5[k][()] if k is not None and isinstance(h5[k], h5py.Dataset) else None

        f = _Fields(path, get, upper=False)
        orbit = _orbit(f, orbit_method)
        kw, t0 = _common(f, orbit)
        model = RangeDopplerModel(orbit, near_range_m=f.float("slant_range_to_first_pixel"),
                                  range_pixel_spacing_m=f.float("slant_range_spacing"), **kw)
        raster_shape = tuple(h5["s_i"].shape) if "s_i" in h5 else None
        meta = _meta(f, orbit, t0, raster_shape)
    log.info("read ICEYE SLC %s: %s", path.name, model)
    return model, meta


def _meta(f: _Fields, orbit: Orbit, t0, raster_shape) -> dict:
    return {
        "satellite": f.text("SATELLITE_NAME"), "product_type": f.text("PRODUCT_TYPE"),
        "product_level": f.text("PRODUCT_LEVEL"), "polarisation": f.text("POLARIZATION"),
        "orbit_direction": f.text("ORBIT_DIRECTION"), "epoch": orbit.epoch,
        "first_line_time": t0, "raster_shape": raster_shape,
        "tropo_range_delay_m": f.float("TROPO_RANGE_DELAY"), "source": str(f.path),
    }
