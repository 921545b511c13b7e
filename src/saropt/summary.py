"""The figures of every table: merging stage fragments and rendering ``tables.md``.

Each stage writes a ``summary_part.json`` whose top-level key is its own
(``{"sar_rpc": {...}}``, ``{"matching": {"census": {...}}}``); :func:`merge_parts` deep-merges
them into ``results/{area}/summary.json`` and refuses two stages writing the same leaf.
:func:`render_tables` writes the paper's tables for all areas side by side with the paper's
own numbers (``resources/paper_tables.yaml``).
"""

from __future__ import annotations

import math
import re
from typing import Any, Iterable, Mapping

from saropt.errors import InputError

#: summary keys that measure the run (time, memory), not its result: they go to
#: ``runtime.json`` so that one config gives a byte-identical ``summary.json``
RUNTIME_KEY = re.compile(r"(^seconds$|_seconds$|_peak_memory_mb$|^peak_memory_mb$)")


def deep_merge(into: dict[str, Any], part: Mapping[str, Any], *, source: str = "", _path: str = "") -> dict:
    """Merge ``part`` into ``into`` in place; a leaf written twice raises InputError."""
    for key, value in part.items():
        path = f"{_path}.{key}" if _path else str(key)
        if key in into and isinstance(into[key], dict) and isinstance(value, Mapping):
            deep_merge(into[key], value, source=source, _path=path)
        elif key in into:
            raise InputError(f"summary key written by two stages (already {into[key]!r})", path=source, field=path)
        else:
            into[key] = dict(value) if isinstance(value, Mapping) else value
    return into


def merge_parts(parts: Iterable[tuple[str, Mapping[str, Any]]]) -> dict[str, Any]:
    """Deep-merge ``(source_name, fragment)`` pairs into one summary dictionary."""
    out: dict[str, Any] = {}
    for source, part in parts:
        if not isinstance(part, Mapping):
            raise InputError("a summary fragment must be a JSON object", path=source)
        deep_merge(out, part, source=source)
    return out


def split_runtime(summary: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(result, runtime): the summary without the keys of :data:`RUNTIME_KEY`, and those
    keys alone in the same nesting (empty branches left out)."""
    result: dict[str, Any] = {}
    runtime: dict[str, Any] = {}
    for key, value in summary.items():
        if isinstance(value, Mapping):
            sub, sub_rt = split_runtime(value)
            result[key] = sub
            if sub_rt:
                runtime[key] = sub_rt
        elif RUNTIME_KEY.search(str(key)):
            runtime[key] = value
        else:
            result[key] = value
    return result, runtime


def lookup(summary: Mapping[str, Any], dotted: str) -> Any:
    """``summary['a']['b']`` for ``dotted='a.b'``, or None where any level is missing."""
    node: Any = summary
    for key in dotted.split("."):
        if isinstance(node, (list, tuple)) and key.isdigit() and int(key) < len(node):
            node = node[int(key)]
        elif isinstance(node, Mapping) and key in node:
            node = node[key]
        else:
            return None
    return node


def _fmt(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "NaN"
        a = abs(value)
        if a != 0 and (a < 1e-2 or a >= 1e5):
            return f"{value:.2e}"
        return f"{value:.3f}"
    return str(value)


def render_tables(
    summaries: Mapping[str, Mapping[str, Any]],
    tables: list[Mapping[str, Any]],
    paper: Mapping[str, Any] | None = None,
    previous: Mapping[str, Any] | None = None,
    notes: list[str] | None = None,
) -> str:
    """Markdown with one table per paper table: rows = figures, columns = areas (+ paper,
    + an earlier state of the project where ``previous`` gives one).

    ``tables`` is a list of ``{"title": str, "rows": [{"label": str, "key": dotted, "paper": key}]}``
    where ``key`` may contain ``{cost}``, expanded over the costs found in the summaries.
    ``paper`` maps ``"<paper key>"`` to ``{area: value}``; ``previous`` has ``"label"`` (the
    column's name) and ``"values"``: ``{dotted summary key: {area: value}}``; ``notes`` are
    paragraphs printed under the heading.
    """
    paper = paper or {}
    prev_label = (previous or {}).get("label")
    prev = (previous or {}).get("values") or {}
    areas = list(summaries)
    costs = sorted({c for s in summaries.values() for c in (lookup(s, "accuracy") or {})})
    lines = ["# saropt: the paper's tables, per study area", ""]
    lines.append("Values from `results/{area}/summary.json`; \"paper\" columns are the numbers "
                 "Bagheri et al. (2018) report for their real TerraSAR-X / WorldView-2 data "
                 "(— where the paper gives none for that row).")
    lines.append("")
    if prev_label:
        lines.append(f"\"{prev_label}\" columns are this project's own figures from before a "
                     "change of the study areas (— where none was recorded).")
        lines.append("")
    for note in notes or []:
        lines.append(note.strip())
        lines.append("")
    for table in tables:
        lines.append(f"## {table['title']}")
        lines.append("")
        header = ["figure"]
        for area in areas:
            header += [area, f"{area} (paper)"]
            if prev_label:
                header.append(f"{area} ({prev_label})")
        lines.append("| " + " | ".join(header) + " |")
        lines.append("|" + "---|" * len(header))
        for row in table["rows"]:
            expanded = [(row["label"], row["key"], row.get("paper"))]
            if "{cost}" in row["key"]:
                expanded = [
                    (row["label"].format(cost=c), row["key"].format(cost=c),
                     row.get("paper", "").format(cost=c) if row.get("paper") else None)
                    for c in costs
                ]
            for label, key, pkey in expanded:
                cells = [label]
                for area in areas:
                    cells.append(_fmt(lookup(summaries[area], key)))
                    pval = (paper.get(pkey) or {}).get(area) if pkey else None
                    cells.append(_fmt(pval))
                    if prev_label:
                        cells.append(_fmt((prev.get(key) or {}).get(area)))
                lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines) + "\n"
