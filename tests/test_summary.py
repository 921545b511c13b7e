"""saropt.summary: run measurements leave summary.json for runtime.json; the tables as
Markdown (every row has its header's cells, ``|`` in a label escaped) and as HTML pages
(every cell in the page, escaped)."""

import re
import yaml

from saropt.summary import (
    build_tables,
    render_table_html,
    render_tables,
    split_runtime,
    validation_tables,
)
from tests.conftest import REPO_ROOT, HtmlCells

#: the shipped layout of the tables
LAYOUT = yaml.safe_load((REPO_ROOT / "resources" / "paper_tables.yaml").read_text())
#: a summary of three costs (the cost-expanded rows), some rows with values
SUMMARY = {"scene": {"correlation": 0.19}, "epipolar": {"linear_max_abs_px": 0.038},
           "accuracy": {"census": {"points": 21877, "original": {"q50": 4.6756663}},
                        "mi": {"points": 10, "original": {"q50": float("nan")}},
                        "mi_census": {}}}


def markdown_cells(line: str) -> list[str]:
    """The cells of a Markdown table line, split at unescaped "|" only."""
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]


def test_summary_split_keeps_results_and_moves_run_measurements():
    summary = {"area": "a", "preprocess": {"seconds": 2.5, "shape": [3, 4]},
               "scene": {"generation_seconds": 1.0, "generation_peak_memory_mb": 40.0,
                         "realism": {"corr": 0.1}},
               "matching": {"census": {"seconds": 3.0, "matched_share": 0.4}}}
    result, runtime = split_runtime(summary)
    assert result == {"area": "a", "preprocess": {"shape": [3, 4]}, "scene": {"realism": {"corr": 0.1}},
                      "matching": {"census": {"matched_share": 0.4}}}
    assert runtime == {"preprocess": {"seconds": 2.5},
                       "scene": {"generation_seconds": 1.0, "generation_peak_memory_mb": 40.0},
                       "matching": {"census": {"seconds": 3.0}}}



def test_markdown_rows_have_the_headers_cells_and_keep_their_bars():
    """Issue 17 item 5: five rows of the shipped layout ("max |residual|" twice, "median
    |height error|" once per cost) had unescaped bars, so tables.md split them."""
    summaries = {"a": SUMMARY, "b": {}}
    md = render_tables(summaries, LAYOUT["tables"], LAYOUT["paper"],
                       previous=LAYOUT.get("previous"), notes=LAYOUT.get("notes"))
    tables = build_tables(summaries, LAYOUT["tables"], LAYOUT["paper"], LAYOUT.get("previous"))
    lines = [ln for ln in md.splitlines() if ln.startswith("| ")]
    assert [markdown_cells(ln) for ln in lines] == [
        row for t in tables for row in (t.header, *t.rows)]
    # 5 rows before issue 26, and the error budget's six "median |error|" rows per cost
    assert sum("\\|" in ln for ln in lines) == 5 + 6 * 3
    assert "| linear fit max \\|residual\\| | 0.038 |" in md


def test_html_page_holds_every_cell_escaped():
    tables = build_tables({"munich": SUMMARY}, LAYOUT["tables"], LAYOUT["paper"])
    (t6,) = [t for t in tables if t.id == "table6"]
    assert t6.header == ["figure", "munich", "munich (paper)"]
    rows = {row[0]: row[1:] for row in t6.rows}
    assert rows["census: original q50"] == ["4.676", "1.890"]
    assert rows["mi: original q50"] == ["NaN", "1.890"]
    assert rows["mi_census: points"] == ["—", "—"]
    page = render_table_html(t6, ["a note with <b> & friends"])
    parser = HtmlCells()
    parser.feed(page)
    assert parser.rows == [t6.header, *t6.rows]
    assert "a note with &lt;b&gt; &amp; friends" in page
    assert f"<title>{t6.title}</title>" in page


