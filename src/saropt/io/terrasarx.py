"""TerraSAR-X / TanDEM-X / PAZ L1B main annotation (``level1Product``) reader and writer.

Element names follow the public "TerraSAR-X Basic Product Specification Document"
(DLR, TX-GS-DD-3302, section 4 "Level 1b product annotation"), as read by sarpy's and
OTB's TerraSAR-X readers. Used by this project:

=====================================================================  ==================
element (under ``level1Product/``)                                     meaning
=====================================================================  ==================
``generalHeader/mission``                                              TSX-1, TDX-1, PAZ-1
``productInfo/missionInfo/orbitDirection``                             ASCENDING / DESC.
``productInfo/acquisitionInfo/imagingMode``                            SM, SL, HS, ST
``productInfo/acquisitionInfo/lookDirection``                          RIGHT / LEFT
``productInfo/acquisitionInfo/polarisationMode`` / ``polarisationList/polLayer``
``productInfo/productVariantInfo/productType``                         e.g. SSC
``productInfo/imageDataInfo/imageRaster/numberOfRows``                 azimuth lines
``productInfo/imageDataInfo/imageRaster/numberOfColumns``              range samples
``productInfo/imageDataInfo/imageRaster/rowSpacing`` (units="s")       two-way range time
                                                                       between samples
``productInfo/imageDataInfo/imageRaster/columnSpacing`` (units="s")    azimuth time
                                                                       between lines
``productInfo/sceneInfo/start/timeUTC``                                zero-Doppler time
                                                                       of row 0
``productInfo/sceneInfo/stop/timeUTC``                                 ... of the last row
``productInfo/sceneInfo/rangeTime/firstPixel`` / ``lastPixel``         two-way range time
``productInfo/sceneInfo/sceneAverageHeight``                           [m]
``productComponents/imageData/file/location/filename``                 image file
``platform/orbit/orbitHeader/numStateVectors``
``platform/orbit/stateVec`` (``timeUTC posX posY posZ velX velY velZ``) ECEF (WGS84)
``instrument/radarParameters/centerFrequency``                         [Hz]
=====================================================================  ==================

Note the specification's naming: "row spacing" is the spacing *along* a row (range, in
two-way time for SSC products) and "column spacing" the spacing along a column (azimuth
time); rows are azimuth lines, as in this project. Only zero-Doppler slant-range (SSC-like)
geometry is modelled; a ``rowSpacing`` in metres with ``setup/orderInfo/projection``
GROUNDRANGE is refused with a :class:`ProductFormatError`.

Times are written with nanoseconds (``xs:dateTime`` allows any number of fractional
digits), so a model written and read back is the same model to 1 ns (1e-5 row).
"""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET

import numpy as np

from saropt.errors import InputError, OutsideValidityError, ProductFormatError
from saropt.geodesy import SPEED_OF_LIGHT
from saropt.io._xml import XmlAnnotation
from saropt.io.atomic import atomic_path
from saropt.sensors.orbit import Orbit, to_datetime64, to_seconds
from saropt.sensors.range_doppler import RangeDopplerModel

log = logging.getLogger(__name__)

ROOT = "level1Product"
_RASTER = "productInfo/imageDataInfo/imageRaster"
_SCENE = "productInfo/sceneInfo"
_ACQ = "productInfo/acquisitionInfo"
_STATEVEC = "platform/orbit/stateVec"

#: metadata written when ``meta`` does not give them
DEFAULT_META = {
    "mission": "TSX-1", "imaging_mode": "SL", "polarisation": "HH", "product_type": "SSC",
    "orbit_direction": "ASCENDING", "scene_id": "saropt", "image_file": "IMAGEDATA/sar.tif",
    "scene_average_height_m": 0.0,
}


