"""What makes the reconstruction's files usable as they are in a GIS or a point-cloud tool.

- :func:`describe_dsm`: the measured DSM's band description, unit (metre), overviews and the
  3-D CRS (UTM + ellipsoidal height, :mod:`saropt.io.crs`).
- :func:`point_notes`, :data:`POINT_DESCRIPTIONS`, :class:`SarIntensity`: what the LAZ's
  extra dimensions are, and its intensity: the SAR amplitude of each point's source pixel,
  scaled to uint16 by a per-image factor written in the file (notes VLR).
- :func:`fill_dsm_files` (rule fill_dsm): the filled DSM (:mod:`saropt.reconstruction.fill`)
  with, per cell, the number of points and where its height came from.
- :func:`ply_files` (rule point_cloud_ply): the cloud as binary PLY (:mod:`saropt.io.ply`).
"""

from __future__ import annotations

import logging

import numpy as np

from saropt.io.crs import ellipsoidal_crs, horizontal_epsg, raster_epsg, write_pam_crs
from saropt.io.dem import read_dem, sample_dem
from saropt.io.las import read_point_chunks
from saropt.io.raster import describe_raster, read_raster, write_raster
from saropt.reconstruction.fill import SOURCE_CODES, cell_counts, fill_dsm
from saropt.reconstruction.points import COST_IDS, DSM_NODATA

log = logging.getLogger(__name__)

#: the measured DSM's band
DSM_DESCRIPTION = "height above the WGS84 ellipsoid [m] (median of the cell's points)"
#: the filled DSM's bands
FILLED_DESCRIPTIONS = ["height above the WGS84 ellipsoid [m], gaps filled",
                       "points of the LAZ in the cell",
                       "source: " + ", ".join(f"{k} {v}" for k, v in SOURCE_CODES.items())]
FILLED_UNITS = ["metre", "", ""]
#: ExtraBytes descriptions of the point cloud (LAS: at most 32 characters each)
POINT_DESCRIPTIONS = {"sar_row": "SAR row of the source pixel [px]",
                      "sar_col": "SAR col of the source pixel [px]",
                      "cost_id": "matching cost (see notes VLR)",
                      "quality": "height consistency [m]",
                      "confidence": "match confidence, 0..1 [-]"}
#: the SAR amplitude at this quantile of the image maps to INTENSITY_AT_QUANTILE [-]
INTENSITY_QUANTILE = 0.999
INTENSITY_AT_QUANTILE = 60000.0
#: every this many rows and columns of the SAR image go into the quantile [px]
INTENSITY_SAMPLE_STEP = 4


def describe_dsm(path, epsg: int) -> None:
    """Band description, unit, overviews (large rasters) and the 3-D CRS sidecar of a
    measured DSM GeoTIFF, in place (atomically)."""
    describe_raster(path, band_descriptions=[DSM_DESCRIPTION], units=["metre"])
    write_pam_crs(path, ellipsoidal_crs(epsg))


def point_notes(intensity_scale: float | None) -> dict:
    """The notes VLR of the reconstructed cloud: units, the cost_id table, the intensity."""
    notes: dict[str, object] = {
        "z": "height above the WGS84 ellipsoid [m]",
        "return_number": "1: every point is a single stereo measurement",
        "sar_row": "row of the point's source pixel in preprocess/sar.tif [px, zero-based]",
        "sar_col": "column of the point's source pixel in preprocess/sar.tif [px, zero-based]",
        "cost_id": {str(v): k for k, v in COST_IDS.items()},
        "quality": "height consistency: spread of the heights around the pixel [m]",
        "confidence": "combined match confidence of the source pixel, 0 (none) to 1 "
                      "(saropt.matching.confidence; matching/{cost}/confidence.tif)",
    }
    if intensity_scale is not None:
        notes["intensity"] = (f"SAR amplitude (preprocess/sar.tif, DN) of the source pixel "
                              f"x {intensity_scale:.6g}, rounded, clipped to 0..65535")
        notes["intensity_scale"] = float(intensity_scale)
    return notes


