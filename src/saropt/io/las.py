"""Point clouds on disk: LAS 1.4 / LAZ with a WKT CRS and extra dimensions.

Writing
    :func:`write_points` (one array) and :func:`open_point_writer` (chunk by chunk, the
    same file) write LAS 1.4 / LAZ with the CRS as WKT and extra dimensions; they live in
    :mod:`saropt.io.las_write` and are importable from here.

Reading
    :func:`read_points` returns coordinates **in metres**. LAS coordinates are in the CRS's
    linear unit; a projected CRS in feet (e.g. PDAL's autzen sample, Oregon Lambert in
    international feet, 0.3048 m) is converted, and the returned CRS is the same CRS with
    metre axes, so the pair (xyz, crs) stays consistent. Z takes the vertical CRS's unit
    when the CRS is compound, otherwise the horizontal one (the LAS convention, and what
    the autzen file does). A file without a usable CRS (an empty WKT record, e.g.
    ``warsaw_small.las``) raises :class:`saropt.errors.InputError` unless the caller
    passes ``crs=`` explicitly.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator, Mapping
from pathlib import Path

import laspy
import numpy as np
import pyproj

from saropt.streaming import sizes
from saropt.errors import InputError
from saropt.io.las_write import (  # noqa: F401  (re-exported: the writers' home was here)
    DEFAULT_SCALE_M,
    LAS_VERSION,
    POINT_FORMAT,
    PointChunkWriter,
    resolve_crs,
    open_point_writer,
    write_points,
)

log = logging.getLogger(__name__)

#: standard LAS dimensions that read_points returns beside the extra dimensions
STANDARD_FIELDS = ("classification", "intensity", "return_number")

DEFAULT_CHUNK_POINTS = sizes.LAS_CHUNK_POINTS  # saropt.streaming.sizes


def read_points(
    path: str | os.PathLike,
    *,
    crs: pyproj.CRS | str | int | None = None,
    to_metres: bool = True,
) -> tuple[np.ndarray, pyproj.CRS, dict[str, np.ndarray]]:
    """Read a LAS / LAZ point cloud.

    Parameters
    ----------
    path : a .las or .laz file (any LAS version laspy reads).
    crs : override for the file's CRS (EPSG code, string or pyproj.CRS); required when the
        file has none. When given, the file's own CRS record is ignored.
    to_metres : convert coordinates in feet (or any non-metre unit) to metres and return
        the metre version of the CRS. With False, coordinates stay in the file's unit.

    Returns
    -------
    xyz : (N, 3) float64 coordinates (metres unless ``to_metres=False``).
    crs : pyproj.CRS of the returned coordinates (horizontal; compound CRSs kept whole).
    extra : the ExtraBytes dimensions plus ``classification``, ``intensity`` and
        ``return_number``, name -> (N,) array.

    Raises
    ------
    InputError : missing or unreadable file, no CRS and no override, unit not linear.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("point cloud file not found", path=path)
    try:
        las = laspy.read(path)
    except Exception as exc:  # laspy raises several unrelated types
        raise InputError(f"not a readable LAS/LAZ file, truncated or corrupt ({type(exc).__name__}: "
                         f"{exc})", path=path) from exc
    the_crs = header_crs(las.header, crs, path)
    xyz = np.column_stack([np.asarray(las.x), np.asarray(las.y), np.asarray(las.z)])
    extra: dict[str, np.ndarray] = {}
    for name in las.point_format.extra_dimension_names:
        extra[name] = np.asarray(las[name])
    for name in STANDARD_FIELDS:
        extra[name] = np.asarray(las[name])
    if to_metres:
        xyz, the_crs = _to_metres(xyz, the_crs, path)
    return xyz, the_crs, extra


