"""Write a saropt zero-Doppler SAR image as a Sentinel-1 StripMap SLC-like SAFE product.

A test and tooling helper, not part of the pipeline: it turns the synthetic scene's SAR
(``results/{area}/scene/sar.xml`` + ``sar.tif``) into the product a Sentinel-1 user brings,
so a ``kind: real`` area can be run on it (``tests/workflow/test_product_areas.py``). The
structure is the real product's (ESA, "Sentinel-1 Product Specification" S1-RS-MDA-52-7441,
section 6.2; element paths, order and number formats as in the real S3 SLC annotation of
shared/data/sar/sentinel1, which the tests compare it with); the content is the scene's:

- ``<name>.SAFE/annotation/s1a-s1-slc-<pol>-<start>-<stop>-<orbit>-<datatake>-001.xml``:
  ``adsHeader``, ``generalAnnotation/productInformation`` (projection Slant Range,
  ``rangeSamplingRate``, ``radarFrequency``: the scene's, X-band, not C-band),
  ``generalAnnotation/orbitList`` (the scene's state vectors as they are: the reader
  interpolates them as the scene does, 8-point Lagrange),
  ``imageAnnotation/imageInformation`` (first line time, ``azimuthTimeInterval``,
  ``slantRangeTime``, size), ``swathTiming`` without bursts (StripMap),
  ``geolocationGrid`` (:data:`GRID_LINES` x :data:`GRID_PIXELS` points localized by the
  model at the scene's mean height), empty ``coordinateConversion`` and ``swathMerging``;
- ``<name>.SAFE/measurement/<same name>.tiff``: CInt16 samples ("16 bit Signed Integer",
  as the real product) with a seeded random phase, times 2^k (:func:`dn_scale`, so the
  int16 rounding stays below 1/2^k of the amplitude; the pipeline is blind to a constant
  scale), and the geolocation grid as GCPs (EPSG:4326), as ESA's measurement files carry.

Not written (the pipeline reads none of them): ``manifest.safe``, the calibration and
noise annotations (a beta-nought LUT would hold the 2^k), Doppler centroid, antenna
pattern, attitude, downlink and quality records. Times are written as the real product
writes them, to the microsecond: the first line moves by up to 0.5 us against the scene
(``tests/workflow/test_product_areas.py`` measures what that costs in pixels).

Usage::

    python3 tools/s1_writer.py results/tiny/scene/sar.xml results/tiny/scene/sar.tif out/
"""

from __future__ import annotations

import argparse
import logging
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from saropt.geodesy import SPEED_OF_LIGHT, WGS84_A, WGS84_B, geodetic_to_ecef
from saropt.io.atomic import atomic_path
from saropt.io.raster import read_raster
from saropt.io.terrasarx import read_tsx_annotation
from saropt.sensors.orbit import to_datetime64
from saropt.sensors.range_doppler import RangeDopplerModel

log = logging.getLogger(__name__)

#: geolocation grid lines and pixels (the real S3 product: 45 x 21 over 36895 x 18998 px)
GRID_LINES, GRID_PIXELS = 10, 21
#: the largest int16 sample [DN]
INT16_MAX = 32767
#: beam (``adsHeader/mode``, ``swath``) written: S1 has the smallest incidence of the six
BEAM = "S1"
#: a made-up absolute orbit and data-take id (only their format is the real one)
ABSOLUTE_ORBIT, DATATAKE_ID = 1, 1


def s1_time(seconds: float, epoch) -> str:
    """A time as Sentinel-1 annotations write it: ISO 8601, microseconds, no zone."""
    ns = to_datetime64(seconds, epoch).astype("datetime64[ns]").astype(np.int64)
    us = (int(ns) + 500) // 1000
    return str(np.datetime64(us, "us"))


def _num(value: float) -> str:
    return f"{float(value):.15e}"