class SarIntensity:
    """The LAS intensity of points from the SAR amplitude at their source pixels.

    ``scale``: uint16 counts per amplitude DN, so that the image's
    :data:`INTENSITY_QUANTILE` quantile (from every :data:`INTENSITY_SAMPLE_STEP`-th row and
    column) becomes :data:`INTENSITY_AT_QUANTILE`. Use in a ``with`` block; ``values(row,
    col)`` reads only the window the points span.
    """

    def __init__(self, sar_path):
        from saropt.io.raster_windows import WindowReader

        self._reader = WindowReader(sar_path)
        self.path = sar_path

    def __enter__(self):
        self._reader.__enter__()
        rows, cols = self._reader.shape
        step, sample = INTENSITY_SAMPLE_STEP, []
        for r0 in range(0, rows, 256):
            strip = self._reader(r0, min(r0 + 256, rows), 0, cols)
            sample.append(strip[(-r0) % step::step, ::step].ravel())
        amp = np.concatenate(sample).astype(np.float64)
        amp = amp[np.isfinite(amp)]
        q = float(np.quantile(amp, INTENSITY_QUANTILE)) if amp.size else 0.0
        self.scale = INTENSITY_AT_QUANTILE / q if q > 0 else 1.0
        return self

    def __exit__(self, *exc) -> None:
        self._reader.__exit__(*exc)

    def values(self, row, col) -> np.ndarray:
        """(n,) uint16 intensities of points with SAR source pixels (row, col)."""
        row, col = np.asarray(row, dtype=np.int64), np.asarray(col, dtype=np.int64)
        if row.size == 0:
            return np.zeros(0, np.uint16)
        r0, c0 = int(row.min()), int(col.min())
        win = self._reader(r0, int(row.max()) + 1, c0, int(col.max()) + 1).astype(np.float64)
        amp = np.nan_to_num(win[row - r0, col - c0], nan=0.0)
        return np.clip(np.round(amp * self.scale), 0, 65535).astype(np.uint16)


def fill_dsm_files(inputs: dict, outputs: dict, *, max_distance_m: float) -> dict:
    """The filled DSM of one cost from files; returns its cell counts.

    inputs : ``dsm`` (the measured DSM), ``points`` (its LAZ), ``srtm`` (any DEM GDAL reads;
    EGM96 heights converted, :func:`saropt.io.dem.read_dem`). outputs : ``dsm_filled``
    (GeoTIFF, 3 float32 bands: :data:`FILLED_DESCRIPTIONS`). max_distance_m : farthest
    measured cell a gap is filled from [m].

    Band 3 (source) marks the measured cells of ``dsm`` exactly; band 2 counts the LAZ's
    points, whose coordinates are stored on a 1 mm grid: a point within 0.5 mm of a cell
    edge may count in the neighbour of the cell whose height it made (23 of 78 003 cells on
    the tiny area).
    """
    from saropt.reconstruction.ortho import grid_lonlat

    dsm, meta = read_raster(inputs["dsm"])
    z = dsm.astype(np.float64)
    if meta["nodata"] is not None:
        z[z == meta["nodata"]] = np.nan
    epsg = raster_epsg(meta)
    gt = meta["transform"].to_gdal()
    x0, res, _, y0, _, _ = gt
    counts = np.zeros(z.shape, np.int64)
    _, _, chunks = read_point_chunks(inputs["points"])
    for xyz in chunks:
        row = np.floor((y0 - xyz[:, 1]) / res).astype(np.int64)
        col = np.floor((xyz[:, 0] - x0) / res).astype(np.int64)
        counts += cell_counts(row, col, z.shape)
    lon, lat = grid_lonlat(gt, z.shape, epsg)
    srtm = sample_dem(read_dem(inputs["srtm"]), lon, lat)
    filled, source = fill_dsm(z, resolution_m=res, max_distance_m=max_distance_m, fallback=srtm)
    stats: dict[str, float] = {f"cells_{k}": int(np.sum(source == c)) for c, k in
             ((1, "measured"), (2, "interpolated"), (3, "srtm"), (0, "empty"))}
    stats["fill_max_distance_m"] = float(max_distance_m)
    bands = np.stack([np.where(np.isfinite(filled), filled, DSM_NODATA), counts,
                      source]).astype(np.float32)
    write_raster(outputs["dsm_filled"], bands, crs=epsg, transform=meta["transform"],
                 nodata=DSM_NODATA, band_descriptions=FILLED_DESCRIPTIONS, units=FILLED_UNITS,
                 tags={"VERTICAL_DATUM": "WGS84_ELLIPSOID", **{k.upper(): v for k, v in stats.items()}},
                 overview_resampling="nearest")
    write_pam_crs(outputs["dsm_filled"], ellipsoidal_crs(epsg))
    log.info("filled DSM %s: %s", z.shape, stats)
    return stats


def ply_files(inputs: dict, outputs: dict) -> tuple[float, float, float]:
    """The LAZ ``inputs["points"]`` as binary PLY ``outputs["ply"]`` (every dimension but
    the empty LAS classification); returns the global shift written in its header."""
    from saropt.io.las import read_points
    from saropt.io.ply import write_ply

    xyz, crs, extra = read_points(inputs["points"])
    fields = {k: v for k, v in extra.items() if k != "classification"}
    epsg = horizontal_epsg(crs)
    name = f"{crs.name} + ellipsoidal height" if len(crs.axis_info) == 3 else crs.name
    return write_ply(outputs["ply"], xyz, fields=fields, crs_name=f"{name} (EPSG:{epsg} in 2-D)",
                     comments=["z: height above the WGS84 ellipsoid [m]"])
