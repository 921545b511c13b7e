"""The paper's tables from files to files: the entry points of rules tables and
validation_tables.

:func:`write_tables_files` reads every area's ``summary.json`` and the layout
(``resources/paper_tables.yaml``: the tables, their rows, the paper's numbers) and writes
``tables.md`` (all tables, Markdown) and one HTML page per table, which the Snakemake
report shows in the page (``workflow/rules/report.smk``);
:func:`write_validation_tables_files` the real-data validation's tables as one page.
"""

from __future__ import annotations

import csv
import json
import logging
import os
from pathlib import Path
from typing import Mapping

import yaml

from saropt.errors import InputError
from saropt.io.atomic import write_text
from saropt.summary import (
    build_tables,
    intro_paragraphs,
    not_measured_notes,
    render_page_html,
    render_table_html,
    render_tables,
    validation_tables,
)

log = logging.getLogger(__name__)


def table_ids(layout_path: str | os.PathLike) -> list[str]:
    """The ``id`` of every table of the layout file, in order (the report's file names)."""
    layout = _read_layout(layout_path)
    return [str(t["id"]) for t in layout["tables"]]


def _read_layout(path: str | os.PathLike) -> dict:
    layout = yaml.safe_load(Path(path).read_text())
    for i, table in enumerate(layout.get("tables") or []):
        if not table.get("id"):
            raise InputError(f"table {i} ({table.get('title')!r}) has no id", path=path,
                             field=f"tables.{i}.id")
    return layout


def write_tables_files(inputs: Mapping, outputs: Mapping, *, areas: list[str]) -> None:
    """Write ``tables.md`` and the HTML page of every table.

    Parameters
    ----------
    inputs : ``summaries`` (the areas' summary.json paths, in the order of ``areas``) and
        ``paper`` (the layout file).
    outputs : ``tables`` (the Markdown file) and ``html`` (``{table id: path}``, one for
        every table of the layout).
    areas : the study areas, the tables' columns.

    Raises
    ------
    InputError : a table without an ``id``, or ``outputs["html"]`` not naming exactly the
        layout's tables.
    """
    layout = _read_layout(inputs["paper"])
    summaries = {area: json.loads(Path(path).read_text())
                 for area, path in zip(areas, inputs["summaries"], strict=True)}
    paper, previous = layout.get("paper"), layout.get("previous")
    missing = not_measured_notes(summaries)
    write_text(outputs["tables"], render_tables(summaries, layout["tables"], paper,
                                                previous=previous,
                                                notes=list(layout.get("notes") or []) + missing))
    tables = build_tables(summaries, layout["tables"], paper, previous)
    html = dict(outputs["html"])
    if sorted(html) != sorted(t.id for t in tables):
        raise InputError(f"the HTML outputs {sorted(html)} are not the layout's tables "
                         f"{[t.id for t in tables]}", path=inputs["paper"], field="tables")
    paragraphs = intro_paragraphs(previous, missing)
    for table in tables:
        write_text(html[table.id], render_table_html(table, paragraphs))
    log.info("wrote %s and %d HTML tables for %s", outputs["tables"], len(tables), areas)


def write_validation_tables_files(inputs: Mapping, outputs: Mapping, *, cases: list[str]) -> None:
    """Write the real-data validation's tables as one HTML page for the report.

    Parameters
    ----------
    inputs : ``sar_rpc`` (``sar_rpc_real_orbits.csv`` of rule validate_sar_rpc) and
        ``comparisons`` (each s2p case's ``comparison.json``, in the order of ``cases``).
    outputs : ``html``, the page.
    cases : the s2p case names.
    """
    with open(inputs["sar_rpc"], newline="") as f:
        sar_rows = list(csv.DictReader(f))
    comparisons = {case: json.loads(Path(path).read_text())
                   for case, path in zip(cases, inputs["comparisons"], strict=True)}
    tables = validation_tables(sar_rows, comparisons)
    write_text(outputs["html"], render_page_html(
        "Real-data validation", tables,
        ["SAR RPCs: the rigorous model of each real orbit (Sentinel-1 StripMap, ICEYE GRD) and "
         "the RPC fitted to it. s2p: our DSM of each Pleiades case on s2p's grid against "
         "s2p's own DSM (docs/results.md)."]))
    log.info("wrote %s: %d SAR orbits, %d s2p cases", outputs["html"], len(sar_rows),
             len(comparisons))
