"""Readers of vendor RPC files: file -> plain dict in GDAL keys -> :class:`RPCModel`.

Recognised (by extension, then by content):

- GeoTIFF / NITF (and any raster GDAL reads RPCs for, sidecar .RPB / _RPC.TXT included),
  through rasterio's RPC metadata domain; the raster's size gives ``shape``.
- DigitalGlobe .RPB (``key = value;`` groups) and ISD XML (``<isd><RPB>``; NUMROWS /
  NUMCOLUMNS give ``shape``).
- _RPC.TXT (``KEY: value [unit]``, coefficients ``LINE_NUM_COEFF_1..20``): IKONOS,
  Planet, SkySat.
- Pleiades / SPOT DIMAP RPC XML: the ``Inverse_Model`` (ground -> image) coefficients and
  ``RFM_Validity`` offsets. DIMAP counts pixels from 1 (PHR, SPOT6/7; not Pleiades Neo),
  so LINE_OFF and SAMP_OFF are decreased by 1 to the zero-based centre convention, as
  GDAL does.
- OSSIM .geom keyword lists (``line_num_coeff_00..19``, ``polynomial_format`` A or B;
  zero-based offsets); number_lines / number_samples give ``shape``.
- JSON: GDAL keys (top level or under "rpc"), VisSat (``rpc.rowNum``, ``rowOff``...) and
  SatNeRF (``rpc.row_num``, ``row_offset``...; ``min_alt`` / ``max_alt`` give the height
  range); ``height`` / ``width`` give ``shape``.

Every malformed, truncated or incomplete file raises :class:`RPCFormatError` naming the
file and the field (in the file's own spelling where it has one).
"""

from __future__ import annotations

import json
import logging
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from saropt.errors import RPCFormatError
from saropt.sensors.rpc import COEFF_KEYS, N_TERMS, OFFSET_SCALE_KEYS, RPCModel

logger = logging.getLogger(__name__)

#: RPC00A term index for each RPC00B term (A has PLH at 7, then L^2, P^2, H^2)
RPC00A_TO_B = (0, 1, 2, 3, 4, 5, 6, 8, 9, 10, 7, 11, 12, 13, 14, 15, 16, 17, 18, 19)

_RASTER_EXT = {".tif", ".tiff", ".ntf", ".nitf", ".r0", ".jp2", ".vrt", ".img"}


def read_rpc(path: str | os.PathLike, *, shape=None, height_range=None) -> RPCModel:
    """Read an RPC from any supported file (see the module docstring).

    Parameters
    ----------
    path : the file.
    shape, height_range : override what the file gives (or does not give).
    """
    path = Path(path)
    if not path.is_file():
        raise RPCFormatError("RPC file not found", path=path)
    d, meta = read_rpc_dict(path)
    return RPCModel(
        d,
        shape=shape if shape is not None else meta.get("shape"),
        height_range=height_range if height_range is not None else meta.get("height_range"),
        path=path,
    )


def read_rpc_dict(path: str | os.PathLike) -> tuple[dict[str, Any], dict[str, Any]]:
    """(GDAL-key dict, meta) of an RPC file; meta may hold ``shape`` and ``height_range``."""
    path = Path(path)
    ext = path.suffix.lower()
    name = path.name.lower()
    if ext in _RASTER_EXT:
        return _read_raster(path)
    if ext == ".rpb":
        return _read_rpb(path, _text(path)), {}
    if ext == ".geom":
        return _read_geom(path, _text(path))
    if ext == ".json":
        return _read_json(path, _text(path))
    if ext == ".xml":
        return _read_xml(path, _text(path))
    if ext == ".txt" or name.endswith("_rpc.txt"):
        return _read_rpc_txt(path, _text(path)), {}
    # unknown extension: sniff the content
    try:
        text = _text(path)
    except RPCFormatError:
        return _read_raster(path)
    head = text.lstrip()[:200]
    if head.startswith("<"):
        return _read_xml(path, text)
    if head.startswith("{"):
        return _read_json(path, text)
    if "BEGIN_GROUP" in text or "lineNumCoef" in text:
        return _read_rpb(path, text), {}
    if "line_num_coeff_00" in text:
        return _read_geom(path, text)
    if "LINE_NUM_COEFF_1" in text:
        return _read_rpc_txt(path, text), {}
    return _read_raster(path)