def test_every_table_of_the_layout_has_an_id_and_a_caption():
    """The report shows each table as results/tables/{id}.html with
    workflow/report/table_{id}.rst as its caption (workflow/rules/report.smk)."""
    ids = [t["id"] for t in LAYOUT["tables"]]
    assert len(set(ids)) == len(ids) == len(LAYOUT["tables"])
    for tid in ids:
        assert (REPO_ROOT / "workflow" / "report" / f"table_{tid}.rst").is_file(), tid


def _comparison(median, n):
    return {"median_diff_m": median, "median_abs_diff_m": abs(median), "nmad_m": 0.5,
            "cells_valid": n, "cells_valid_reference": n - 1, "target": {"met": True}}


def test_validation_tables_one_row_per_dsm_and_per_pair_of_a_triplet():
    sar_rows = [{"case": "s1_stripmap", "n_reference_points": "12", "check_max_px": "1.5e-05",
                 "regularization": "gcv"},
                {"case": "iceye_grd", "n_reference_points": "9", "check_max_px": "0.25",
                 "regularization": "gcv"}]
    comparisons = {
        "pair": {"status": "compared", "images": ["img_01", "img_02"],
                 "comparison": _comparison(-0.018, 499238), "pairs": {"img_02": {}}},
        "triplet": {"status": "compared", "images": ["img_02", "img_01", "img_03"],
                    "comparison": _comparison(-0.049, 491341),
                    "pairs": {"img_01": {"comparison": _comparison(-2.368, 492194)},
                              "img_03": {"comparison": _comparison(2.321, 492222)}}},
        "other": {"status": "data_absent", "message": "no s2p DSM in x/other"},
    }
    sar, s2p = validation_tables(sar_rows, comparisons)
    assert sar.header == ["figure", "s1_stripmap", "iceye_grd"]
    assert sar.rows == [["n_reference_points", "12", "9"], ["check_max_px", "1.50e-05", "0.250"],
                        ["regularization", "gcv", "gcv"]]
    assert s2p.header[:3] == ["case", "status", "our DSM"]
    assert [r[:4] for r in s2p.rows] == [
        ["pair", "compared", "img_01 + img_02", "-0.018"],
        ["triplet", "compared", "img_02 + img_01 + img_03, all rays", "-0.049"],
        ["triplet", "compared", "img_02 + img_01", "-2.368"],
        ["triplet", "compared", "img_02 + img_03", "2.321"],
        ["other", "data_absent", "no s2p DSM in x/other", "—"]]
    assert s2p.rows[1][-2:] == ["491341", "491340"]


def test_an_area_without_lidar_or_check_points_says_not_measured():
    """Issue 18 item 3: a real area without a LiDAR has no accuracy figures (its costs come
    from its matching figures), one without check points no Table 4; their cells say why
    and the notes list them, nothing is made up."""
    from saropt.summary import not_measured_notes

    bare = {"matching": {"census": {"valid_fraction": 0.4}},
            "adjustment": {"check_rmse_before_m": None},
            "not_measured": {"table4": "not measured (no check points)",
                             "table5": "not measured (no LiDAR)",
                             "table6": "not measured (no LiDAR)"}}
    tables = {t.id: t for t in build_tables({"real": bare}, LAYOUT["tables"], LAYOUT["paper"])}
    for tid, reason in bare["not_measured"].items():
        assert tables[tid].rows, tid
        assert all(row[1] == reason for row in tables[tid].rows), tables[tid].rows
    assert tables["table6"].rows[0][0].startswith("census:")
    assert tables["epipolar"].rows[0][1] == "—"  # measured tables keep their cells
    both = {t.id: t for t in build_tables({"munich": SUMMARY, "real": bare}, LAYOUT["tables"])}
    row = both["table6"].rows[0]  # census points: munich's figure, real's reason
    assert row[1] == "21877" and row[3] == "not measured (no LiDAR)"
    notes = not_measured_notes({"munich": SUMMARY, "real": bare})
    assert len(notes) == 1 and notes[0].startswith("real: table4: not measured")
    assert "not measured (no LiDAR)" in render_table_html(tables["table5"])
