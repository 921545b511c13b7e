"""Merge every stage's summary_part.json of one area into results/{area}/summary.json."""

import json
import logging
from pathlib import Path

from saropt.io.atomic import write_json
from saropt.summary import merge_parts


def main(snakemake):
    logging.basicConfig(filename=snakemake.log[0], level=logging.INFO, force=True)
    parts = []
    for path in snakemake.input.parts:
        parts.append((path, json.loads(Path(path).read_text())))
    summary = merge_parts(parts)
    summary = {"area": snakemake.wildcards.area, **summary}
    write_json(snakemake.output.summary, summary)
    logging.getLogger(__name__).info("merged %d parts into %s", len(parts), snakemake.output.summary)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
