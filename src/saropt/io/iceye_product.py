"""An ICEYE product as a real area's SAR: the SLC HDF5 drives the pipeline's model.

ICEYE delivers (ICEYE SAR Product Format specification v2.x, field names as in the files;
:mod:`saropt.io.iceye` reads the geometry):

- the SLC: one HDF5 file holding the metadata datasets and the complex pixels
  ``s_i`` / ``s_q`` (shape ``(number_of_azimuth_samples, number_of_range_samples)``: rows
  along azimuth from ``zerodoppler_start_utc``, columns along slant range, as sarpy's ICEYE
  reader also takes them), ``sample_precision`` ``int16`` or ``float32``. Accepted: the file
  is both ``products.sar_annotation`` and ``products.sar`` (which may be omitted);
- the GRD: a GeoTIFF with the metadata in its tags (``PRODUCT_LEVEL`` GRD). Refused: its
  columns are ground range, mapped to slant range by the ``GRSR_COEFFICIENTS`` polynomial,
  and the preprocessing writes the resampled model as a slant-range zero-Doppler annotation
  (:func:`saropt.preprocess.resample.resampled_sar_model`: near range + a constant range
  spacing), which cannot hold that polynomial; the GRD's detected amplitude is also
  multi-looked, so no exact slant-range grid exists for it. Use the acquisition's SLC.

The format is told from the content (:func:`detect_iceye`): the HDF5 signature with the
ICEYE datasets, or a TIFF whose tags carry ICEYE's ``PRODUCT_LEVEL`` and ``SATELLITE_NAME``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import warnings
from pathlib import Path

import numpy as np

from saropt.errors import InputError, ProductFormatError

log = logging.getLogger(__name__)

#: the first bytes of every HDF5 file (HDF5 File Format Specification, "Format Signature")
HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
#: the first bytes of a TIFF (little / big endian) and a BigTIFF
TIFF_MAGIC = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")
#: the datasets an ICEYE SLC HDF5 must hold for saropt (geometry and pixels)
SLC_DATASETS = ("product_level", "satellite_name", "zerodoppler_start_utc",
                "azimuth_time_interval", "slant_range_to_first_pixel", "slant_range_spacing",
                "state_vector_time_utc", "posX", "velX", "s_i", "s_q")
#: why a GRD cannot be a real area's SAR (the module docstring says it at length)
GRD_REFUSAL = ("an ICEYE GRD (ground-range columns through the GRSR_COEFFICIENTS polynomial) "
               "cannot be preprocessed: the resampled model is written as a slant-range "
               "zero-Doppler annotation (near range + constant spacing), which cannot hold "
               "the ground-to-slant polynomial; use the SLC HDF5 of the acquisition")


def _number(h5, key: str, path) -> float:
    """The one number of dataset ``key``; a format error naming it otherwise."""
    value = np.asarray(h5[key][()]).ravel()
    try:
        if value.size != 1:
            raise ValueError(f"{value.size} values")
        return float(value[0])
    except (TypeError, ValueError) as exc:
        raise ProductFormatError(f"{exc}; expected one number", path=path, field=key) from None


def _text(value) -> str:
    if isinstance(value, np.ndarray):
        if value.size == 0:
            return ""
        value = value.ravel()[0]
    return (value.decode() if isinstance(value, bytes) else str(value)).strip()


def detect_iceye(path: str | os.PathLike, head: bytes) -> str:
    """``"slc"`` for an ICEYE SLC HDF5, ``"grd"`` for an ICEYE GRD GeoTIFF.

    ``head`` is the file's first bytes (at least 8). Raises :class:`ProductFormatError`
    naming what the file is otherwise: an HDF5 without the ICEYE SLC datasets (naming the
    first missing), a TIFF without ICEYE tags, or an ICEYE HDF5 of another level.
    """
    p = Path(path)
    if head[:8] == HDF5_MAGIC:
        import h5py

        try:
            with h5py.File(p, "r") as h5:
                missing = [k for k in SLC_DATASETS if k not in h5]
                level = _text(h5["product_level"][()]) if "product_level" in h5 else None
        except OSError as exc:
            raise ProductFormatError(f"HDF5 that h5py cannot open ({exc})", path=p) from None
        if missing:
            raise ProductFormatError(f"an HDF5 file without the ICEYE SLC dataset(s) "
                                     f"{', '.join(missing)}; expected an ICEYE SLC HDF5",
                                     path=p, field=missing[0])
        if level != "SLC":
            raise ProductFormatError(f"ICEYE HDF5 of product_level {level!r}; expected 'SLC'",
                                     path=p, field="product_level")
        return "slc"
    if head[:4] in TIFF_MAGIC:
        import rasterio

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
                with rasterio.open(p) as ds:
                    tags = ds.tags()
        except rasterio.errors.RasterioIOError as exc:
            raise ProductFormatError(f"TIFF that GDAL cannot open ({exc})", path=p) from None
        if "PRODUCT_LEVEL" in tags and "ICEYE" in tags.get("SATELLITE_NAME", "").upper():
            return "grd"
        raise ProductFormatError("a GeoTIFF without ICEYE metadata (tags PRODUCT_LEVEL, "
                                 "SATELLITE_NAME); a TerraSAR-X or Sentinel-1 image goes in "
                                 "products.sar, its annotation XML in sar_annotation", path=p,
                                 field="PRODUCT_LEVEL")
    raise ProductFormatError("neither HDF5 nor TIFF; expected an ICEYE product", path=p)


def read_iceye_slc_product(path: str | os.PathLike):
    """(RangeDopplerModel, meta) of an ICEYE SLC HDF5, meta in the keys of
    :func:`saropt.io.terrasarx.read_tsx_annotation` plus ``tropo_range_delay_m`` (reported,
    not applied: ICEYE's own GCPs leave it out too, :mod:`saropt.io.iceye`)."""
    import h5py

    from saropt.io.iceye import read_iceye_h5

    p = Path(path)
    model, ice = read_iceye_h5(p)
    with h5py.File(p, "r") as h5:
        name = _text(h5["product_name"][()]) if "product_name" in h5 else ""
        avg_h = _number(h5, "avg_scene_height", p) if "avg_scene_height" in h5 else 0.0
    name = name or p.stem
    meta = {"mission": ice["satellite"], "imaging_mode": ice["product_type"],
            "polarisation": ice["polarisation"], "product_type": ice["product_level"],
            "orbit_direction": ice["orbit_direction"].upper(), "scene_id": name,
            "image_file": p.name, "scene_average_height_m": avg_h, "epoch": ice["epoch"],
            "first_line_time": ice["first_line_time"], "height_range": model.height_range,
            "source": str(p), "tropo_range_delay_m": ice["tropo_range_delay_m"]}
    return model, meta


class IceyeRows:
    """Rows of an ICEYE SLC HDF5: ``reader(r0, r1) -> complex64 (r1 - r0, cols)`` =
    ``s_i + 1j * s_q`` (as :class:`saropt.io.raster_strips.RowReader`; ``shape`` is set on
    entering)."""

    def __init__(self, image: str | os.PathLike):
        self.path = Path(image)
        self.shape: tuple[int, int] = (0, 0)
        self._stack = contextlib.ExitStack()
        self._h5 = None

    def __enter__(self):  # -> Self
        import h5py

        try:
            h5 = self._stack.enter_context(h5py.File(self.path, "r"))
        except OSError as exc:
            raise InputError(f"cannot open as HDF5 ({exc})", path=self.path) from None
        for key in ("s_i", "s_q"):
            if key not in h5 or h5[key].ndim != 2:
                self._stack.close()
                raise InputError("missing or not 2-D; expected the ICEYE SLC's (azimuth, "
                                 "range) pixel dataset", path=self.path, field=key)
        if h5["s_i"].shape != h5["s_q"].shape:
            self._stack.close()
            raise InputError(f"s_i is {h5['s_i'].shape}, s_q {h5['s_q'].shape}; expected "
                             "the same shape", path=self.path, field="s_q")
        self.shape = tuple(int(v) for v in h5["s_i"].shape)  # type: ignore[assignment]  # a 2-D pair
        self._h5 = h5
        return self

    def __exit__(self, *exc) -> None:
        self._stack.close()
        self._h5 = None

    def __call__(self, r0: int, r1: int) -> np.ndarray:
        r0, r1 = int(r0), int(r1)
        if not 0 <= r0 < r1 <= self.shape[0]:
            raise InputError(f"rows {r0}:{r1} are not inside the {self.shape[0]} rows of the "
                             "image", path=self.path, field="window")
        assert self._h5 is not None, "use IceyeRows inside a with block"
        re = np.asarray(self._h5["s_i"][r0:r1], np.float32)
        im = np.asarray(self._h5["s_q"][r0:r1], np.float32)
        return (re + 1j * im).astype(np.complex64)


def iceye_image_shape(image: str | os.PathLike) -> tuple[int, int]:
    """(rows, cols) [px] of an ICEYE SLC's pixels (``s_i``)."""
    with IceyeRows(image) as rows:
        return rows.shape
