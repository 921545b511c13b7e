"""Merge every stage's summary_part.json of one area into results/{area}/summary.json."""

import json
import logging
from pathlib import Path

from saropt.io.atomic import write_json
from saropt.summary import merge_parts, split_runtime


def main(snakemake):
    parts = []
    for path in snakemake.input.parts:
        parts.append((path, json.loads(Path(path).read_text())))
    # the area's optional inputs and the tables not measured without them
    params = getattr(snakemake, "params", None)
    inputs = dict(getattr(params, "inputs", None) or {})
    if inputs:
        parts.append(("area inputs", inputs))
    summary = merge_parts(parts)
    summary, runtime = split_runtime({"area": snakemake.wildcards.area, **summary})
    write_json(snakemake.output.summary, summary)
    write_json(snakemake.output.runtime, runtime)
    logging.getLogger(__name__).info("merged %d parts into %s", len(parts), snakemake.output.summary)


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
