"""A real area's SAR product, whatever its format: the model, the image shape and its rows.

The area's ``products.sar_annotation`` is a TerraSAR-X L1B annotation XML
(:mod:`saropt.io.terrasarx`, pixels in ``products.sar``: an amplitude or complex GeoTIFF in
the annotation's orientation) or a SICD (:mod:`saropt.io.sicd`: a NITF holding its pixels,
``products.sar`` the same file or omitted; or the SICD XML with the complex GeoTIFF in
``products.sar``). The format is detected from the content
(:func:`saropt.io.sicd.detect_sar_format`); everything after the preprocessing reads the
TerraSAR-X annotation the preprocessing writes, whatever came in.
"""

from __future__ import annotations

import os

from saropt.io.sicd import SICD_NITF, SICD_XML, TERRASARX, SicdRows, detect_sar_format, read_sicd
from saropt.io.terrasarx import read_tsx_annotation

#: the ``products.sar_format`` names of the detected formats
FORMAT_FAMILY = {TERRASARX: "terrasarx", SICD_NITF: "sicd", SICD_XML: "sicd"}


def read_sar_product(annotation: str | os.PathLike):
    """(RangeDopplerModel, meta) of a TerraSAR-X annotation or a SICD; ``meta["format"]`` is
    the detected format (:data:`saropt.io.sicd.TERRASARX`, ``SICD_NITF`` or ``SICD_XML``)."""
    fmt = detect_sar_format(annotation)
    if fmt == TERRASARX:
        model, meta = read_tsx_annotation(annotation)
        meta["format"] = fmt
        return model, meta
    return read_sicd(annotation)


def sar_image_shape(image: str | os.PathLike, meta: dict) -> tuple[int, int]:
    """(rows, cols) [px] of the SAR image in the model's orientation (azimuth, range)."""
    if meta["format"] == TERRASARX:
        from saropt.io.raster_windows import raster_info

        return tuple(int(v) for v in raster_info(image)["shape"])  # type: ignore[return-value]
    with SicdRows(image, meta) as rows:
        return rows.shape


def open_sar_rows(image: str | os.PathLike, meta: dict):
    """A row reader of the SAR image in the model's orientation (a context manager:
    ``reader(r0, r1) -> (r1 - r0, cols)``, amplitude or complex, with ``shape``)."""
    if meta["format"] == TERRASARX:
        from saropt.io.raster_strips import RowReader

        return RowReader(image)
    return SicdRows(image, meta)
