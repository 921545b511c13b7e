"""SICD products (NGA's Sensor Independent Complex Data, e.g. Capella / Umbra open data), read
with sarpy (the NGA reference implementation; NGA.STND.0024-1 v1.3).

A SICD is either a NITF file holding the complex pixels and the SICD XML in a data
extension segment, or the SICD XML alone with the pixels beside it in a complex GeoTIFF of
the SICD's orientation (``ImageData.NumRows`` x ``NumCols``: rows along range). The
geometry is mapped onto saropt's zero-Doppler model by
:func:`saropt.sensors.sicd_geometry.sicd_range_doppler_model` (which SICDs map, and how,
is stated there), and the mapping is checked at reading against sarpy's own projection
(:data:`MODEL_TOLERANCE_PX`). Pixels come in saropt's orientation (rows along azimuth in
increasing time, columns along slant range): SICD's transposed, its columns reversed
when ``TimeCAPoly`` decreases along them.

Formats are told apart by content (:func:`detect_sar_format`), and a file extension that
says otherwise (``.xml`` holding a NITF, ``.ntf`` holding XML) is refused.
"""

from __future__ import annotations

import contextlib
import logging
import os
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from saropt.errors import InputError, ProductFormatError, SaroptError
from saropt.sensors.range_doppler import RangeDopplerModel
from saropt.sensors.sicd_geometry import sicd_model_disagreement_px, sicd_range_doppler_model

log = logging.getLogger(__name__)

#: the formats :func:`detect_sar_format` names
TERRASARX, SICD_NITF, SICD_XML, SENTINEL1 = "terrasarx", "sicd-nitf", "sicd-xml", "sentinel1"
ICEYE_SLC, ICEYE_GRD = "iceye-slc", "iceye-grd"
#: file-type bytes that open a NITF 2.1 / NSIF 1.0 file
NITF_MAGIC = (b"NITF02.10", b"NSIF01.00")
#: extensions that promise a NITF, and those that promise XML
NITF_SUFFIXES, XML_SUFFIXES = (".ntf", ".nitf", ".nsf"), (".xml",)
#: largest disagreement between the zero-Doppler model and sarpy's projection of the SICD
#: accepted at reading [px] (the issue's figure; the synthetic SICD agrees to 1e-6 px)
MODEL_TOLERANCE_PX = 0.01


def _xml_root(path: Path) -> str | None:
    """The root tag (namespace dropped) of an XML file, or None when it is not XML."""
    try:
        for _, elem in ET.iterparse(path, events=("start",)):
            return elem.tag.rsplit("}", 1)[-1]
    except ET.ParseError:
        return None
    return None


def detect_sar_format(path: str | os.PathLike) -> str:
    """The format of a SAR product file from its content: :data:`TERRASARX`,
    :data:`SICD_NITF`, :data:`SICD_XML`, :data:`SENTINEL1` (a SAFE annotation XML),
    :data:`ICEYE_SLC` (HDF5) or :data:`ICEYE_GRD` (GeoTIFF; detected to be refused by name,
    :mod:`saropt.io.iceye_product`).

    Raises
    ------
    ProductFormatError
        the file is missing, is none of these (naming what it is: a NITF without SICD, an
        XML whose root is ..., an HDF5 without the ICEYE datasets, a TIFF without ICEYE
        tags, neither), or its extension promises another format.
    """
    p = Path(path)
    if not p.is_file():
        raise ProductFormatError("file not found; expected a TerraSAR-X annotation XML, a "
                                 "SICD (NITF or XML), a Sentinel-1 annotation XML or an "
                                 "ICEYE SLC HDF5", path=p)
    with open(p, "rb") as f:
        head = f.read(9)
    suffix = p.suffix.lower()
    from saropt.io.iceye_product import HDF5_MAGIC, TIFF_MAGIC, detect_iceye

    if head[:8] == HDF5_MAGIC or head[:4] in TIFF_MAGIC:
        fmt = ICEYE_SLC if detect_iceye(p, head) == "slc" else ICEYE_GRD
        if suffix in NITF_SUFFIXES + XML_SUFFIXES:
            raise ProductFormatError(f"the extension {suffix} says {suffix[1:].upper()} but "
                                     f"the content is not (format detected: {fmt})", path=p)
        return fmt
    if head in NITF_MAGIC:
        found = "NITF"
        from sarpy.io.complex.sicd import is_a

        with _quiet_sarpy():
            try:
                reader = is_a(str(p))
            except Exception as exc:  # sarpy raises many kinds on a damaged file
                raise ProductFormatError(f"NITF that sarpy cannot read as SICD ({exc})",
                                         path=p) from None
        if reader is None:
            raise ProductFormatError("a NITF file without a SICD data extension (sarpy finds "
                                     "no SICD in it); expected a SICD NITF", path=p)
        fmt = SICD_NITF
        if suffix in XML_SUFFIXES:
            raise ProductFormatError(f"the extension {suffix} says XML but the content is a "
                                     f"{found} (format detected: {fmt})", path=p)
        return fmt
    root = _xml_root(p)
    if root is None:
        raise ProductFormatError("neither XML, NITF, HDF5 nor TIFF; expected a TerraSAR-X "
                                 "annotation XML (level1Product), a SICD (NITF or XML), a "
                                 "Sentinel-1 annotation XML or an ICEYE SLC HDF5", path=p)
    if root == "level1Product":
        fmt = TERRASARX
    elif root == "SICD":
        fmt = SICD_XML
    elif root == "product":
        fmt = SENTINEL1
    else:
        raise ProductFormatError(f"XML with root <{root}>; expected <level1Product> (TerraSAR-X "
                                 "L1B annotation), <SICD> or <product> (Sentinel-1 annotation)",
                                 path=p, field=root)
    if suffix in NITF_SUFFIXES:
        raise ProductFormatError(f"the extension {suffix} says NITF but the content is XML "
                                 f"(format detected: {fmt})", path=p)
    return fmt