def _text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError as exc:
        raise RPCFormatError(f"not a text RPC file ({exc.reason})", path=path) from None
    except OSError as exc:
        raise RPCFormatError(f"cannot read: {exc.strerror}", path=path) from None


def _require(src: dict[str, Any], keys: dict[str, str], path: Path) -> dict[str, Any]:
    """Map file keys -> GDAL keys; a missing one names the file's key."""
    out = {}
    for file_key, gdal_key in keys.items():
        if file_key not in src:
            raise RPCFormatError(f"missing (needed for {gdal_key})", path=path, field=file_key)
        out[gdal_key] = src[file_key]
    return out


def _numbered(src: dict[str, Any], prefix: str, start: int, path: Path, width: int = 0) -> list:
    """Coefficients ``prefix{start}`` .. ``prefix{start+19}`` (zero-padded to ``width``)."""
    out = []
    for i in range(start, start + N_TERMS):
        key = f"{prefix}{i:0{width}d}"
        if key not in src:
            raise RPCFormatError(
                f"missing coefficient (expected {N_TERMS}: {prefix}{start:0{width}d}.."
                f"{prefix}{start + N_TERMS - 1:0{width}d})",
                path=path, field=key,
            )
        out.append(src[key])
    extra = f"{prefix}{start + N_TERMS:0{width}d}"
    if extra in src:
        raise RPCFormatError(f"more than {N_TERMS} coefficients", path=path, field=extra)
    return out


# --------------------------------------------------------------------------- rasters
def _read_raster(path: Path):
    import warnings

    import rasterio

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            with rasterio.open(path) as src:
                md = src.tags(ns="RPC")
                shape = (src.height, src.width)
    except Exception as exc:
        raise RPCFormatError(f"cannot open as a raster: {exc}", path=path) from exc
    if not md:
        raise RPCFormatError("raster has no RPC metadata (GDAL 'RPC' domain is empty)", path=path)
    return dict(md), {"shape": shape}


# --------------------------------------------------------------------------- DigitalGlobe
_RPB_KEYS = {
    "lineOffset": "LINE_OFF", "sampOffset": "SAMP_OFF", "latOffset": "LAT_OFF",
    "longOffset": "LONG_OFF", "heightOffset": "HEIGHT_OFF", "lineScale": "LINE_SCALE",
    "sampScale": "SAMP_SCALE", "latScale": "LAT_SCALE", "longScale": "LONG_SCALE",
    "heightScale": "HEIGHT_SCALE", "lineNumCoef": "LINE_NUM_COEFF",
    "lineDenCoef": "LINE_DEN_COEFF", "sampNumCoef": "SAMP_NUM_COEFF",
    "sampDenCoef": "SAMP_DEN_COEFF",
}  # fmt: skip
_RPB_ITEM = re.compile(r"(\w+)\s*=\s*(\([^()]*\)|[^;()]*?)\s*;", re.S)


def _read_rpb(path: Path, text: str) -> dict[str, Any]:
    """DigitalGlobe .RPB: ``key = value;`` and ``key = (v, v, ...);`` inside BEGIN_GROUP."""
    if "BEGIN_GROUP" not in text:
        raise RPCFormatError("not an RPB file (no BEGIN_GROUP = IMAGE)", path=path, field="BEGIN_GROUP")
    if not re.search(r"END_GROUP\s*=\s*IMAGE", text):
        raise RPCFormatError("truncated RPB file (no END_GROUP = IMAGE)", path=path, field="END_GROUP")
    items: dict[str, Any] = {}
    for key, val in _RPB_ITEM.findall(text):
        val = val.strip()
        if val.startswith("("):
            val = [v for v in val.strip("()").replace(",", " ").split()]
        items[key] = val.strip('"') if isinstance(val, str) else val
    d = _require(items, _RPB_KEYS, path)
    for k, gk in (("errBias", "ERR_BIAS"), ("errRand", "ERR_RAND")):
        if k in items:
            d[gk] = items[k]
    spec = items.get("SpecId", "RPC00B").upper()
    if spec == "RPC00A":
        d = _a_to_b(d, path)
    return d


