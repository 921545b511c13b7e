"""Tables as CSV text: the paper's tables and the validation tables (one format each)."""

from __future__ import annotations

import csv
import io


def rows_csv(rows: list[dict], float_format: str = ".6f") -> str:
    """CSV text of ``rows`` (dicts of one shape): the first row's keys as header, one line
    per row, ``\\n``-terminated, floats formatted with ``float_format``, other values as
    ``str`` does."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (format(v, float_format) if isinstance(v, float) else v)
                         for k, v in row.items()})
    return buf.getvalue()
