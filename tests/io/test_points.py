"""Tie / check point CSV: round trip and every kind of bad input names file, line, column."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.errors import InputError
from saropt.io.points import PointTable, read_points, write_points

HEADER = "id,sar_row,sar_col,opt_row,opt_col"


def _write(tmp_path, text, name="tp.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_round_trip_with_optional_columns(tmp_path):
    t = PointTable(np.array(["a", "b"]), [1.25, 2.0], [3.0, 4.5], [5.0, 6.0], [7.0, 8.125],
                   extra={"height_m": np.array([570.5, np.nan]), "kind": np.array(["x", "y"])})
    p = tmp_path / "out.csv"
    write_points(p, t)
    back = read_points(p, sar_shape=(10, 10), opt_shape=(10, 10))
    assert list(back.ids) == ["a", "b"]
    np.testing.assert_array_equal(back.sar_row, t.sar_row)
    np.testing.assert_array_equal(back.opt_col, t.opt_col)
    assert back.extra["height_m"][0] == 570.5 and np.isnan(back.extra["height_m"][1])
    assert list(back.extra["kind"]) == ["x", "y"]


def test_columns_in_any_order_and_comments(tmp_path):
    p = _write(tmp_path, "# measured by hand\nopt_col,opt_row,id,sar_col,sar_row\n1,2,p1,3,4\n\n")
    t = read_points(p)
    assert (t.sar_row[0], t.sar_col[0], t.opt_row[0], t.opt_col[0]) == (4, 3, 2, 1)


@pytest.mark.parametrize(
    "text, field, where",
    [
        ("id,sar_row,sar_col,opt_row\np,1,2,3\n", "opt_col", "missing"),
        (HEADER + ",heigth_m\np,1,2,3,4,5\n", "heigth_m", "unknown column"),
        (HEADER + "\np,1,2,x3,4\n", "opt_row", "line 2"),
        (HEADER + "\np,1,2,3,4\nq,1,nan,3,4\n", "sar_col", "line 3"),
        (HEADER + "\np,1,2,3,4\np,1,2,3,4\n", "id", "repeated"),
        (HEADER + "\n,1,2,3,4\n", "id", "empty id"),
    ],
)
def test_bad_files_name_file_line_and_column(tmp_path, text, field, where):
    p = _write(tmp_path, text)
    with pytest.raises(InputError) as e:
        read_points(p)
    msg = str(e.value)
    assert str(p) in msg and field in msg and where in msg


def test_wrong_field_count(tmp_path):
    p = _write(tmp_path, HEADER + "\np,1,2,3\n")
    with pytest.raises(InputError, match="line 2: 4 fields, expected 5"):
        read_points(p)


def test_outside_either_image(tmp_path):
    p = _write(tmp_path, HEADER + "\np,1,2,3,4\nq,1,2,3,99.6\n")
    read_points(p, sar_shape=(10, 10))
    with pytest.raises(InputError, match=r"line 3 \(id 'q'\).*outside the optical image") as e:
        read_points(p, sar_shape=(10, 10), opt_shape=(100, 100))
    assert "opt_col" in str(e.value)
    with pytest.raises(InputError, match="outside the SAR image"):
        read_points(p, sar_shape=(1, 10))


def test_missing_and_empty_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_points(tmp_path / "nope.csv")
    with pytest.raises(InputError, match="empty file"):
        read_points(_write(tmp_path, "\n"))
