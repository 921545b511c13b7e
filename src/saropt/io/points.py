"""SAR-optical tie / check point tables (CSV), read and written with validation.

File layout (one header line, comma separated, one point per line)::

    id,sar_row,sar_col,opt_row,opt_col[,optional columns]

- ``id``: a non-empty label, unique in the file.
- ``sar_row, sar_col``: the point in the SAR image; ``opt_row, opt_col``: in the optical
  image. Pixels, zero-based, integer values at pixel centres (the RPC LINE/SAMP
  convention of ``saropt.sensors.base``); sub-pixel values allowed.
- Optional numeric columns: ``height_m`` (ellipsoidal height of the point [m], used
  instead of a constant or LiDAR height), ``lon``, ``lat`` [deg], ``sigma_px`` (a priori
  measurement STD [px]); any column named ``truth_*`` (numeric, e.g. what a synthetic
  scene knows). Optional text columns: ``kind``, ``note``. Any other column is refused, so
  a misspelt header fails loudly instead of being ignored.

Every problem raises :class:`saropt.errors.InputError` naming the file, the line (1 is
the header) and the column, with what was expected.
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from saropt.errors import InputError
from saropt.io.atomic import atomic_path

#: columns every tie / check point file must have, in this order when written
REQUIRED_COLUMNS = ("id", "sar_row", "sar_col", "opt_row", "opt_col")
#: optional numeric columns and their meaning
OPTIONAL_NUMERIC_COLUMNS = ("height_m", "lon", "lat", "sigma_px")
#: optional free-text columns
OPTIONAL_TEXT_COLUMNS = ("kind", "note")
#: prefix of further optional numeric columns (synthetic truth)
TRUTH_PREFIX = "truth_"
#: pixel-centre convention: an image of n pixels covers [-0.5, n - 0.5] [px]
PIXEL_EDGE = 0.5


@dataclass(frozen=True)
class PointTable:
    """SAR-optical point pairs.

    Attributes
    ----------
    ids : (n,) str array of point labels.
    sar_row, sar_col, opt_row, opt_col : (n,) float64 arrays [px].
    extra : optional columns by name: (n,) float64 arrays (NaN where a cell was empty)
        for numeric ones, (n,) str arrays for ``kind`` / ``note``.
    """

    ids: np.ndarray
    sar_row: np.ndarray
    sar_col: np.ndarray
    opt_row: np.ndarray
    opt_col: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        n = len(self.ids)
        for name in REQUIRED_COLUMNS[1:]:
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.shape != (n,):
                raise InputError(f"expected {n} values, got shape {arr.shape}", field=name)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "ids", np.asarray(self.ids, dtype=str))
        for name, arr in self.extra.items():
            if np.shape(arr) != (n,):
                raise InputError(f"expected {n} values, got shape {np.shape(arr)}", field=name)

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def sar(self) -> tuple[np.ndarray, np.ndarray]:
        """(sar_row, sar_col) [px]."""
        return self.sar_row, self.sar_col

    @property
    def opt(self) -> tuple[np.ndarray, np.ndarray]:
        """(opt_row, opt_col) [px]."""
        return self.opt_row, self.opt_col

    def subset(self, mask) -> PointTable:
        """The points where ``mask`` (bool (n,) or index array) selects."""
        idx = np.arange(len(self))[mask]
        return PointTable(
            self.ids[idx], self.sar_row[idx], self.sar_col[idx], self.opt_row[idx],
            self.opt_col[idx], {k: v[idx] for k, v in self.extra.items()},
        )


def no_points() -> PointTable:
    """A table of no point (an area without tie or check points)."""
    empty = np.zeros(0)
    return PointTable(np.zeros(0, dtype=str), empty, empty, empty, empty)


def _column_kind(name: str) -> str | None:
    if name in REQUIRED_COLUMNS[1:] or name in OPTIONAL_NUMERIC_COLUMNS:
        return "number"
    if name.startswith(TRUTH_PREFIX) and len(name) > len(TRUTH_PREFIX):
        return "number"
    if name in OPTIONAL_TEXT_COLUMNS or name == "id":
        return "text"
    return None


def read_points(
    path: str | os.PathLike,
    *,
    sar_shape: tuple[int, int] | None = None,
    opt_shape: tuple[int, int] | None = None,
) -> PointTable:
    """Read and validate a tie / check point CSV.

    Parameters
    ----------
    path : the CSV file.
    sar_shape, opt_shape : (rows, cols) of the SAR and the optical image; when given,
        every point must lie inside that image ([-0.5, n - 0.5] in both axes).

    Raises
    ------
    InputError
        Missing file, empty file, missing / unknown / repeated column, wrong number of
        fields, non-numeric or non-finite value, empty or repeated id, point outside an
        image. The message names the file, the line and the column.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("point file not found", path=path)
    text = path.read_text(encoding="utf-8-sig")
    rows = [r for r in csv.reader(io.StringIO(text))]
    # blank lines and comment lines ('#') are skipped, keeping line numbers for messages
    lines = [(i + 1, [c.strip() for c in r]) for i, r in enumerate(rows)
             if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    if not lines:
        raise InputError(f"empty file, expected header {','.join(REQUIRED_COLUMNS)}", path=path)
    header_line, header = lines[0]
    seen: set[str] = set()
    for name in header:
        if name in seen:
            raise InputError(f"line {header_line}: column repeated", path=path, field=name)
        seen.add(name)
        if _column_kind(name) is None:
            raise InputError(
                f"line {header_line}: unknown column; expected {', '.join(REQUIRED_COLUMNS)} "
                f"and optionally {', '.join(OPTIONAL_NUMERIC_COLUMNS + OPTIONAL_TEXT_COLUMNS)} "
                f"or {TRUTH_PREFIX}*", path=path, field=name or "<empty>")
    for name in REQUIRED_COLUMNS:
        if name not in seen:
            raise InputError(f"line {header_line}: missing required column "
                             f"(header must contain {','.join(REQUIRED_COLUMNS)})",
                             path=path, field=name)
    values: dict[str, list] = {name: [] for name in header}
    for lineno, cells in lines[1:]:
        if len(cells) != len(header):
            raise InputError(f"line {lineno}: {len(cells)} fields, expected {len(header)}",
                             path=path)
        for name, cell in zip(header, cells):
            if _column_kind(name) == "number":
                if cell == "" and name not in REQUIRED_COLUMNS:
                    values[name].append(np.nan)
                    continue
                try:
                    v = float(cell)
                except ValueError:
                    raise InputError(f"line {lineno}: {cell!r} is not a number",
                                     path=path, field=name) from None
                if not np.isfinite(v):
                    raise InputError(f"line {lineno}: {cell!r} is not a finite number",
                                     path=path, field=name)
                values[name].append(v)
            else:
                if name == "id" and cell == "":
                    raise InputError(f"line {lineno}: empty id", path=path, field="id")
                values[name].append(cell)
    ids = values["id"]
    dup = {i for i in ids if ids.count(i) > 1}
    if dup:
        raise InputError(f"repeated id(s) {sorted(dup)}", path=path, field="id")
    # the four float columns by position: mypy cannot count a starred generator
    table = PointTable(  # type: ignore[misc]
        np.asarray(ids, dtype=str),
        *(np.asarray(values[n], dtype=np.float64) for n in REQUIRED_COLUMNS[1:]),  # type: ignore[arg-type]
        extra={n: (np.asarray(values[n], dtype=np.float64) if _column_kind(n) == "number"
                   else np.asarray(values[n], dtype=str))
               for n in header if n not in REQUIRED_COLUMNS},
    )
    data_lines = [ln for ln, _ in lines[1:]]
    for image, shape in (("sar", sar_shape), ("opt", opt_shape)):
        if shape is not None:
            _check_inside(table, image, shape, path, data_lines)
    return table


def _check_inside(table: PointTable, image: str, shape, path, data_lines) -> None:
    for axis, n in zip(("row", "col"), shape):
        name = f"{image}_{axis}"
        v = getattr(table, name)
        bad = np.flatnonzero((v < -PIXEL_EDGE) | (v > n - PIXEL_EDGE))
        if bad.size:
            i = bad[0]
            raise InputError(
                f"line {data_lines[i]} (id {str(table.ids[i])!r}): {v[i]:.3f} is outside the "
                f"{'SAR' if image == 'sar' else 'optical'} image, expected "
                f"{-PIXEL_EDGE} <= {name} <= {n - PIXEL_EDGE} ({len(bad)} point(s) outside)",
                path=path, field=name)


def check_points_inside(table: PointTable, *, sar_shape=None, opt_shape=None,
                        path=None) -> None:
    """Raise InputError if a point of ``table`` lies outside an image of the given shape."""
    lines = list(range(2, len(table) + 2))
    for image, shape in (("sar", sar_shape), ("opt", opt_shape)):
        if shape is not None:
            _check_inside(table, image, shape, path, lines)


def write_points(path: str | os.PathLike, table: PointTable, *, decimals: int = 4) -> None:
    """Write ``table`` as CSV (required columns first, then the optional ones), atomically.

    ``decimals``: digits after the point for pixel and height values (4 digits = 1e-4 px).
    """
    for name in table.extra:
        if _column_kind(name) is None or name in REQUIRED_COLUMNS:
            raise InputError("column not allowed in a point file", path=path, field=name)
    header = list(REQUIRED_COLUMNS) + list(table.extra)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for i in range(len(table)):
        row = [table.ids[i]]
        for name in REQUIRED_COLUMNS[1:]:
            row.append(f"{getattr(table, name)[i]:.{decimals}f}")
        for name, arr in table.extra.items():
            v = arr[i]
            if _column_kind(name) == "number":
                row.append("" if not np.isfinite(v) else
                           (f"{v:.9f}" if name in ("lon", "lat") else f"{v:.{decimals}f}"))
            else:
                row.append(str(v))
        w.writerow(row)
    with atomic_path(path) as tmp:
        tmp.write_text(buf.getvalue())
