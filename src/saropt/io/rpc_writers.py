"""Writers of RPCs where GDAL (and people) can read them, all atomic.

- :func:`write_rpc_json`: GDAL metadata keys with numbers and lists (our own JSON; read
  back by :func:`saropt.io.rpc_readers.read_rpc`), plus IMAGE_SHAPE and MIN/MAX_HEIGHT.
- :func:`write_rpb`: DigitalGlobe .RPB in the layout GDAL writes and reads (a sidecar
  ``<image>.RPB`` is picked up by GDAL for ``<image>.tif``, hence by ``gdalwarp -rpc``).
- :func:`write_geotiff_rpc`: set the RPC of an existing GeoTIFF (TIFF RPCCoefficientTag).
  A new image with an RPC is :func:`saropt.io.raster.write_raster` with ``rpc=``.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from saropt.io.atomic import atomic_path, write_json, write_text
from saropt.sensors.rpc import RPCModel


def as_rpc(model) -> RPCModel:
    """The RPCModel itself, or a model's ``to_rpc()`` export (a bias-corrected RPC)."""
    if isinstance(model, RPCModel):
        return model
    if hasattr(model, "to_rpc"):
        return model.to_rpc()
    raise TypeError(f"expected an RPCModel (or a model with to_rpc()), got {type(model).__name__}")


def write_rpc_json(path: str | os.PathLike, model) -> Path:
    """JSON with GDAL keys (numbers, coefficient lists), IMAGE_SHAPE and MIN/MAX_HEIGHT."""
    rpc = as_rpc(model)
    d = rpc.to_gdal()
    d["MIN_HEIGHT"], d["MAX_HEIGHT"] = rpc.height_range
    if rpc.shape is not None:
        d["IMAGE_SHAPE"] = list(rpc.shape)
    write_json(path, d)
    return Path(path)


def _rpb_num(x: float) -> str:
    return f"{float(x):+.15E}"


def write_rpb(path: str | os.PathLike, model, *, sat_id: str = "XXX", band_id: str = "XXX") -> Path:
    """DigitalGlobe RPC00B .RPB text, full double precision (GDAL's GDALWriteRPBFile layout)."""
    rpc = as_rpc(model)
    d = rpc.to_gdal()
    lines = [f'satId = "{sat_id}";', f'bandId = "{band_id}";', 'SpecId = "RPC00B";',
             "BEGIN_GROUP = IMAGE"]  # fmt: skip
    lines.append(f"\terrBias = {d.get('ERR_BIAS', -1.0):.2f};")
    lines.append(f"\terrRand = {d.get('ERR_RAND', -1.0):.2f};")
    for key, gk in (
        ("lineOffset", "LINE_OFF"), ("sampOffset", "SAMP_OFF"), ("latOffset", "LAT_OFF"),
        ("longOffset", "LONG_OFF"), ("heightOffset", "HEIGHT_OFF"), ("lineScale", "LINE_SCALE"),
        ("sampScale", "SAMP_SCALE"), ("latScale", "LAT_SCALE"), ("longScale", "LONG_SCALE"),
        ("heightScale", "HEIGHT_SCALE"),
    ):  # fmt: skip
        lines.append(f"\t{key} = {d[gk]!r};")
    for key, gk in (("lineNumCoef", "LINE_NUM_COEFF"), ("lineDenCoef", "LINE_DEN_COEFF"),
                    ("sampNumCoef", "SAMP_NUM_COEFF"), ("sampDenCoef", "SAMP_DEN_COEFF")):  # fmt: skip
        vals = ",\n".join(f"\t\t\t{_rpb_num(v)}" for v in d[gk])
        lines.append(f"\t{key} = (\n{vals});")
    lines += ["END_GROUP = IMAGE", "END;", ""]
    write_text(path, "\n".join(lines))
    return Path(path)


def write_geotiff_rpc(path: str | os.PathLike, model) -> Path:
    """Replace the RPC of an existing GeoTIFF (pixels untouched), atomically."""
    import rasterio

    path = Path(path)
    rpc = as_rpc(model)
    with atomic_path(path) as tmp:
        shutil.copyfile(path, tmp)
        with rasterio.open(tmp, "r+") as dst:
            dst.update_tags(ns="RPC", **rpc.to_gdal_metadata())
    return path