def _sub(parent: ET.Element, tag: str, text=None, **attrib) -> ET.Element:
    node = ET.SubElement(parent, tag, {k: str(v) for k, v in attrib.items()})
    if text is not None:
        node.text = _num(text) if isinstance(text, (float, np.floating)) else str(text)
    return node


def geolocation_grid(model: RangeDopplerModel, height_m: float) -> dict[str, np.ndarray]:
    """The grid points (``line``, ``pixel`` integers, ``lon``, ``lat`` [deg], ``height``
    [m], ``incidence`` and ``elevation`` [deg]) localized by ``model`` at ``height_m``."""
    rows, cols = model.shape
    lines = np.unique(np.round(np.linspace(0, rows - 1, GRID_LINES)).astype(int))
    pixels = np.unique(np.round(np.linspace(0, cols - 1, GRID_PIXELS)).astype(int))
    line, pixel = (a.ravel() for a in np.meshgrid(lines, pixels, indexing="ij"))
    h = np.full(line.shape, float(height_m))
    lon, lat = model.localize(line.astype(float), pixel.astype(float), h)
    geo = model.look_geometry(line.astype(float), pixel.astype(float), h)
    nadir = -geo.position / np.linalg.norm(geo.position, axis=-1, keepdims=True)
    elevation = np.degrees(np.arccos(np.clip(np.sum(geo.look * nadir, axis=-1), -1, 1)))
    return {"line": line, "pixel": pixel, "lon": lon, "lat": lat, "height": h,
            "incidence": np.asarray(model.incidence_angle(line, pixel, h), float),
            "elevation": elevation}


def _heading_deg(model: RangeDopplerModel, t: float) -> float:
    """Platform heading [deg from north, clockwise, in (-180, 180]] at time ``t``."""
    state = model.orbit.state(t)
    pos, vel = (np.asarray(a, float).ravel() for a in (state.position, state.velocity))
    lon, lat = np.arctan2(pos[1], pos[0]), np.arctan2(pos[2], np.hypot(pos[0], pos[1]))
    east = np.array([-np.sin(lon), np.cos(lon), 0.0])
    north = np.array([-np.sin(lat) * np.cos(lon), -np.sin(lat) * np.sin(lon), np.cos(lat)])
    return float(np.degrees(np.arctan2(vel @ east, vel @ north)))


