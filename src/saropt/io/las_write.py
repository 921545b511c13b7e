"""Writing point clouds: LAS 1.4 / LAZ with a WKT CRS and extra dimensions.

:func:`write_points` writes one array, :func:`open_point_writer` chunk by chunk (the same
file, byte for byte, for clouds too large to hold), LAS 1.4, point format 6 (``.las``) or
its LASzip-compressed form (``.laz``, chosen by extension), with

* the CRS as an OGC WKT VLR (``LASF_Projection`` / 2112) in WKT1_GDAL form and the
  header's global-encoding "WKT" bit set, as LAS 1.4 requires for point formats >= 6;
  PDAL (``readers.las``), GDAL/OGR and CloudCompare read it;
  a 3-D projected CRS (UTM with ellipsoidal height, :func:`saropt.io.crs.ellipsoidal_crs`)
  has no WKT1 form (PROJ exports it only as WKT2:2019), so it is written as WKT2:2019,
  which PROJ >= 6 readers (GDAL 3, PDAL 2, laspy with pyproj) parse;
* each extra per-point value (source pixel, cost, quality ...) as an ExtraBytes
  dimension (VLR ``LASF_Spec`` / 4) with its own numpy type and a description (at most
  32 characters: the LAS field's size); longer notes (units, code tables, what the
  intensity holds) as one JSON text VLR (user id ``saropt``, record :data:`NOTES_RECORD_ID`);
* every point a single return (``return_number`` = ``number_of_returns`` = 1: point
  format 6 requires >= 1) and an optional ``intensity`` (uint16);
* a fixed coordinate resolution ``scale`` (default 1 mm) and offsets rounded to the
  scale below the cloud's minimum, so stored integers never overflow.

Z is what the caller gives; saropt writes heights above the WGS84 ellipsoid in metres
(see the README's "Design decisions"). Reading is :mod:`saropt.io.las`.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

import laspy
import numpy as np
import pyproj

from saropt.errors import InputError, OutputError, SaroptError
from saropt.io.atomic import atomic_path

log = logging.getLogger(__name__)

#: LAS version and point format written (format 6: LAS 1.4 base format, x/y/z + GPS time)
LAS_VERSION = "1.4"
POINT_FORMAT = 6
#: default coordinate resolution [m]: 1 mm is far below any stereo accuracy
DEFAULT_SCALE_M = 0.001
#: longest name an ExtraBytes record may hold [characters]
EXTRA_NAME_MAX = 32
#: longest ExtraBytes description (LAS 1.4 R15 table 24: char[32]) [characters]
EXTRA_DESCRIPTION_MAX = 32
#: user id and record id of the JSON notes VLR
NOTES_USER_ID = "saropt"
NOTES_RECORD_ID = 1
#: LAS standard dimensions of point format 6 that an extra dimension must not shadow
_RESERVED = {d.lower() for d in laspy.PointFormat(POINT_FORMAT).dimension_names} | {"x", "y", "z"}

#: numpy types an ExtraBytes dimension can carry (LAS 1.4 R15 table 24)
_EXTRA_TYPES = {
    np.dtype(t)
    for t in ("u1", "i1", "u2", "i2", "u4", "i4", "u8", "i8", "f4", "f8")
}


def write_points(
    path: str | os.PathLike,
    xyz: np.ndarray,
    *,
    epsg: int | None = None,
    crs: pyproj.CRS | str | None = None,
    extra: Mapping[str, np.ndarray] | None = None,
    scale: float = DEFAULT_SCALE_M,
    intensity: np.ndarray | None = None,
    descriptions: Mapping[str, str] | None = None,
    notes: Mapping | None = None,
) -> None:
    """Write a point cloud as LAS 1.4 (``.las``) or LAZ (``.laz``), atomically.

    Parameters
    ----------
    path : destination; the extension selects LAS or LAZ.
    xyz : (N, 3) float64, coordinates in the CRS's unit (saropt: UTM easting, northing [m],
        ellipsoidal height [m]).
    epsg : EPSG code of the CRS (e.g. 32632 for UTM 32N). Give ``epsg`` or ``crs``.
    crs : any pyproj-readable CRS, instead of ``epsg``.
    extra : per-point values, name -> (N,) array of an integer or float type; each becomes
        an ExtraBytes dimension of that type (bool is stored as uint8).
    scale : coordinate resolution in CRS units, the same for X, Y and Z.
    intensity : (N,) values for the LAS intensity field, stored as uint16 (the caller
        scales them to 0 .. 65535), or None (0).
    descriptions : extra dimension name -> description (at most 32 characters).
    notes : JSON-able dict written as the notes VLR (units, code tables), or None.

    Raises
    ------
    InputError : wrong shape, non-finite coordinates, unknown CRS, bad extra dimension.
    """
    path = Path(path)
    if path.suffix.lower() not in (".las", ".laz"):
        raise InputError("expected a .las or .laz extension", path=path)
    xyz = np.asarray(xyz, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise InputError(f"xyz must have shape (N, 3), got {xyz.shape}", path=path, field="xyz")
    if not np.all(np.isfinite(xyz)):
        bad = np.flatnonzero(~np.all(np.isfinite(xyz), axis=1))
        raise InputError(
            f"{bad.size} points have non-finite coordinates (first index {bad[0]})",
            path=path, field="xyz",
        )
    if not scale > 0:
        raise InputError(f"scale must be > 0, got {scale}", path=path, field="scale")
    the_crs = resolve_crs(epsg, crs, path)
    columns = _check_extra(extra or {}, len(xyz), path)
    lo, hi = (xyz.min(axis=0), xyz.max(axis=0)) if len(xyz) else (None, None)
    header = _new_header(the_crs, {n: a.dtype for n, a in columns.items()}, lo, hi, scale, path,
                         descriptions=descriptions, notes=notes)

    las = laspy.LasData(header)
    las.x = xyz[:, 0]
    las.y = xyz[:, 1]
    las.z = xyz[:, 2]
    _single_returns(las, len(xyz), intensity, path)
    for name, arr in columns.items():
        las[name] = arr
    with atomic_path(path) as tmp:
        # laspy picks LAZ by the file extension; the temporary file keeps it
        las.write(tmp, do_compress=path.suffix.lower() == ".laz")
    log.info("wrote %d points to %s (EPSG %s)", len(xyz), path, the_crs.to_epsg())


def _single_returns(rec, n: int, intensity, path: Path) -> None:
    """Every point one return of one; the intensity (uint16) when given."""
    rec.return_number = np.ones(n, np.uint8)
    rec.number_of_returns = np.ones(n, np.uint8)
    if intensity is not None:
        a = np.asarray(intensity)
        if a.shape != (n,):
            raise InputError(f"intensity must have shape ({n},), got {a.shape}", path=path,
                             field="intensity")
        if a.size and (not np.all(np.isfinite(a)) or a.min() < 0 or a.max() > np.iinfo(np.uint16).max):
            raise InputError("intensity must be finite and within 0 .. 65535 (uint16)",
                             path=path, field="intensity")
        rec.intensity = a.astype(np.uint16)


def crs_wkt(the_crs: pyproj.CRS) -> str:
    """The WKT written to the LAS CRS VLR: WKT1_GDAL, or WKT2:2019 for a CRS WKT1 cannot
    express (a 3-D projected CRS)."""
    try:
        return the_crs.to_wkt("WKT1_GDAL")
    except pyproj.exceptions.CRSError:
        return the_crs.to_wkt("WKT2_2019")


def _new_header(the_crs: pyproj.CRS, extra_types: Mapping[str, np.dtype], lo, hi,
                scale: float, path: Path, *, descriptions: Mapping[str, str] | None = None,
                notes: Mapping | None = None) -> laspy.LasHeader:
    """The header both writers use: scales, offsets from the minimum ``lo`` (None: no
    point), the extent check against ``hi``, ExtraBytes dimensions with their
    descriptions, the WKT CRS VLR and the notes VLR."""
    header = laspy.LasHeader(point_format=POINT_FORMAT, version=LAS_VERSION)
    header.generating_software = "saropt"
    header.system_identifier = "saropt"
    header.scales = np.array([scale] * 3)
    if lo is not None:
        header.offsets = np.floor(np.asarray(lo, dtype=np.float64) / scale) * scale
        span = (np.asarray(hi, dtype=np.float64) - header.offsets) / scale
        if np.any(span > np.iinfo(np.int32).max):
            raise InputError(
                f"extent {span.max() * scale:.0f} too large for scale {scale}",
                path=path, field="scale",
            )
    descriptions = dict(descriptions or {})
    for name, text in descriptions.items():
        if name not in extra_types or len(text) > EXTRA_DESCRIPTION_MAX:
            raise InputError(f"description {text!r} of {name!r}: expected an extra dimension "
                             f"and at most {EXTRA_DESCRIPTION_MAX} characters", path=path,
                             field=name)
    if extra_types:
        header.add_extra_dims(
            [laspy.ExtraBytesParams(name=n, type=t, description=descriptions.get(n, ""))
             for n, t in extra_types.items()]
        )
    # OGC WKT1 (LAS 1.4 R15 section 2.5 cites OGC 01-009), which every LAS reader parses;
    # WKT2:2019 where WKT1 has no form for the CRS (3-D projected: ellipsoidal heights)
    header.vlrs.append(laspy.vlrs.known.WktCoordinateSystemVlr(crs_wkt(the_crs)))
    header.global_encoding.wkt = True
    if notes:
        import json

        header.vlrs.append(laspy.VLR(NOTES_USER_ID, NOTES_RECORD_ID, "saropt point notes (JSON)",
                                     json.dumps(notes, sort_keys=True).encode()))
    return header


class PointChunkWriter:
    """Appends chunks of points to an open LAS / LAZ file (see :func:`open_point_writer`).

    Each chunk must lie inside the bounds given when the file was opened (they fixed the
    header's offsets) and carry every declared extra dimension. Attribute ``count``: points
    written so far.
    """

    def __init__(self, writer, header, extra_types: Mapping[str, np.dtype], lo, hi, path: Path):
        self._writer, self._header, self._path = writer, header, path
        self._types = dict(extra_types)
        self._lo, self._hi = lo, hi
        self._stats: list | None = None  # ExtraBytes min / max after the first chunk
        self.count = 0

    def write(self, xyz: np.ndarray, extra: Mapping[str, np.ndarray] | None = None,
              intensity: np.ndarray | None = None) -> None:
        """Append (n, 3) float64 points, their extra values (name -> (n,) array) and
        optionally their intensity ((n,), 0 .. 65535)."""
        path = self._path
        xyz = np.asarray(xyz, dtype=np.float64)
        if xyz.ndim != 2 or xyz.shape[1] != 3:
            raise InputError(f"xyz must have shape (N, 3), got {xyz.shape}", path=path, field="xyz")
        columns = _check_extra(extra or {}, len(xyz), path)
        if set(columns) != set(self._types):
            raise InputError(f"chunk has extra dimensions {sorted(columns)}, the file declares "
                             f"{sorted(self._types)}", path=path, field="extra")
        if len(xyz) == 0:
            return
        if not np.all(np.isfinite(xyz)):
            raise InputError("non-finite coordinates in a chunk", path=path, field="xyz")
        if self._lo is None or np.any(xyz.min(axis=0) < self._lo) or np.any(xyz.max(axis=0) > self._hi):
            raise InputError(f"chunk outside the bounds given at opening {self._lo} .. {self._hi}",
                             path=path, field="xyz")
        rec = laspy.ScaleAwarePointRecord.zeros(len(xyz), header=self._header)
        rec.x, rec.y, rec.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
        _single_returns(rec, len(xyz), intensity, path)
        for name, arr in columns.items():
            rec[name] = arr.astype(self._types[name], copy=False)
        structs = self._eb_structs()
        try:
            self._writer.write_points(rec)
        except Exception as exc:  # OSError, lazrs' LazrsError (a full disk, a lost folder)
            raise OutputError(f"writing points {self.count}..{self.count + len(xyz)} failed "
                              f"({type(exc).__name__}: {exc})", path=path) from exc
        # laspy (2.7) sets an ExtraBytes dimension's min / max from the first point of each
        # write (pts[..., 0] on a 1-D field); one-shot LasData.write therefore records the
        # first point's value: keep what the first chunk gave, so the file is byte for byte
        # the one write_points writes
        if self._stats is None:
            self._stats = [(s._raw_min().copy(), s._raw_max().copy()) for s in structs]
        else:
            for s, (lo, hi) in zip(structs, self._stats):
                s._raw_min()[:], s._raw_max()[:] = lo, hi
        self.count += len(xyz)

    def _eb_structs(self):
        vlrs = self._writer.header.vlrs.get("ExtraBytesVlr")
        return [s for s in vlrs[0].extra_bytes_structs if s.min_is_relevant()] if vlrs else []


@contextmanager
def open_point_writer(
    path: str | os.PathLike,
    *,
    mins,
    maxs,
    epsg: int | None = None,
    crs: pyproj.CRS | str | None = None,
    extra_types: Mapping[str, np.dtype | str] | None = None,
    scale: float = DEFAULT_SCALE_M,
    descriptions: Mapping[str, str] | None = None,
    notes: Mapping | None = None,
) -> Iterator[PointChunkWriter]:
    """Write a LAS / LAZ file chunk by chunk, atomically: the file :func:`write_points`
    writes for the concatenated chunks, byte for byte (tests/io/test_las_write.py).

    The header's offsets (and the extent check) need the cloud's bounds before the first
    chunk: give the exact minimum and maximum of x, y, z over all points to be written
    (``mins``, ``maxs``, (3,) in CRS units; None with no point at all). ``extra_types``:
    name -> numpy type of each extra dimension, in file order (every chunk carries them);
    ``descriptions``, ``notes`` as :func:`write_points`. The destination appears only when the block exits without an exception.

    Raises
    ------
    InputError : bad extension, scale, CRS or extra type; a chunk outside the bounds.
    """
    path = Path(path)
    if path.suffix.lower() not in (".las", ".laz"):
        raise InputError("expected a .las or .laz extension", path=path)
    if not scale > 0:
        raise InputError(f"scale must be > 0, got {scale}", path=path, field="scale")
    the_crs = resolve_crs(epsg, crs, path)
    types = {n: np.zeros(0, np.dtype(t)) for n, t in (extra_types or {}).items()}
    types = {n: a.dtype for n, a in _check_extra(types, 0, path).items()}
    lo = None if mins is None else np.asarray(mins, dtype=np.float64)
    hi = None if maxs is None else np.asarray(maxs, dtype=np.float64)
    header = _new_header(the_crs, types, lo, hi, scale, path, descriptions=descriptions,
                         notes=notes)
    with atomic_path(path) as tmp:
        try:
            with laspy.open(tmp, mode="w", header=header, do_compress=path.suffix.lower() == ".laz") as w:
                chunks = PointChunkWriter(w, w.header, types, lo, hi, path)
                yield chunks
        except SaroptError:
            raise
        except Exception as exc:  # closing flushes the last chunk: a full disk shows here
            raise OutputError(f"writing the point cloud failed ({type(exc).__name__}: {exc})",
                              path=path) from exc
    log.info("wrote %d points to %s in chunks (EPSG %s)", chunks.count, path, the_crs.to_epsg())


def resolve_crs(epsg, crs, path) -> pyproj.CRS:
    if (epsg is None) == (crs is None):
        raise InputError("give exactly one of epsg= or crs=", path=path, field="crs")
    try:
        return pyproj.CRS.from_epsg(int(epsg)) if epsg is not None else pyproj.CRS(crs)
    except pyproj.exceptions.CRSError as exc:
        raise InputError(f"unknown CRS {epsg if epsg is not None else crs!r} ({exc})",
                         path=path, field="crs") from exc


def _check_extra(extra: Mapping[str, np.ndarray], n: int, path: Path) -> dict[str, np.ndarray]:
    out = {}
    for name, arr in extra.items():
        a = np.asarray(arr)
        if a.dtype == bool:
            a = a.astype(np.uint8)
        if a.shape != (n,):
            raise InputError(f"extra dimension must have shape ({n},), got {a.shape}",
                             path=path, field=name)
        if a.dtype not in _EXTRA_TYPES:
            raise InputError(f"extra dimension type {a.dtype} not storable; expected one of "
                             "int8..int64, uint8..uint64, float32, float64",
                             path=path, field=name)
        if not name or len(name) > EXTRA_NAME_MAX or name.lower() in _RESERVED:
            raise InputError(f"extra dimension name must be 1-{EXTRA_NAME_MAX} characters and "
                             "not a standard LAS dimension", path=path, field=name)
        out[name] = a
    return out