def read_tsx_annotation(path):
    """Read a TerraSAR-X L1B main annotation XML into a range-Doppler model.

    Returns
    -------
    (RangeDopplerModel, meta) ; meta has ``mission``, ``imaging_mode``, ``polarisation``,
    ``product_type``, ``orbit_direction``, ``scene_id``, ``image_file``,
    ``scene_average_height_m``, ``epoch`` and ``first_line_time`` (datetime64),
    ``source``, and ``height_range`` where the file's saropt extension element gives one.

    Raises
    ------
    ProductFormatError
        naming the element path (``level1Product/...``) that is missing or malformed.
    """
    doc = XmlAnnotation(path, expected_root=ROOT)
    vecs = doc.elements(_STATEVEC)
    times, pos, vel = [], [], []
    for i, node in enumerate(vecs):
        base = f"{ROOT}/{_STATEVEC}[{i}]"
        times.append(doc.time("timeUTC", node, base))
        pos.append([doc.float(f"pos{c}", node, base) for c in "XYZ"])
        vel.append([doc.float(f"vel{c}", node, base) for c in "XYZ"])
    try:
        orbit = Orbit.from_datetimes(np.array(times, "datetime64[ns]"), np.array(pos),
                                     np.array(vel), source=str(doc.path))
    except InputError as exc:  # re-raise naming the element
        raise ProductFormatError(str(exc).split(": ", 1)[-1], path=doc.path,
                                 field=f"{ROOT}/{_STATEVEC}") from None
    rows = doc.int(f"{_RASTER}/numberOfRows")
    cols = doc.int(f"{_RASTER}/numberOfColumns")
    for name, val in (("numberOfRows", rows), ("numberOfColumns", cols)):
        if val < 1:
            raise ProductFormatError(f"{val}; expected a positive integer", path=doc.path,
                                     field=f"{ROOT}/{_RASTER}/{name}")
    row_sp = doc.float(f"{_RASTER}/rowSpacing")
    col_sp = doc.float(f"{_RASTER}/columnSpacing")
    for name, val in (("rowSpacing", row_sp), ("columnSpacing", col_sp)):
        units = doc.element(f"{_RASTER}/{name}").get("units", "s")
        if units != "s":
            raise ProductFormatError(f"units {units!r}; only zero-Doppler slant-range (SSC) "
                                     "products with spacings in seconds are supported",
                                     path=doc.path, field=f"{ROOT}/{_RASTER}/{name}")
        if val <= 0:
            raise ProductFormatError(f"{val!r}; expected a positive spacing [s]",
                                     path=doc.path, field=f"{ROOT}/{_RASTER}/{name}")
    t_start = doc.time(f"{_SCENE}/start/timeUTC")
    tau0 = doc.float(f"{_SCENE}/rangeTime/firstPixel")
    if tau0 <= 0:
        raise ProductFormatError(f"{tau0!r}; expected a positive two-way range time [s]",
                                 path=doc.path, field=f"{ROOT}/{_SCENE}/rangeTime/firstPixel")
    f0 = doc.float("instrument/radarParameters/centerFrequency")
    if f0 <= 0:
        raise ProductFormatError(f"{f0!r}; expected a positive frequency [Hz]", path=doc.path,
                                 field=f"{ROOT}/instrument/radarParameters/centerFrequency")
    look = doc.text(f"{_ACQ}/lookDirection").upper()
    if look not in ("RIGHT", "LEFT"):
        raise ProductFormatError(f"{look!r}; expected RIGHT or LEFT", path=doc.path,
                                 field=f"{ROOT}/{_ACQ}/lookDirection")
    hr_node = doc.root.find("saroptExtension/heightRange")
    height_range = None
    if hr_node is not None:
        base = f"{ROOT}/saroptExtension/heightRange"
        height_range = (doc.float("min", hr_node, base), doc.float("max", hr_node, base))
    try:
        model = RangeDopplerModel(
            orbit, first_line_time=float(to_seconds(t_start, orbit.epoch)),
            line_interval=col_sp, rows=rows, cols=cols, wavelength_m=SPEED_OF_LIGHT / f0,
            first_pixel_time_s=tau0, range_sampling_rate_hz=1.0 / row_sp,
            look_side=look.lower(), height_range=height_range)
    except (InputError, OutsideValidityError) as exc:  # scene outside the orbit, ...
        raise ProductFormatError(f"{exc}", path=doc.path, field=f"{ROOT}/{_SCENE}/start/"
                                 "timeUTC") from None
    meta = {
        "mission": doc.text("generalHeader/mission"),
        "imaging_mode": doc.text(f"{_ACQ}/imagingMode"),
        "polarisation": _optional(doc, f"{_ACQ}/polarisationList/polLayer",
                                  _optional(doc, f"{_ACQ}/polarisationMode", "")),
        "product_type": _optional(doc, "productInfo/productVariantInfo/productType", ""),
        "orbit_direction": doc.text("productInfo/missionInfo/orbitDirection"),
        "scene_id": _optional(doc, f"{_SCENE}/sceneID", ""),
        "image_file": _optional(doc, "productComponents/imageData/file/location/filename", ""),
        "scene_average_height_m": float(_optional(doc, f"{_SCENE}/sceneAverageHeight", "0")),
        "epoch": orbit.epoch, "first_line_time": t_start, "height_range": height_range,
        "source": str(doc.path),
    }
    log.info("read TerraSAR-X annotation %s: %s", doc.path, model)
    return model, meta


def _optional(doc: XmlAnnotation, rel: str, default: str) -> str:
    node = doc.root.find(rel)
    text = "" if node is None else (node.text or "").strip()
    return text or default


def _time_text(seconds: float, epoch) -> str:
    return str(to_datetime64(seconds, epoch)) + "Z"


def _sub(parent: ET.Element, tag: str, text=None, **attrib) -> ET.Element:
    node = ET.SubElement(parent, tag, {k: str(v) for k, v in attrib.items()})
    if text is not None:
        node.text = repr(float(text)) if isinstance(text, (float, np.floating)) else str(text)
    return node