def annotation_tree(model: RangeDopplerModel, *, height_m: float, polarisation: str = "HH",
                    orbit_pass: str = "DESCENDING", mission: str = "S1A") -> ET.ElementTree:
    """The ``product`` annotation of a slant-range zero-Doppler model (see module doc)."""
    if model.ground_range is not None or model.doppler_centroid is not None:
        raise ValueError("only a zero-Doppler slant-range model maps to a Sentinel-1 SLC")
    if model.line_interval <= 0 or model.look_side != "right":
        raise ValueError("Sentinel-1 SLC lines go forward in time and look right")
    rows, cols = model.shape
    assert model.near_range_m is not None and model.range_pixel_spacing_m is not None
    epoch, orbit = model.orbit.epoch, model.orbit
    t0, t1 = model.first_line_time, float(model.azimuth_time(rows - 1))
    start, stop = s1_time(t0, epoch), s1_time(t1, epoch)
    grid = geolocation_grid(model, height_m)
    pol = polarisation.upper()
    root = ET.Element("product")
    ads = _sub(root, "adsHeader")
    for tag, val in (("missionId", mission), ("productType", "SLC"), ("polarisation", pol),
                     ("mode", BEAM), ("swath", BEAM), ("startTime", start),
                     ("stopTime", stop), ("absoluteOrbitNumber", ABSOLUTE_ORBIT),
                     ("missionDataTakeId", DATATAKE_ID), ("imageNumber", "001")):
        _sub(ads, tag, val)
    gen = _sub(root, "generalAnnotation")
    pinfo = _sub(gen, "productInformation")
    _sub(pinfo, "pass", orbit_pass.capitalize())
    _sub(pinfo, "platformHeading", _heading_deg(model, 0.5 * (t0 + t1)))
    _sub(pinfo, "projection", "Slant Range")
    _sub(pinfo, "rangeSamplingRate", 0.5 * SPEED_OF_LIGHT / model.range_pixel_spacing_m)
    _sub(pinfo, "radarFrequency", SPEED_OF_LIGHT / model.wavelength_m)
    _sub(pinfo, "azimuthSteeringRate", 0.0)
    olist = _sub(gen, "orbitList", count=orbit.times.size)
    for i, t in enumerate(orbit.times):
        node = _sub(olist, "orbit")
        _sub(node, "time", s1_time(t, epoch))
        _sub(node, "frame", "Earth Fixed")
        for name, vec in (("position", orbit.positions[i]), ("velocity", orbit.velocities[i])):
            sub = _sub(node, name)
            for c, v in zip("xyz", vec):
                _sub(sub, c, float(v))
    img = _sub(root, "imageAnnotation")
    info = _sub(img, "imageInformation")
    _sub(info, "productFirstLineUtcTime", start)
    _sub(info, "productLastLineUtcTime", stop)
    _sub(info, "slantRangeTime", 2.0 * model.near_range_m / SPEED_OF_LIGHT)
    _sub(info, "pixelValue", "Complex")
    _sub(info, "outputPixels", "16 bit Signed Integer")
    _sub(info, "rangePixelSpacing", model.range_pixel_spacing_m)
    mid = (rows // 2, cols // 2)
    a = geodetic_to_ecef(*model.localize(mid[0] - 0.5, mid[1], height_m), height_m)
    b = geodetic_to_ecef(*model.localize(mid[0] + 0.5, mid[1], height_m), height_m)
    _sub(info, "azimuthPixelSpacing", float(np.linalg.norm(np.subtract(b, a))))
    _sub(info, "azimuthTimeInterval", model.line_interval)
    _sub(info, "azimuthFrequency", 1.0 / model.line_interval)
    _sub(info, "numberOfSamples", cols)
    _sub(info, "numberOfLines", rows)
    _sub(info, "incidenceAngleMidSwath", float(model.incidence_angle(*mid, height_m)))
    proc = _sub(img, "processingInformation")
    _sub(proc, "ellipsoidName", "WGS84")
    _sub(proc, "ellipsoidSemiMajorAxis", float(WGS84_A))
    _sub(proc, "ellipsoidSemiMinorAxis", float(WGS84_B))
    timing = _sub(root, "swathTiming")
    _sub(timing, "linesPerBurst", 0)
    _sub(timing, "samplesPerBurst", 0)
    _sub(timing, "burstList", count=0)
    plist = _sub(_sub(root, "geolocationGrid"), "geolocationGridPointList",
                 count=grid["line"].size)
    for k in range(grid["line"].size):
        pt = _sub(plist, "geolocationGridPoint")
        line, pixel = int(grid["line"][k]), int(grid["pixel"][k])
        _sub(pt, "azimuthTime", s1_time(float(model.azimuth_time(line)), epoch))
        _sub(pt, "slantRangeTime", 2.0 * float(model.slant_range(pixel)) / SPEED_OF_LIGHT)
        _sub(pt, "line", line)
        _sub(pt, "pixel", pixel)
        for tag, key in (("latitude", "lat"), ("longitude", "lon"), ("height", "height"),
                         ("incidenceAngle", "incidence"), ("elevationAngle", "elevation")):
            _sub(pt, tag, float(grid[key][k]))
    _sub(_sub(root, "coordinateConversion"), "coordinateConversionList", count=0)
    _sub(_sub(root, "swathMerging"), "swathMergeList", count=0)
    tree = ET.ElementTree(root)
    ET.indent(tree, space="  ")
    return tree


def dn_scale(amplitude: np.ndarray) -> int:
    """The largest power of two that keeps ``amplitude`` (and so I and Q) within int16."""
    peak = float(np.nanmax(np.abs(amplitude)))
    return 2 ** max(int(np.floor(np.log2(INT16_MAX / peak))), 0) if peak > 0 else 1


def product_name(model: RangeDopplerModel, polarisation: str, mission: str = "S1A") -> str:
    """The file stem ``s1a-s1-slc-hh-<start>-<stop>-<orbit>-<datatake>-001`` (lower case)."""
    epoch = model.orbit.epoch
    stamp = [s1_time(t, epoch)[:19].replace("-", "").replace(":", "").lower()
             for t in (model.first_line_time, float(model.azimuth_time(model.shape[0] - 1)))]
    return (f"{mission.lower()}-{BEAM.lower()}-slc-{polarisation.lower()}-{stamp[0]}-{stamp[1]}-"
            f"{ABSOLUTE_ORBIT:06d}-{DATATAKE_ID:06x}-001")


def write_s1_product(out_dir, model: RangeDopplerModel, amplitude: np.ndarray, *,
                     height_m: float, seed: int = 0, polarisation: str = "HH",
                     orbit_pass: str = "DESCENDING") -> tuple[Path, Path]:
    """Write ``amplitude`` ((rows, cols): azimuth, range) with ``model`` as a SAFE folder in
    ``out_dir``; returns (annotation XML, measurement GeoTIFF)."""
    import rasterio
    from rasterio.control import GroundControlPoint

    from tools.sicd_writer import complex_pixels

    if tuple(amplitude.shape) != tuple(model.shape):
        raise ValueError(f"image {amplitude.shape} px, model {model.shape} px")
    tree = annotation_tree(model, height_m=height_m, polarisation=polarisation,
                           orbit_pass=orbit_pass)
    stem = product_name(model, polarisation)
    start = stem.split("-")[4].upper()
    safe = Path(out_dir) / f"S1A_{BEAM}_SLC__1SS{polarisation[0].upper()}_{start}_{start}_" \
                           f"{ABSOLUTE_ORBIT:06d}_{DATATAKE_ID:06X}_0000.SAFE"
    xml, tiff = safe / "annotation" / f"{stem}.xml", safe / "measurement" / f"{stem}.tiff"
    for p in (xml, tiff):
        p.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(xml) as tmp:
        tree.write(tmp, encoding="UTF-8", xml_declaration=True)
    scale = dn_scale(amplitude)
    pixels = complex_pixels(np.asarray(amplitude, np.float64) * scale, seed)
    dn = np.round(pixels.real) + 1j * np.round(pixels.imag)
    grid = geolocation_grid(model, height_m)
    gcps = [GroundControlPoint(row=float(r), col=float(c), x=float(x), y=float(y), z=float(z))
            for r, c, x, y, z in zip(grid["line"], grid["pixel"], grid["lon"], grid["lat"],
                                     grid["height"])]
    rows, cols = model.shape
    with atomic_path(tiff) as tmp:
        with rasterio.open(tmp, "w", driver="GTiff", width=cols, height=rows, count=1,
                           dtype="complex_int16", gcps=gcps, crs="EPSG:4326") as ds:
            ds.write(dn.astype(np.complex64), 1)
    log.info("wrote Sentinel-1 SLC-like %s (%d x %d px, DN = amplitude x %d)", safe, rows,
             cols, scale)
    return xml, tiff


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("annotation", help="TerraSAR-X annotation of the model (scene/sar.xml)")
    ap.add_argument("image", help="the SAR amplitude GeoTIFF (scene/sar.tif)")
    ap.add_argument("output", help="folder to write the .SAFE folder in")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random phase")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    model, meta = read_tsx_annotation(args.annotation)
    amplitude, _ = read_raster(args.image)
    write_s1_product(args.output, model, amplitude,
                     height_m=float(meta["scene_average_height_m"]), seed=args.seed,
                     polarisation=str(meta["polarisation"] or "HH"),
                     orbit_pass=str(meta["orbit_direction"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
