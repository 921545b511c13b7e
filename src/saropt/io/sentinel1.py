"""Sentinel-1 SAFE product annotation reader (L1 SLC StripMap / IW burst, L1 GRD).

Reads ``annotation/s1?-*.xml`` (ESA, "Sentinel-1 Product Specification", S1-RS-MDA-52-7441,
section 6.2, element names as in the file) into a
:class:`saropt.sensors.range_doppler.RangeDopplerModel` and a metadata dict:

- orbit: ``generalAnnotation/orbitList/orbit`` (time, position x/y/z, velocity x/y/z,
  Earth-fixed), 8-point Lagrange;
- timing: ``imageAnnotation/imageInformation/productFirstLineUtcTime``,
  ``azimuthTimeInterval``, ``slantRangeTime`` (two-way, first pixel),
  ``generalAnnotation/productInformation/rangeSamplingRate``, ``radarFrequency``;
- size: ``imageInformation/numberOfLines``, ``numberOfSamples``;
- GRD: ``coordinateConversion/coordinateConversionList/coordinateConversion`` (azimuthTime,
  gr0, grsrCoefficients) with ``imageInformation/rangePixelSpacing`` as ground spacing;
- IW SLC: one burst of ``swathTiming/burstList/burst`` (azimuthTime, linesPerBurst);
- the geolocation grid ``geolocationGrid/geolocationGridPointList/geolocationGridPoint``
  (line, pixel, azimuthTime, slantRangeTime, latitude, longitude, height), for validation.

Sentinel-1 is right-looking and processed to zero Doppler; the Doppler centroid estimates
describe the data spectrum, not the geometry, and are not used. Contains modified Copernicus
Sentinel data when run on real products.
"""

from __future__ import annotations

import logging

import numpy as np

from saropt.errors import ProductFormatError
from saropt.geodesy import SPEED_OF_LIGHT
from saropt.io._xml import XmlAnnotation
from saropt.sensors.orbit import Orbit, to_seconds
from saropt.sensors.range_doppler import (
    GroundRangeConversion,
    Polynomial1D,
    RangeDopplerModel,
)

log = logging.getLogger(__name__)

_ORBIT = "generalAnnotation/orbitList/orbit"
_INFO = "imageAnnotation/imageInformation"
_PINFO = "generalAnnotation/productInformation"
_GRID = "geolocationGrid/geolocationGridPointList/geolocationGridPoint"


def _read_orbit(doc: XmlAnnotation) -> Orbit:
    nodes = doc.elements(_ORBIT, min_count=1)
    times, pos, vel = [], [], []
    for i, node in enumerate(nodes):
        base = f"product/{_ORBIT}[{i}]"
        frame = node.findtext("frame")
        if frame is not None and frame.strip() != "Earth Fixed":
            raise ProductFormatError(f"orbit frame {frame!r}; expected 'Earth Fixed'",
                                     path=doc.path, field=f"{base}/frame")
        times.append(doc.time("time", node, base))
        pos.append([doc.float(f"position/{c}", node, base) for c in "xyz"])
        vel.append([doc.float(f"velocity/{c}", node, base) for c in "xyz"])
    times = np.array(times, dtype="datetime64[ns]")
    return Orbit.from_datetimes(times, np.array(pos), np.array(vel), source=str(doc.path))


def read_s1_geolocation_grid(path) -> dict[str, np.ndarray]:
    """The annotation's geolocation grid as arrays.

    Returns
    -------
    dict with ``line``, ``pixel`` (image coordinates as annotated), ``azimuth_time``
    (datetime64[ns]), ``slant_range_time`` [s, two-way], ``latitude``, ``longitude`` [deg],
    ``height`` [m above WGS84], ``incidence_angle`` [deg].
    """
    doc = XmlAnnotation(path, expected_root="product")
    return _grid(doc)


def _grid(doc: XmlAnnotation) -> dict[str, np.ndarray]:
    nodes = doc.elements(_GRID)
    keys = {"line": "line", "pixel": "pixel", "slant_range_time": "slantRangeTime",
            "latitude": "latitude", "longitude": "longitude", "height": "height",
            "incidence_angle": "incidenceAngle"}
    out: dict[str, list] = {k: [] for k in keys}
    out["azimuth_time"] = []
    for i, node in enumerate(nodes):
        base = f"product/{_GRID}[{i}]"
        for k, tag in keys.items():
            out[k].append(doc.float(tag, node, base))
        out["azimuth_time"].append(doc.time("azimuthTime", node, base))
    arr = {k: np.array(v) for k, v in out.items() if k != "azimuth_time"}
    arr["azimuth_time"] = np.array(out["azimuth_time"], dtype="datetime64[ns]")
    return arr