_ISD_KEYS = {
    "LINEOFFSET": "LINE_OFF", "SAMPOFFSET": "SAMP_OFF", "LATOFFSET": "LAT_OFF",
    "LONGOFFSET": "LONG_OFF", "HEIGHTOFFSET": "HEIGHT_OFF", "LINESCALE": "LINE_SCALE",
    "SAMPSCALE": "SAMP_SCALE", "LATSCALE": "LAT_SCALE", "LONGSCALE": "LONG_SCALE",
    "HEIGHTSCALE": "HEIGHT_SCALE", "LINENUMCOEF": "LINE_NUM_COEFF",
    "LINEDENCOEF": "LINE_DEN_COEFF", "SAMPNUMCOEF": "SAMP_NUM_COEFF",
    "SAMPDENCOEF": "SAMP_DEN_COEFF",
}  # fmt: skip


def _read_isd(path: Path, root: ET.Element):
    rpb = root.find(".//RPB")
    if rpb is None:
        raise RPCFormatError("DigitalGlobe XML without an RPB element", path=path, field="RPB")
    image = rpb.find("IMAGE")
    node = image if image is not None else rpb
    items = {el.tag: (el.text or "").strip() for el in node.iter()}
    d = _require(items, _ISD_KEYS, path)
    for k, gk in (("ERRBIAS", "ERR_BIAS"), ("ERRRAND", "ERR_RAND")):
        if k in items:
            d[gk] = items[k]
    meta: dict[str, Any] = {}
    rows, cols = root.find(".//IMD/NUMROWS"), root.find(".//IMD/NUMCOLUMNS")
    if rows is not None and cols is not None:
        meta["shape"] = (_int(rows.text, "NUMROWS", path), _int(cols.text, "NUMCOLUMNS", path))
    spec = rpb.find("SPECID")
    if spec is not None and (spec.text or "").strip().upper() == "RPC00A":
        d = _a_to_b(d, path)
    return d, meta


def _a_to_b(d: dict[str, Any], path: Path) -> dict[str, Any]:
    """Reorder RPC00A coefficients into RPC00B order."""
    from saropt.sensors.rpc import parse_coeffs

    for k in COEFF_KEYS:
        a = parse_coeffs(d[k], k, path)
        d[k] = [float(a[j]) for j in RPC00A_TO_B]
    return d


def _int(text, field: str, path: Path) -> int:
    try:
        return int(float(str(text).strip()))
    except (TypeError, ValueError):
        raise RPCFormatError(f"expected an integer, got {text!r}", path=path, field=field) from None


# --------------------------------------------------------------------------- XML dispatch
def _read_xml(path: Path, text: str):
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise RPCFormatError(f"malformed or truncated XML ({exc})", path=path) from None
    if root.tag == "Dimap_Document" or root.find(".//Rational_Function_Model") is not None:
        return _read_dimap(path, root)
    if root.tag.lower() == "isd" or root.find(".//RPB") is not None:
        return _read_isd(path, root)
    raise RPCFormatError(
        f"unknown RPC XML (root <{root.tag}>); expected DigitalGlobe <isd> or DIMAP "
        "<Dimap_Document>", path=path,
    )


# --------------------------------------------------------------------------- DIMAP
#: DIMAP pixel origin: the first pixel's centre is (1, 1)
DIMAP_ORIGIN = 1.0


