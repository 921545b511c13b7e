"""A real area's SAR product, whatever its format: the model, the image shape and its rows.

The area's ``products.sar_annotation`` is a TerraSAR-X L1B annotation XML
(:mod:`saropt.io.terrasarx`, pixels in ``products.sar``: an amplitude or complex GeoTIFF in
the annotation's orientation) or a SICD (:mod:`saropt.io.sicd`: a NITF holding its pixels,
``products.sar`` the same file or omitted; or the SICD XML with the complex GeoTIFF in
``products.sar``) or a Sentinel-1 StripMap SLC annotation (:mod:`saropt.io.sentinel1`,
``annotation/s1?-s[1-6]-slc-*.xml``, the measurement GeoTIFF in ``products.sar``; TOPS
bursts and GRD products are refused: the preprocessing writes a slant-range model) or an
ICEYE SLC HDF5 (:mod:`saropt.io.iceye_product`: the file holds the pixels, ``products.sar``
the same file or omitted; the ICEYE GRD GeoTIFF is refused for the same reason as
Sentinel-1 GRD). The format is detected from the content
(:func:`saropt.io.sicd.detect_sar_format`); everything after the preprocessing reads the
TerraSAR-X annotation the preprocessing writes, whatever came in.
"""

from __future__ import annotations

import os

import numpy as np

from saropt.errors import ProductFormatError
from saropt.io.sicd import (
    ICEYE_GRD,
    ICEYE_SLC,
    SENTINEL1,
    SICD_NITF,
    SICD_XML,
    TERRASARX,
    SicdRows,
    detect_sar_format,
    read_sicd,
)
from saropt.io.terrasarx import read_tsx_annotation

#: the ``products.sar_format`` names of the detected formats
FORMAT_FAMILY = {TERRASARX: "terrasarx", SICD_NITF: "sicd", SICD_XML: "sicd",
                 SENTINEL1: "sentinel1", ICEYE_SLC: "iceye", ICEYE_GRD: "iceye"}
#: Sentinel-1 StripMap beams (``adsHeader/mode``)
S1_STRIPMAP_MODES = ("S1", "S2", "S3", "S4", "S5", "S6")


def read_sar_product(annotation: str | os.PathLike):
    """(RangeDopplerModel, meta) of a TerraSAR-X annotation, a SICD, a Sentinel-1 StripMap
    SLC annotation or an ICEYE SLC; ``meta["format"]`` is the detected format
    (:data:`saropt.io.sicd.TERRASARX`, ``SICD_NITF``, ``SICD_XML``, ``SENTINEL1`` or
    ``ICEYE_SLC``). An ICEYE GRD is refused (:data:`saropt.io.iceye_product.GRD_REFUSAL`)."""
    fmt = detect_sar_format(annotation)
    if fmt in (ICEYE_SLC, ICEYE_GRD):
        return read_iceye(annotation, fmt)
    if fmt == TERRASARX:
        model, meta = read_tsx_annotation(annotation)
        meta["format"] = fmt
        return model, meta
    if fmt == SENTINEL1:
        return read_s1_stripmap(annotation)
    return read_sicd(annotation)


def read_s1_stripmap(annotation: str | os.PathLike):
    """(RangeDopplerModel, meta) of a Sentinel-1 StripMap SLC annotation, meta in the keys of
    :func:`saropt.io.terrasarx.read_tsx_annotation`; other modes and GRD are refused."""
    from saropt.io.sentinel1 import read_s1_annotation

    try:
        model, s1 = read_s1_annotation(annotation)
    except ProductFormatError as exc:
        if exc.field == "product/swathTiming/burstList":
            raise ProductFormatError(f"{exc.reason}; only StripMap SLC ({', '.join(S1_STRIPMAP_MODES)}) "
                                     "products are supported", path=annotation,
                                     field=exc.field) from None
        raise
    if s1["mode"] not in S1_STRIPMAP_MODES or s1["product_type"] != "SLC":
        raise ProductFormatError(f"mode {s1['mode']} {s1['product_type']}; only StripMap SLC "
                                 f"({', '.join(S1_STRIPMAP_MODES)} SLC) products are supported",
                                 path=annotation, field="product/adsHeader/mode")
    meta = {"mission": s1["mission"], "imaging_mode": s1["mode"],
            "polarisation": s1["polarisation"], "product_type": s1["product_type"],
            "orbit_direction": str(s1["pass"]).upper(), "scene_id": "",
            "image_file": "", "scene_average_height_m": float(np.mean(
                s1["geolocation_grid"]["height"])),
            "epoch": s1["epoch"], "first_line_time": s1["first_line_time"],
            "height_range": model.height_range, "source": s1["source"], "format": SENTINEL1}
    return model, meta


def read_iceye(product: str | os.PathLike, fmt: str | None = None):
    """(RangeDopplerModel, meta) of an ICEYE SLC HDF5 (meta as :func:`read_s1_stripmap`'s);
    a GRD is refused naming why."""
    from saropt.io.iceye_product import GRD_REFUSAL, read_iceye_slc_product

    fmt = fmt or detect_sar_format(product)
    if fmt == ICEYE_GRD:
        raise ProductFormatError(GRD_REFUSAL, path=product, field="PRODUCT_LEVEL")
    if fmt != ICEYE_SLC:
        raise ProductFormatError(f"format detected: {fmt}; expected an ICEYE SLC HDF5",
                                 path=product)
    model, meta = read_iceye_slc_product(product)
    meta["format"] = fmt
    return model, meta


def sar_image_shape(image: str | os.PathLike, meta: dict) -> tuple[int, int]:
    """(rows, cols) [px] of the SAR image in the model's orientation (azimuth, range)."""
    if meta["format"] in (TERRASARX, SENTINEL1):
        from saropt.io.raster_windows import raster_info

        return tuple(int(v) for v in raster_info(image)["shape"])  # type: ignore[return-value]
    if meta["format"] == ICEYE_SLC:
        from saropt.io.iceye_product import iceye_image_shape

        return iceye_image_shape(image)
    with SicdRows(image, meta) as rows:
        return rows.shape


def open_sar_rows(image: str | os.PathLike, meta: dict):
    """A row reader of the SAR image in the model's orientation (a context manager:
    ``reader(r0, r1) -> (r1 - r0, cols)``, amplitude or complex, with ``shape``)."""
    if meta["format"] in (TERRASARX, SENTINEL1):
        from saropt.io.raster_strips import RowReader

        return RowReader(image)
    if meta["format"] == ICEYE_SLC:
        from saropt.io.iceye_product import IceyeRows

        return IceyeRows(image)
    return SicdRows(image, meta)