def read_point_chunks(
    path: str | os.PathLike,
    *,
    crs: pyproj.CRS | str | int | None = None,
    to_metres: bool = True,
    chunk_points: int = DEFAULT_CHUNK_POINTS,
    with_extra: bool = False,
) -> tuple[pyproj.CRS, int, Iterator]:
    """Read a LAS / LAZ cloud's coordinates in chunks, for clouds too large to hold at once.

    The file and its CRS are checked at once (same rules and errors as :func:`read_points`);
    the points are read only as the iterator is consumed. Each chunk holds the same values,
    bit for bit, as the corresponding rows of ``read_points(path)[0]``.

    Parameters
    ----------
    path, crs, to_metres : as :func:`read_points`.
    chunk_points : points per chunk (the last one may be shorter).
    with_extra : also give each chunk's extra values, as ``read_points`` returns them
        (ExtraBytes dimensions and :data:`STANDARD_FIELDS`).

    Returns
    -------
    crs : pyproj.CRS of the returned coordinates.
    count : number of points the header declares.
    chunks : iterator of (n, 3) float64 x, y, z arrays (metres unless ``to_metres=False``);
        with ``with_extra``, of (xyz, extra) pairs, extra: name -> (n,) array.

    Raises
    ------
    InputError : missing or unreadable file, no CRS and no override, unit not linear.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("point cloud file not found", path=path)
    if chunk_points < 1:
        raise InputError(f"chunk_points must be >= 1, got {chunk_points}", path=path,
                         field="chunk_points")
    try:
        with laspy.open(path) as reader:
            header = reader.header
    except Exception as exc:  # laspy raises several unrelated types
        raise InputError(f"not a readable LAS/LAZ file ({exc})", path=path) from exc
    file_crs = header_crs(header, crs, path)
    h = v = 1.0
    out_crs = file_crs
    if to_metres:
        try:
            h, v = linear_units_m(file_crs)
        except InputError as exc:
            raise InputError(str(exc), path=path, field="LASF_Projection") from None
        if (h, v) != (1.0, 1.0):
            log.info("%s: converting coordinates to metres (x, y x %.6g, z x %.6g)", path, h, v)
            out_crs = metre_crs(file_crs)

    def records():
        """The file's chunks; a truncated or corrupt file names itself and the point."""
        done = 0
        with laspy.open(path) as reader:
            it = reader.chunk_iterator(chunk_points)
            while True:
                try:
                    rec = next(it)
                except StopIteration:
                    return
                except Exception as exc:  # laszip / lazrs errors, struct errors on short files
                    raise InputError(
                        f"truncated or corrupt: reading points from {done} of "
                        f"{int(header.point_count)} failed ({type(exc).__name__}: {exc})",
                        path=path, field="points") from exc
                done += len(rec)
                yield rec

    def chunks() -> Iterator[np.ndarray | tuple[np.ndarray, dict[str, np.ndarray]]]:
        for rec in records():
            xyz = np.column_stack([np.asarray(rec.x), np.asarray(rec.y), np.asarray(rec.z)])
            if (h, v) != (1.0, 1.0):  # as _to_metres does it
                xyz[:, :2] *= h
                xyz[:, 2] *= v
            if not with_extra:
                yield xyz
                continue
            names = [*rec.point_format.extra_dimension_names, *STANDARD_FIELDS]
            yield xyz, {name: np.asarray(rec[name]) for name in names}

    return out_crs, int(header.point_count), chunks()


def header_crs(header, crs, path: Path) -> pyproj.CRS:
    """The CRS of a LAS header, or the override ``crs`` (the rules of :func:`read_points`)."""
    if crs is not None:
        return resolve_crs(crs if isinstance(crs, int) else None,
                            None if isinstance(crs, int) else crs, path)
    try:
        the_crs = header.parse_crs()
    except Exception as exc:  # pyproj CRSError on an empty or broken WKT
        raise InputError(
            f"the CRS record cannot be parsed ({exc}); name the CRS: lidar_crs in the area file "
            f"(workflow) or crs= (library)",
            path=path, field="LASF_Projection",
        ) from exc
    if the_crs is None:
        raise InputError(
            "the file declares no CRS; name it: lidar_crs: 25832 (say) in the area file "
            "(workflow) or crs= (library)",
            path=path, field="LASF_Projection",
        )
    return the_crs


def extra_dimensions(extra: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The ExtraBytes part of ``read_points``' extra dict (standard fields left out), ready
    to pass to :func:`write_points` again."""
    return {k: v for k, v in extra.items() if k not in STANDARD_FIELDS}


def linear_units_m(crs: pyproj.CRS) -> tuple[float, float]:
    """Metres per unit of the horizontal and of the vertical axes of a projected CRS.

    The vertical factor is the vertical CRS's axis unit for a compound CRS, otherwise the
    horizontal one (LAS stores Z in the same unit as X, Y unless a vertical CRS says so).
    """
    horiz = crs.sub_crs_list[0] if crs.is_compound else crs
    if not horiz.is_projected:
        raise InputError(f"expected a projected CRS with linear units, got {horiz.name!r}",
                         field="crs")
    h = horiz.axis_info[0].unit_conversion_factor
    v = h
    if crs.is_compound and len(crs.sub_crs_list) > 1:
        v = crs.sub_crs_list[1].axis_info[0].unit_conversion_factor
    return float(h), float(v)


def _to_metres(xyz: np.ndarray, crs: pyproj.CRS, path: Path) -> tuple[np.ndarray, pyproj.CRS]:
    try:
        h, v = linear_units_m(crs)
    except InputError as exc:
        raise InputError(str(exc), path=path, field="LASF_Projection") from None
    if h == 1.0 and v == 1.0:
        return xyz, crs
    log.info("%s: converting coordinates to metres (x, y x %.6g, z x %.6g)", path, h, v)
    out = xyz.copy()
    out[:, :2] *= h
    out[:, 2] *= v
    return out, metre_crs(crs)


def metre_crs(crs: pyproj.CRS) -> pyproj.CRS:
    """The same CRS with every linear axis in metres (projection parameters unchanged).

    Uses PROJJSON, where each projection parameter carries its own unit, so changing the
    axis unit does not move the false easting / northing.
    """
    js = crs.to_json_dict()

    def fix(node):
        if isinstance(node, dict):
            if "coordinate_system" in node:
                for ax in node["coordinate_system"].get("axis", []):
                    unit = ax.get("unit")
                    if isinstance(unit, dict) and unit.get("type") == "LinearUnit":
                        ax["unit"] = "metre"
                    elif unit in ("foot", "US survey foot"):
                        ax["unit"] = "metre"
            for k, val in node.items():
                if k != "coordinate_system":
                    fix(val)
        elif isinstance(node, list):
            for val in node:
                fix(val)

    fix(js)
    js.pop("id", None)  # an EPSG id would now be wrong
    if "name" in js:
        js["name"] = js["name"] + " (metre)"
    return pyproj.CRS.from_json_dict(js)