def _read_dimap(path: Path, root: ET.Element):
    """Pleiades / SPOT6-7 DIMAP RPC (v2 ``Global_RFM``): projection = ``Inverse_Model``."""
    inv = root.find(".//Global_RFM/Inverse_Model")
    val = root.find(".//Global_RFM/RFM_Validity")
    if inv is None or val is None:
        raise RPCFormatError(
            "DIMAP RPC without Global_RFM/Inverse_Model and RFM_Validity",
            path=path, field="Global_RFM/Inverse_Model" if inv is None else "Global_RFM/RFM_Validity",
        )
    items = {el.tag: (el.text or "").strip() for el in inv}
    d: dict[str, Any] = {}
    for k in COEFF_KEYS:
        d[k] = _numbered(items, k + "_", 1, path)
    vitems = {el.tag: (el.text or "").strip() for el in val}
    for k in OFFSET_SCALE_KEYS:
        if k not in vitems:
            raise RPCFormatError("missing in RFM_Validity", path=path, field=k)
        d[k] = vitems[k]
    profile = (root.findtext(".//Metadata_Identification/METADATA_PROFILE") or "").upper()
    if "PNEO" not in profile:  # PHR and SPOT6/7 count from 1; Pleiades Neo from 0
        from saropt.sensors.rpc import parse_number

        for k in ("LINE_OFF", "SAMP_OFF"):
            d[k] = parse_number(d[k], k, path) - DIMAP_ORIGIN
    return d, {}


# --------------------------------------------------------------------------- text formats
def _key_values(path: Path, text: str, sep: str) -> dict[str, str]:
    items: dict[str, str] = {}
    for n, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        if sep not in line:
            raise RPCFormatError(f"line {n}: expected 'key{sep} value', got {line[:60]!r}", path=path)
        key, val = (part.strip() for part in line.split(sep, 1))
        if key in items and items[key] != val:
            raise RPCFormatError(f"line {n}: given twice with different values ({items[key]!r}, "
                                 f"then {val!r}); expected each key once", path=path, field=key)
        items[key] = val
    return items


def _read_rpc_txt(path: Path, text: str) -> dict[str, Any]:
    """``KEY: value [unit]`` text (IKONOS, Planet, SkySat _RPC.TXT, GDAL's RPCTXT)."""
    items = _key_values(path, text, ":")
    d = _require(items, {k: k for k in OFFSET_SCALE_KEYS}, path)
    for k in COEFF_KEYS:
        d[k] = _numbered(items, k + "_", 1, path)
    for k in ("ERR_BIAS", "ERR_RAND", "MIN_LONG", "MIN_LAT", "MAX_LONG", "MAX_LAT"):
        if k in items:
            d[k] = items[k]
    return d


_GEOM_KEYS = {
    "line_off": "LINE_OFF", "samp_off": "SAMP_OFF", "lat_off": "LAT_OFF",
    "long_off": "LONG_OFF", "height_off": "HEIGHT_OFF", "line_scale": "LINE_SCALE",
    "samp_scale": "SAMP_SCALE", "lat_scale": "LAT_SCALE", "long_scale": "LONG_SCALE",
    "height_scale": "HEIGHT_SCALE",
}  # fmt: skip


def _read_geom(path: Path, text: str):
    """OSSIM keyword list (ossimRpcModel / ossimPleiadesModel ...): zero-based offsets."""
    items = _key_values(path, text, ":")
    d = _require(items, _GEOM_KEYS, path)
    for k in COEFF_KEYS:
        d[k] = _numbered(items, k.lower() + "_", 0, path, width=2)
    fmt = items.get("polynomial_format", "B").strip().upper()
    if fmt not in ("A", "B"):
        raise RPCFormatError(f"expected A or B, got {fmt!r}", path=path, field="polynomial_format")
    if fmt == "A":
        d = _a_to_b(d, path)
    meta: dict[str, Any] = {}
    if "number_lines" in items and "number_samples" in items:
        meta["shape"] = (
            _int(items["number_lines"], "number_lines", path),
            _int(items["number_samples"], "number_samples", path),
        )
    return d, meta