@contextlib.contextmanager
def _quiet_sarpy():
    """sarpy warns that its SICD classes are deprecated in favour of sarkit, and logs its
    validity notes at INFO: neither is the user's concern here."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        yield


def read_sicd_structure(path: str | os.PathLike, fmt: str | None = None):
    """The sarpy ``SICDType`` of a SICD NITF or XML (``fmt`` as detected, or detected here)."""
    p = Path(path)
    fmt = fmt or detect_sar_format(p)
    with _quiet_sarpy():
        try:
            if fmt == SICD_NITF:
                from sarpy.io.complex.sicd import SICDReader

                return SICDReader(str(p)).sicd_meta
            if fmt == SICD_XML:
                from sarpy.io.complex.sicd_elements.SICD import SICDType

                return SICDType.from_xml_file(str(p))
        except Exception as exc:  # sarpy's parse errors are of many kinds
            raise ProductFormatError(f"sarpy cannot read the SICD ({type(exc).__name__}: {exc})",
                                     path=p) from None
    raise ProductFormatError(f"format {fmt!r}; expected {SICD_NITF} or {SICD_XML}", path=p)


def read_sicd(path: str | os.PathLike, *, check: bool = True):
    """Read a SICD (NITF or XML) into a zero-Doppler range-Doppler model.

    Returns
    -------
    (RangeDopplerModel, meta) ; meta has the keys of
    :func:`saropt.io.terrasarx.read_tsx_annotation` (``mission`` is
    ``CollectionInfo.CollectorName``, ``imaging_mode`` its ``RadarMode.ModeType``,
    ``scene_average_height_m`` the SCP's height) and ``format``, ``flipped`` (rows are the
    SICD columns reversed), ``sicd_shape`` (NumRows, NumCols) and, with ``check``,
    ``sarpy_check`` (:func:`~saropt.sensors.sicd_geometry.sicd_model_disagreement_px`).

    Raises
    ------
    ProductFormatError
        not a SICD, a SICD sarpy cannot read, one that is no zero-Doppler image (naming the
        grid / algorithm found), or one whose model disagrees with sarpy's projection by more
        than :data:`MODEL_TOLERANCE_PX`.
    """
    p = Path(path)
    fmt = detect_sar_format(p)
    if fmt not in (SICD_NITF, SICD_XML):
        raise ProductFormatError(f"format detected: {fmt}; expected a SICD", path=p)
    sicd = read_sicd_structure(p, fmt)
    model, flipped = sicd_range_doppler_model(sicd, source=p)
    meta = _meta(sicd, model, p, fmt, flipped)
    if check:
        with _quiet_sarpy():
            try:
                agree = sicd_model_disagreement_px(sicd, model, flipped)
            except SaroptError as exc:  # e.g. no zero-Doppler solution: metadata inconsistent
                raise ProductFormatError(
                    f"the model of this SICD's metadata cannot be checked against sarpy's "
                    f"projection ({exc}); expected consistent RMA.INCA, Position and Grid "
                    "elements", path=p, field="RMA.INCA") from None
        meta["sarpy_check"] = agree
        worst = max(agree["image_to_ground_px"], agree["ground_to_image_px"])
        if not worst <= MODEL_TOLERANCE_PX:
            raise ProductFormatError(
                f"the zero-Doppler model of this SICD departs from sarpy's projection of it by "
                f"{worst:.3g} px over {agree['points']} points (heights {agree['heights_m']} m); "
                f"expected at most {MODEL_TOLERANCE_PX} px", path=p, field="RMA.INCA")
        log.info("SICD %s: the model agrees with sarpy's projection to %.2e px", p, worst)
    log.info("read SICD %s: %s", p, model)
    return model, meta


def _meta(sicd, model: RangeDopplerModel, path: Path, fmt: str, flipped: bool) -> dict:
    ci = sicd.CollectionInfo
    vel = sicd.Position.ARPPoly.derivative_eval(model.first_line_time, der_order=1)
    pos = sicd.Position.ARPPoly(model.first_line_time)
    # ascending: moving north, i.e. the velocity has a positive component along +z of ECEF
    # projected on the local north (z alone is enough away from the poles)
    north = float(np.dot(vel, [0.0, 0.0, 1.0]) - np.dot(vel, pos) * pos[2] / np.dot(pos, pos))
    pol = getattr(sicd.ImageFormation, "TxRcvPolarizationProc", None) or ""
    return {
        "mission": str(getattr(ci, "CollectorName", None) or "SICD"),
        "imaging_mode": str(getattr(ci.RadarMode, "ModeType", None) or ""),
        "polarisation": pol.replace(":", ""),
        "product_type": "SICD",
        "orbit_direction": "ASCENDING" if north > 0 else "DESCENDING",
        "scene_id": str(getattr(ci, "CoreName", None) or ""),
        "image_file": path.name,
        "scene_average_height_m": float(sicd.GeoData.SCP.LLH.HAE),
        "epoch": model.orbit.epoch,
        "first_line_time": model.orbit.epoch + np.timedelta64(int(round(model.first_line_time * 1e9)),
                                                              "ns"),
        "height_range": None, "source": str(path), "format": fmt, "flipped": bool(flipped),
        "sicd_shape": (int(sicd.ImageData.NumRows), int(sicd.ImageData.NumCols)),
    }


class SicdRows:
    """Rows of a SICD image in saropt's orientation: ``reader(r0, r1) -> complex64 (r1 - r0,
    cols)`` (as :class:`saropt.io.raster_strips.RowReader`; ``shape`` is set on entering).

    Parameters
    ----------
    image : the SICD NITF, or the complex GeoTIFF beside a SICD XML (NumRows x NumCols).
    meta : :func:`read_sicd`'s meta of the product (``format``, ``flipped``, ``sicd_shape``).
    """

    def __init__(self, image: str | os.PathLike, meta: dict):
        self.path = Path(image)
        self.format = meta["format"]
        self.flipped = bool(meta["flipped"])
        self.sicd_shape = tuple(meta["sicd_shape"])
        self.shape = (self.sicd_shape[1], self.sicd_shape[0])
        self._stack = contextlib.ExitStack()
        self._read = None

    def __enter__(self):  # -> Self
        if self.format == SICD_NITF:
            from sarpy.io.complex.sicd import SICDReader

            with _quiet_sarpy():
                reader = SICDReader(str(self.path))
            self._stack.callback(reader.close)
            size = tuple(int(v) for v in reader.get_data_size_as_tuple()[0])

            def read(c0, c1):
                with _quiet_sarpy():
                    return reader[:, c0:c1]
        else:
            from saropt.io.raster_windows import WindowReader

            win = self._stack.enter_context(WindowReader(self.path))
            size = tuple(int(v) for v in win.shape)

            def read(c0, c1):
                return win(0, size[0], c0, c1)
        if size != self.sicd_shape:
            self._stack.close()
            raise InputError(f"image is {size[0]} x {size[1]} px (rows x columns), the SICD "
                             f"says {self.sicd_shape[0]} x {self.sicd_shape[1]} "
                             "(ImageData.NumRows x NumCols)", path=self.path, field="shape")
        self._read = read
        return self

    def __exit__(self, *exc) -> None:
        self._stack.close()
        self._read = None

    def __call__(self, r0: int, r1: int) -> np.ndarray:
        r0, r1 = int(r0), int(r1)
        if not 0 <= r0 < r1 <= self.shape[0]:
            raise InputError(f"rows {r0}:{r1} are not inside the {self.shape[0]} rows of the "
                             "image", path=self.path, field="window")
        assert self._read is not None, "use SicdRows inside a with block"
        n = self.shape[0]
        c0, c1 = (n - r1, n - r0) if self.flipped else (r0, r1)
        block = np.asarray(self._read(c0, c1)).T
        if self.flipped:
            block = block[::-1]
        return np.ascontiguousarray(block.astype(np.complex64, copy=False))
