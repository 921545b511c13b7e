"""Render results/tables.md: every paper table for every area, beside the paper's numbers."""

import json
from pathlib import Path

import yaml

from saropt.io.atomic import write_text
from saropt.summary import render_tables


def main(snakemake):
    layout = yaml.safe_load(Path(snakemake.input.paper).read_text())
    summaries = {
        area: json.loads(Path(path).read_text())
        for area, path in zip(snakemake.params.areas, snakemake.input.summaries)
    }
    write_text(snakemake.output.tables, render_tables(summaries, layout["tables"], layout["paper"],
                                                          previous=layout.get("previous"),
                                                          notes=layout.get("notes")))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
