"""saropt.summary_files (rules tables and validation_tables): the files they write."""

from __future__ import annotations

import json

import pytest

from saropt.errors import InputError
from saropt.summary_files import table_ids, write_tables_files, write_validation_tables_files
from tests.conftest import REPO_ROOT, HtmlCells

LAYOUT = REPO_ROOT / "resources" / "paper_tables.yaml"


def test_tables_md_and_one_page_per_table(tmp_path):
    summary = tmp_path / "summary.json"
    summary.write_text(json.dumps({"sar_rpc": {"check_max_px": 1.2e-3}}))
    ids = table_ids(LAYOUT)
    html = {tid: tmp_path / f"{tid}.html" for tid in ids}
    write_tables_files({"summaries": [summary], "paper": LAYOUT},
                       {"tables": tmp_path / "tables.md", "html": html}, areas=["munich"])
    assert "| check max | 1.20e-03 | 1.20e-03 | — |" in (tmp_path / "tables.md").read_text()
    cells = HtmlCells()
    cells.feed(html["table2"].read_text())
    assert cells.rows[0] == ["figure", "munich", "munich (paper)", "munich (before #26)"]
    assert ["check max", "1.20e-03", "1.20e-03", "—"] in cells.rows


def test_pages_must_name_the_layouts_tables(tmp_path):
    summary = tmp_path / "summary.json"
    summary.write_text("{}")
    with pytest.raises(InputError, match="not the layout's tables"):
        write_tables_files({"summaries": [summary], "paper": LAYOUT},
                           {"tables": tmp_path / "t.md", "html": {"table2": tmp_path / "x.html"}},
                           areas=["a"])


def test_a_table_without_an_id_is_named(tmp_path):
    layout = tmp_path / "layout.yaml"
    layout.write_text("tables:\n  - {title: T, rows: []}\n")
    with pytest.raises(InputError, match="tables.0.id"):
        table_ids(layout)


def test_validation_page(tmp_path):
    csv = tmp_path / "sar.csv"
    csv.write_text("case,check_max_px\ns1_stripmap,1.5e-05\n")
    comp = tmp_path / "comparison.json"
    comp.write_text(json.dumps({"status": "data_absent", "message": "absent"}))
    out = tmp_path / "tables.html"
    write_validation_tables_files({"sar_rpc": csv, "comparisons": [comp]}, {"html": out},
                                  cases=["pair"])
    cells = HtmlCells()
    cells.feed(out.read_text())
    assert cells.rows[:2] == [["figure", "s1_stripmap"], ["check_max_px", "1.50e-05"]]
    assert cells.rows[3][:3] == ["pair", "data_absent", "absent"]