def tsx_annotation_tree(model: RangeDopplerModel, meta: dict | None = None) -> ET.ElementTree:
    """The ``level1Product`` XML tree of a slant-range zero-Doppler model (see module doc)."""
    if model.ground_range is not None or model.doppler_centroid is not None:
        raise InputError("only zero-Doppler slant-range models can be written as TerraSAR-X "
                         "SSC annotation", field="model")
    m: dict = dict(DEFAULT_META)
    m.update({k: v for k, v in (meta or {}).items() if v is not None})
    orbit, epoch = model.orbit, model.orbit.epoch
    rows, cols = model.shape
    near_m, spacing_m = model.near_range_m, model.range_pixel_spacing_m
    assert near_m is not None and spacing_m is not None  # slant range: the model has both
    tau0 = 2.0 * near_m / SPEED_OF_LIGHT
    dtau = 2.0 * spacing_m / SPEED_OF_LIGHT
    root = ET.Element(ROOT)
    gh = _sub(root, "generalHeader")
    _sub(gh, "mission", m["mission"])
    _sub(gh, "generationSystem", "saropt", version="0.1.0")
    pi = _sub(root, "productInfo")
    mi = _sub(pi, "missionInfo")
    _sub(mi, "mission", m["mission"])
    _sub(mi, "orbitDirection", m["orbit_direction"])
    acq = _sub(pi, "acquisitionInfo")
    _sub(acq, "imagingMode", m["imaging_mode"])
    _sub(acq, "lookDirection", model.look_side.upper())
    _sub(acq, "polarisationMode", "SINGLE")
    _sub(_sub(acq, "polarisationList"), "polLayer", m["polarisation"])
    pv = _sub(pi, "productVariantInfo")
    _sub(pv, "productType", m["product_type"])
    _sub(pv, "productVariant", "SSC")
    ir = _sub(_sub(pi, "imageDataInfo"), "imageRaster")
    _sub(ir, "numberOfRows", rows)
    _sub(ir, "numberOfColumns", cols)
    _sub(ir, "rowSpacing", float(dtau), units="s")
    _sub(ir, "columnSpacing", float(model.line_interval), units="s")
    si = _sub(pi, "sceneInfo")
    _sub(si, "sceneID", m["scene_id"])
    _sub(_sub(si, "start"), "timeUTC", _time_text(model.first_line_time, epoch))
    _sub(_sub(si, "stop"), "timeUTC", _time_text(float(model.azimuth_time(rows - 1)), epoch))
    rt = _sub(si, "rangeTime")
    _sub(rt, "firstPixel", float(tau0))
    _sub(rt, "lastPixel", float(tau0 + (cols - 1) * dtau))
    _sub(si, "sceneAverageHeight", float(m["scene_average_height_m"]))
    pc = _sub(root, "productComponents")
    loc = _sub(_sub(_sub(pc, "imageData", layerIndex=1), "file"), "location")
    _sub(loc, "filename", m["image_file"])
    ps = _sub(_sub(root, "productSpecific"), "complexImageInfo")
    _sub(ps, "imageCoordinateType", "ZERODOPPLER")
    _sub(_sub(ps, "projectedSpacingRange"), "slantRange", float(spacing_m))
    setup = _sub(_sub(root, "setup"), "orderInfo")
    _sub(setup, "projection", "SLANTRANGE")
    orb = _sub(_sub(root, "platform"), "orbit")
    oh = _sub(orb, "orbitHeader")
    _sub(oh, "numStateVectors", orbit.times.size)
    _sub(_sub(oh, "firstStateTime"), "firstStateTimeUTC", _time_text(orbit.times[0], epoch))
    _sub(_sub(oh, "lastStateTime"), "lastStateTimeUTC", _time_text(orbit.times[-1], epoch))
    for i, t in enumerate(orbit.times):
        sv = _sub(orb, "stateVec", num=i + 1, maneuver="false", qualInd="0")
        _sub(sv, "timeUTC", _time_text(t, epoch))
        for j, c in enumerate("XYZ"):
            _sub(sv, f"pos{c}", float(orbit.positions[i, j]))
        for j, c in enumerate("XYZ"):
            _sub(sv, f"vel{c}", float(orbit.velocities[i, j]))
    radar = _sub(_sub(root, "instrument"), "radarParameters")
    _sub(radar, "centerFrequency", float(SPEED_OF_LIGHT / model.wavelength_m))
    if model.height_range is not None:
        ext = _sub(root, "saroptExtension")
        hr = _sub(ext, "heightRange", units="m")
        _sub(hr, "min", float(model.height_range[0]))
        _sub(hr, "max", float(model.height_range[1]))
    tree = ET.ElementTree(root)
    ET.indent(tree, space="  ")
    return tree


def write_tsx_annotation(path, model: RangeDopplerModel, meta: dict | None = None) -> None:
    """Write ``model`` (and ``meta``, keys as returned by :func:`read_tsx_annotation`) as a
    TerraSAR-X L1B main annotation XML, atomically."""
    tree = tsx_annotation_tree(model, meta)
    with atomic_path(path) as tmp:
        tree.write(tmp, encoding="UTF-8", xml_declaration=True)
    log.info("wrote TerraSAR-X annotation %s", path)