# --------------------------------------------------------------------------- JSON
_VISSAT_KEYS = {
    "rowOff": "LINE_OFF", "colOff": "SAMP_OFF", "latOff": "LAT_OFF", "lonOff": "LONG_OFF",
    "altOff": "HEIGHT_OFF", "rowScale": "LINE_SCALE", "colScale": "SAMP_SCALE",
    "latScale": "LAT_SCALE", "lonScale": "LONG_SCALE", "altScale": "HEIGHT_SCALE",
    "rowNum": "LINE_NUM_COEFF", "rowDen": "LINE_DEN_COEFF", "colNum": "SAMP_NUM_COEFF",
    "colDen": "SAMP_DEN_COEFF",
}  # fmt: skip
_SATNERF_KEYS = {
    "row_offset": "LINE_OFF", "col_offset": "SAMP_OFF", "lat_offset": "LAT_OFF",
    "lon_offset": "LONG_OFF", "alt_offset": "HEIGHT_OFF", "row_scale": "LINE_SCALE",
    "col_scale": "SAMP_SCALE", "lat_scale": "LAT_SCALE", "lon_scale": "LONG_SCALE",
    "alt_scale": "HEIGHT_SCALE", "row_num": "LINE_NUM_COEFF", "row_den": "LINE_DEN_COEFF",
    "col_num": "SAMP_NUM_COEFF", "col_den": "SAMP_DEN_COEFF",
}  # fmt: skip


def _read_json(path: Path, text: str):
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise RPCFormatError(f"malformed or truncated JSON ({exc.msg} at line {exc.lineno})", path=path) from None
    if not isinstance(doc, dict):
        raise RPCFormatError("expected a JSON object", path=path)
    rpc = doc.get("rpc", doc.get("RPC", doc))
    if not isinstance(rpc, dict):
        raise RPCFormatError("expected an object", path=path, field="rpc")
    meta: dict[str, Any] = {}
    if "height" in doc and "width" in doc:
        meta["shape"] = (_int(doc["height"], "height", path), _int(doc["width"], "width", path))
    upper = {str(k).upper(): v for k, v in rpc.items()}
    if "LINE_NUM_COEFF" in upper or "LINE_OFF" in upper:
        d = _require(upper, {k: k for k in OFFSET_SCALE_KEYS + COEFF_KEYS}, path)
        for k in ("MIN_LONG", "MIN_LAT", "MAX_LONG", "MAX_LAT", "MIN_HEIGHT", "MAX_HEIGHT",
                  "ERR_BIAS", "ERR_RAND"):  # fmt: skip
            if k in upper:
                d[k] = upper[k]
        shp = doc.get("IMAGE_SHAPE")
        if shp is not None:
            if not (isinstance(shp, list) and len(shp) == 2):
                raise RPCFormatError(f"expected [rows, cols], got {shp!r}", path=path, field="IMAGE_SHAPE")
            meta["shape"] = (_int(shp[0], "IMAGE_SHAPE", path), _int(shp[1], "IMAGE_SHAPE", path))
        return d, meta
    if "rowNum" in rpc or "rowOff" in rpc:
        # VisSat's height / width are the full image's while its RPC is often shifted to a
        # crop (negative colOff): do not take them as the RPC frame's size
        return _require(rpc, _VISSAT_KEYS, path), {}
    if "row_num" in rpc or "row_offset" in rpc:
        d = _require(rpc, _SATNERF_KEYS, path)
        if "min_alt" in doc and "max_alt" in doc:
            from saropt.sensors.rpc import parse_number

            meta["height_range"] = (
                parse_number(doc["min_alt"], "min_alt", path),
                parse_number(doc["max_alt"], "max_alt", path),
            )
        return d, meta
    raise RPCFormatError(
        "JSON without a known RPC layout: expected GDAL keys (LINE_OFF, ..., LINE_NUM_COEFF), "
        "VisSat (rpc.rowOff, rpc.rowNum ...) or SatNeRF (rpc.row_offset, rpc.row_num ...)",
        path=path, field="rpc",
    )