def read_s1_annotation(path, *, burst: int | None = None):
    """Read a Sentinel-1 annotation XML into a range-Doppler model.

    Parameters
    ----------
    path : the ``annotation/s1?-*.xml`` file of a SAFE product.
    burst : for IW/EW SLC products, the zero-based burst whose geometry to model (the
        model's rows are that burst's lines, row 0 = the burst's first line). Required
        for TOPS SLC, refused otherwise.

    Returns
    -------
    (RangeDopplerModel, meta) ; meta holds ``mission``, ``mode``, ``product_type``,
    ``polarisation``, ``pass``, ``epoch`` (the orbit epoch, datetime64), ``first_line_time``
    (datetime64), ``geolocation_grid`` (see :func:`read_s1_geolocation_grid`; for a burst,
    its ``line`` is re-counted from the burst's first line), ``source``.
    """
    doc = XmlAnnotation(path, expected_root="product")
    orbit = _read_orbit(doc)
    mission = doc.text("adsHeader/missionId")
    mode = doc.text("adsHeader/mode")
    ptype = doc.text("adsHeader/productType")
    fs = doc.float(f"{_PINFO}/rangeSamplingRate")
    f0 = doc.float(f"{_PINFO}/radarFrequency")
    t_first = doc.time(f"{_INFO}/productFirstLineUtcTime")
    dt = doc.float(f"{_INFO}/azimuthTimeInterval")
    tau0 = doc.float(f"{_INFO}/slantRangeTime")
    rows = doc.int(f"{_INFO}/numberOfLines")
    cols = doc.int(f"{_INFO}/numberOfSamples")
    projection = doc.text(f"{_PINFO}/projection")
    grid = _grid(doc)
    kwargs: dict = {}
    if projection == "Ground Range":
        kwargs["ground_range"] = _ground_range(doc, orbit)
    elif projection == "Slant Range":
        kwargs["first_pixel_time_s"] = tau0
        kwargs["range_sampling_rate_hz"] = fs
    else:
        raise ProductFormatError(f"projection {projection!r}; expected 'Slant Range' or "
                                 "'Ground Range'", path=doc.path, field=f"product/{_PINFO}"
                                 "/projection")
    bursts = doc.root.findall("swathTiming/burstList/burst")
    tops = ptype == "SLC" and len(bursts) > 0
    if tops and burst is None:
        raise ProductFormatError(f"{mode} SLC annotation with {len(bursts)} bursts: pass "
                                 "burst=<index> to model one burst", path=doc.path,
                                 field="product/swathTiming/burstList")
    if burst is not None:
        if not tops:
            raise ProductFormatError("burst given but the product has no bursts",
                                     path=doc.path, field="product/swathTiming/burstList")
        if not 0 <= burst < len(bursts):
            raise ProductFormatError(f"burst {burst} asked; the product has {len(bursts)}",
                                     path=doc.path, field="product/swathTiming/burstList")
        lpb = doc.int("swathTiming/linesPerBurst")
        t_first = doc.time("azimuthTime", bursts[burst],
                           f"product/swathTiming/burstList/burst[{burst}]")
        keep = (grid["line"] >= burst * lpb) & (grid["line"] <= (burst + 1) * lpb)
        grid = {k: v[keep] for k, v in grid.items()}
        grid["line"] = grid["line"] - burst * lpb
        rows = lpb
    model = RangeDopplerModel(
        orbit, first_line_time=float(to_seconds(t_first, orbit.epoch)), line_interval=dt,
        rows=rows, cols=cols, wavelength_m=SPEED_OF_LIGHT / f0, look_side="right",
        height_range=(float(grid["height"].min()), float(grid["height"].max())), **kwargs)
    meta = {
        "mission": mission, "mode": mode, "product_type": ptype,
        "polarisation": doc.text("adsHeader/polarisation"),
        "pass": doc.text(f"{_PINFO}/pass"), "epoch": orbit.epoch,
        "first_line_time": t_first, "burst": burst, "geolocation_grid": grid,
        "range_sampling_rate_hz": fs, "first_pixel_time_s": tau0,
        "source": str(doc.path),
        "attribution": "Contains modified Copernicus Sentinel data",
    }
    log.info("read %s %s %s: %s", mission, mode, ptype, model)
    return model, meta


def _ground_range(doc: XmlAnnotation, orbit: Orbit) -> GroundRangeConversion:
    rel = "coordinateConversion/coordinateConversionList/coordinateConversion"
    nodes = doc.elements(rel)
    times, polys = [], []
    for i, node in enumerate(nodes):
        base = f"product/{rel}[{i}]"
        times.append(float(to_seconds(doc.time("azimuthTime", node, base), orbit.epoch)))
        gr0 = doc.float("gr0", node, base)
        coef = doc.floats("grsrCoefficients", node, base)
        polys.append(Polynomial1D(tuple(coef), reference=gr0))
    order = np.argsort(times)
    spacing = doc.float(f"{_INFO}/rangePixelSpacing")
    return GroundRangeConversion(tuple(np.array(times)[order]), tuple(polys[i] for i in order),
                                 ground_range_spacing_m=spacing)


def grid_image_coordinates(model: RangeDopplerModel, grid: dict) -> tuple[np.ndarray, np.ndarray]:
    """Exact (row, col) of geolocation-grid points from their annotated times.

    row from ``azimuth_time`` (the annotated integer ``line`` is rounded), col from
    ``slant_range_time`` (through the ground-range polynomials for GRD products): the
    reference a rigorous model should reproduce.
    """
    t = to_seconds(grid["azimuth_time"], model.orbit.epoch)
    rng = 0.5 * SPEED_OF_LIGHT * np.asarray(grid["slant_range_time"], np.float64)
    return model.row_of_time(t), model.col_of_range(rng, t)
