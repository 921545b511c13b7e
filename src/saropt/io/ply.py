"""Binary PLY point clouds, for tools that cannot open LAS / LAZ (Debian's CloudCompare
2.11 is built without LASlib / PDAL).

:func:`write_ply` writes ``binary_little_endian`` PLY 1.0: one ``vertex`` element with x, y,
z as doubles in the cloud's CRS (UTM easting, northing, ellipsoidal height [m]: nothing is
lost) and each further per-point value as its own property (CloudCompare loads them as
scalar fields). The header's comments name the CRS and the global shift to give
CloudCompare (``-O -GLOBAL_SHIFT dx dy dz file``): CloudCompare holds float32 coordinates,
and with ``-GLOBAL_SHIFT AUTO`` it picks a shift per file, so two clouds compared in one
session may land in different frames; one explicit shift for every cloud keeps them in one
frame. Written atomically.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from saropt.errors import InputError
from saropt.io.atomic import atomic_path

#: PLY type names of the numpy types a property can have
_PLY_TYPES = {np.dtype(k): v for k, v in (("i1", "char"), ("u1", "uchar"), ("i2", "short"),
              ("u2", "ushort"), ("i4", "int"), ("u4", "uint"), ("f4", "float"),
              ("f8", "double"))}  # fmt: skip
#: the global shift is rounded to this [m] (keeps shifted coordinates of a city-sized cloud
#: below 1e3 m: float32 resolves them to ~0.1 mm)
SHIFT_ROUNDING_M = 1000.0
#: prefix of the header comment holding the shift
SHIFT_COMMENT = "global_shift"


def suggested_shift(xyz: np.ndarray) -> tuple[float, float, float]:
    """The shift (added to the coordinates) that brings the cloud's mean near the origin:
    minus the mean easting and northing rounded to :data:`SHIFT_ROUNDING_M`, 0 in z."""
    m = np.asarray(xyz, dtype=np.float64).mean(axis=0) if len(xyz) else np.zeros(3)
    return (float(-np.round(m[0] / SHIFT_ROUNDING_M) * SHIFT_ROUNDING_M),
            float(-np.round(m[1] / SHIFT_ROUNDING_M) * SHIFT_ROUNDING_M), 0.0)


def write_ply(path: str | os.PathLike, xyz: np.ndarray, *,
              fields: Mapping[str, np.ndarray] | None = None, crs_name: str = "",
              shift: tuple[float, float, float] | None = None,
              comments: list[str] | None = None) -> tuple[float, float, float]:
    """Write a binary PLY point cloud; returns the global shift written in its header.

    Parameters
    ----------
    path : destination (.ply).
    xyz : (N, 3) float64 coordinates [m].
    fields : name -> (N,) array per point (integer or float types; bool as uchar).
    crs_name : the CRS, for the header comment (e.g. "WGS 84 / UTM zone 32N + ellipsoidal
        height").
    shift : the global shift to suggest (default :func:`suggested_shift`).
    comments : further header comment lines.
    """
    path = Path(path)
    xyz = np.asarray(xyz, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3 or not np.all(np.isfinite(xyz)):
        raise InputError(f"xyz must be finite with shape (N, 3), got {xyz.shape}", path=path,
                         field="xyz")
    cols = {}
    for name, arr in (fields or {}).items():
        a = np.asarray(arr)
        if a.dtype == bool:
            a = a.astype(np.uint8)
        if a.shape != (len(xyz),) or a.dtype not in _PLY_TYPES:
            raise InputError(f"field must be (N,) of {sorted(map(str, _PLY_TYPES))}, got "
                             f"{a.shape} {a.dtype}", path=path, field=name)
        if name in ("x", "y", "z") or not name.isidentifier():
            raise InputError("a field name must be an identifier other than x, y, z",
                             path=path, field=name)
        cols[name] = a
    shift = suggested_shift(xyz) if shift is None else tuple(float(v) for v in shift)
    dt = np.dtype([("x", "<f8"), ("y", "<f8"), ("z", "<f8"),
                   *((n, a.dtype.newbyteorder("<")) for n, a in cols.items())])
    rec = np.empty(len(xyz), dtype=dt)
    rec["x"], rec["y"], rec["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    for n, a in cols.items():
        rec[n] = a
    head = ["ply", "format binary_little_endian 1.0", "comment written by saropt"]
    if crs_name:
        head.append(f"comment crs {crs_name}")
    head.append(f"comment {SHIFT_COMMENT} {shift[0]:.3f} {shift[1]:.3f} {shift[2]:.3f} "
                f"(add to x y z; CloudCompare: -O -GLOBAL_SHIFT {shift[0]:.3f} {shift[1]:.3f} "
                f"{shift[2]:.3f} <file>, the same for every cloud of a comparison)")
    head += [f"comment {c}" for c in comments or []]
    head.append(f"element vertex {len(xyz)}")
    head += [f"property double {n}" for n in ("x", "y", "z")]
    head += [f"property {_PLY_TYPES[a.dtype]} {n}" for n, a in cols.items()]
    head.append("end_header")
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(("\n".join(head) + "\n").encode("ascii"))
        f.write(rec.tobytes())
    return shift  # type: ignore[return-value]


def read_ply_header(path: str | os.PathLike) -> list[str]:
    """The header lines of a PLY file (up to ``end_header``)."""
    lines = []
    with open(path, "rb") as f:
        for raw in f:
            line = raw.decode("ascii", "replace").rstrip("\n")
            lines.append(line)
            if line == "end_header":
                return lines
    raise InputError("no end_header: not a PLY file", path=path)


def las_to_ply(src: str | os.PathLike, dst: str | os.PathLike, *,
               shift: tuple[float, float, float] | None = None) -> tuple[float, float, float]:
    """Convert a LAS / LAZ cloud (e.g. the LiDAR reference) to binary PLY with its
    intensity and extra dimensions; returns the shift written (give the same ``shift`` to
    every cloud that will be compared)."""
    from saropt.io.las import read_points

    xyz, crs, extra = read_points(src)
    fields = {k: v for k, v in extra.items() if np.asarray(v).dtype in _PLY_TYPES}
    return write_ply(dst, xyz, fields=fields, crs_name=crs.name, shift=shift)
