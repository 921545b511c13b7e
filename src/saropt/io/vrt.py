"""GDAL VRTs that give an existing image the RPC it should be used with.

:func:`write_rpc_vrt` writes a small XML file (GDAL's VRT format) over an image, with the
pixels read from that image (a path relative to the VRT, so a copied results folder keeps
working) and the RPC in the VRT's own ``RPC`` metadata domain: GDAL (``gdalinfo``,
``gdalwarp -rpc``, ``gdaltransform -rpc``) and QGIS then use this RPC, not whatever the image
itself carries (a VRT does not inherit its source's metadata). Default-domain tags (e.g.
``RPC_ROLE``: which RPC this is) say what the file is. Written atomically.
"""

from __future__ import annotations

import os
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from saropt.errors import InputError
from saropt.io.atomic import write_text

#: default-domain tag saying which RPC an image or VRT carries, and its values
RPC_ROLE_KEY = "RPC_ROLE"
RPC_ROLE_VENDOR = "vendor"
RPC_ROLE_ADJUSTED = "adjusted"
RPC_ROLE_FITTED = "fitted"

#: GDAL's VRT data type names of the numpy types an image here has
_VRT_TYPES = {"uint8": "Byte", "int8": "Int8", "uint16": "UInt16", "int16": "Int16",
              "uint32": "UInt32", "int32": "Int32", "float32": "Float32", "float64": "Float64"}  # fmt: skip


def _metadata(items: dict, domain: str | None = None) -> list[str]:
    head = "  <Metadata>" if domain is None else f"  <Metadata domain={quoteattr(domain)}>"
    lines = [head]
    lines += [f"    <MDI key={quoteattr(str(k))}>{escape(str(v))}</MDI>" for k, v in items.items()]
    return lines + ["  </Metadata>"]


def write_rpc_vrt(path: str | os.PathLike, source: str | os.PathLike, rpc, *,
                  tags: dict | None = None) -> Path:
    """Write a VRT over ``source`` (every band, same pixels) carrying ``rpc``.

    Parameters
    ----------
    path : destination (.vrt).
    source : the image (any GDAL raster); referenced relative to the VRT's folder.
    rpc : an RPCModel (or a model with ``to_rpc()``) in the source's pixel frame.
    tags : default-domain metadata of the VRT (values stringified).

    Returns
    -------
    The destination path.
    """
    from saropt.io.raster_windows import raster_info
    from saropt.io.rpc_writers import as_rpc

    path, source = Path(path), Path(source)
    info = raster_info(source)
    rows, cols = (int(v) for v in info["shape"])
    dtype = str(info["dtype"])
    if dtype not in _VRT_TYPES:
        raise InputError(f"data type {dtype} has no VRT name; expected one of {sorted(_VRT_TYPES)}",
                         path=source, field="dtype")
    rel = os.path.relpath(source.resolve(), path.resolve().parent)
    lines = [f'<VRTDataset rasterXSize="{cols}" rasterYSize="{rows}">']
    if tags:
        lines += _metadata(tags)
    lines += _metadata(as_rpc(rpc).to_gdal_metadata(), "RPC")
    nodata = info.get("nodata")
    for band in range(1, int(info.get("count", 1)) + 1):
        lines.append(f'  <VRTRasterBand dataType="{_VRT_TYPES[dtype]}" band="{band}">')
        if nodata is not None:
            lines.append(f"    <NoDataValue>{nodata!r}</NoDataValue>")
        lines += ["    <SimpleSource>",
                  f'      <SourceFilename relativeToVRT="1">{escape(rel)}</SourceFilename>',
                  f"      <SourceBand>{band}</SourceBand>",
                  f'      <SrcRect xOff="0" yOff="0" xSize="{cols}" ySize="{rows}"/>',
                  f'      <DstRect xOff="0" yOff="0" xSize="{cols}" ySize="{rows}"/>',
                  "    </SimpleSource>", "  </VRTRasterBand>"]  # fmt: skip
    lines += ["</VRTDataset>", ""]
    write_text(path, "\n".join(lines))
    return path
