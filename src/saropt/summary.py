"""The figures of every table: merging stage fragments and rendering ``tables.md``.

Each stage writes a ``summary_part.json`` whose top-level key is its own
(``{"sar_rpc": {...}}``, ``{"matching": {"census": {...}}}``); :func:`merge_parts` deep-merges
them into ``results/{area}/summary.json`` and refuses two stages writing the same leaf.
:func:`build_tables` lays out the paper's tables for all areas side by side with the paper's
own numbers (``resources/paper_tables.yaml``); :func:`render_tables` writes them as Markdown
(``tables.md``), :func:`render_table_html` one of them as an HTML page for the report.
"""

from __future__ import annotations

import html
import math
import re
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

from saropt.errors import InputError

#: summary keys that measure the run (time, memory), not its result: they go to
#: ``runtime.json`` so that one config gives a byte-identical ``summary.json``
RUNTIME_KEY = re.compile(r"(^seconds$|_seconds$|_peak_memory_mb$|^peak_memory_mb$)")
#: summary key of the tables an area could not measure, ``{table id: reason}``
#: (:func:`saropt.area_products.inputs_summary`: no LiDAR, no check points)
NOT_MEASURED_KEY = "not_measured"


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


@dataclass(frozen=True)
class Table:
    """One rendered table: ``id`` (the layout's, else a slug of the title), its title, the
    header cells and the rows of text cells (numbers already formatted)."""

    id: str
    title: str
    header: list[str]
    rows: list[list[str]]


def _slug(title: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", title.lower()).strip("_")


def build_tables(
    summaries: Mapping[str, Mapping[str, Any]],
    tables: list[Mapping[str, Any]],
    paper: Mapping[str, Any] | None = None,
    previous: Mapping[str, Any] | None = None,
) -> list[Table]:
    """The cells of every table: rows = figures, columns = areas (+ paper, + an earlier
    state of the project where ``previous`` gives one).

    ``tables`` is a list of ``{"title": str, "id": str (optional), "rows": [{"label": str,
    "key": dotted, "paper": key}]}`` where ``key`` may contain ``{cost}``, expanded over the
    costs found in the summaries. ``paper`` maps ``"<paper key>"`` to ``{area: value}``;
    ``previous`` has ``"label"`` (the column's name) and ``"values"``: ``{dotted summary key:
    {area: value}}``.
    """
    paper = paper or {}
    prev_label = (previous or {}).get("label")
    prev = (previous or {}).get("values") or {}
    areas = list(summaries)
    # the costs of the areas' accuracy and matching figures (an area without a LiDAR has
    # no accuracy figures but its costs were matched)
    costs = sorted({c for s in summaries.values() for section in ("accuracy", "matching")
                    for c, v in (lookup(s, section) or {}).items() if isinstance(v, Mapping)})
    out = []
    for table in tables:
        table_id = str(table.get("id") or _slug(table["title"]))
        # an area that could not measure this table (no LiDAR, no check points) says why
        reasons = {area: lookup(summaries[area], f"{NOT_MEASURED_KEY}.{table_id}")
                   for area in areas}
        header = ["figure"]
        for area in areas:
            header += [area, f"{area} (paper)"]
            if prev_label:
                header.append(f"{area} ({prev_label})")
        rows = []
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
                    reason = reasons[area]
                    cells.append(str(reason) if reason else _fmt(lookup(summaries[area], key)))
                    pval = (paper.get(pkey) or {}).get(area) if pkey else None
                    cells.append(_fmt(pval))
                    if prev_label:
                        cells.append(_fmt((prev.get(key) or {}).get(area)))
                rows.append(cells)
        out.append(Table(id=table_id, title=table["title"], header=header, rows=rows))
    return out


def not_measured_notes(summaries: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """One paragraph per area whose summary says a table was not measured (and why)."""
    out = []
    for area, summary in summaries.items():
        reasons = lookup(summary, NOT_MEASURED_KEY) or {}
        if reasons:
            listed = "; ".join(f"{tid}: {why}" for tid, why in sorted(reasons.items()))
            out.append(f"{area}: {listed}. Those cells say so; no figure is made up.")
    return out


def intro_paragraphs(previous: Mapping[str, Any] | None = None,
                     notes: list[str] | None = None) -> list[str]:
    """The paragraphs above the tables: where the values come from, the columns' meaning
    and the layout's ``notes``."""
    out = ["Values from `results/{area}/summary.json`; \"paper\" columns are the numbers "
           "Bagheri et al. (2018) report for their real TerraSAR-X / WorldView-2 data "
           "(— where the paper gives none for that row)."]
    prev_label = (previous or {}).get("label")
    if prev_label:
        out.append(f"\"{prev_label}\" columns are this project's own figures from before a "
                   "change of the study areas (— where none was recorded).")
    return out + [note.strip() for note in notes or []]


def markdown_cell(text: str) -> str:
    """A table cell for Markdown: ``|`` (as in ``max |residual|``) escaped, so it does not
    end the cell; newlines folded."""
    return " ".join(text.replace("\\", "\\\\").replace("|", "\\|").split())


def render_tables(
    summaries: Mapping[str, Mapping[str, Any]],
    tables: list[Mapping[str, Any]],
    paper: Mapping[str, Any] | None = None,
    previous: Mapping[str, Any] | None = None,
    notes: list[str] | None = None,
) -> str:
    """Markdown with one table per paper table (:func:`build_tables`), ``notes`` printed
    under the heading as paragraphs."""
    lines = ["# saropt: the paper's tables, per study area", ""]
    for paragraph in intro_paragraphs(previous, notes):
        lines += [paragraph, ""]
    for table in build_tables(summaries, tables, paper, previous):
        lines += [f"## {table.title}", ""]
        lines.append("| " + " | ".join(markdown_cell(c) for c in table.header) + " |")
        lines.append("|" + "---|" * len(table.header))
        for cells in table.rows:
            lines.append("| " + " | ".join(markdown_cell(c) for c in cells) + " |")
        lines.append("")
    return "\n".join(lines) + "\n"


#: the style of the HTML tables (shown in the Snakemake report's viewer)
TABLE_CSS = """
body { font-family: system-ui, sans-serif; margin: 1em; color: #222; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; }
th { background: #eee; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
p { max-width: 60em; font-size: 0.85em; color: #555; }
"""


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return text in ("—", "NaN")
    return True


def _table_html(table: Table) -> str:
    esc = html.escape
    head = "".join(f"<th>{esc(c)}</th>" for c in table.header)
    body = []
    for cells in table.rows:
        tds = [f"<th>{esc(cells[0])}</th>"] + [
            f'<td class="num">{esc(c)}</td>' if _is_number(c) else f"<td>{esc(c)}</td>"
            for c in cells[1:]]
        body.append("<tr>" + "".join(tds) + "</tr>")
    return (f"<h2>{esc(table.title)}</h2>\n<table>\n<thead><tr>{head}</tr></thead>\n<tbody>\n"
            + "\n".join(body) + "\n</tbody>\n</table>\n")


def render_page_html(title: str, tables: Iterable[Table], paragraphs: Iterable[str] = ()) -> str:
    """Tables as one standalone HTML page (UTF-8, inline style; every cell escaped, a row's
    first cell a row header), with ``paragraphs`` (plain text) under them."""
    esc = html.escape
    notes = "".join(f"<p>{esc(p)}</p>\n" for p in paragraphs)
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f"<title>{esc(title)}</title>\n<style>{TABLE_CSS}</style>\n</head>\n<body>\n"
            + "".join(_table_html(t) for t in tables) + f"{notes}</body>\n</html>\n")


def render_table_html(table: Table, paragraphs: Iterable[str] = ()) -> str:
    """One table as a standalone HTML page (:func:`render_page_html`)."""
    return render_page_html(table.title, [table], paragraphs)


#: the s2p comparison figures of the validation table: (header, key of the comparison)
S2P_COLUMNS = (("median dz [m]", "median_diff_m"), ("median |dz| [m]", "median_abs_diff_m"),
               ("NMAD [m]", "nmad_m"), ("valid cells", "cells_valid"),
               ("s2p valid cells", "cells_valid_reference"))


def _number(text: str) -> Any:
    try:
        return int(text)
    except ValueError:
        try:
            return float(text)
        except ValueError:
            return text


def validation_tables(sar_rows: Sequence[Mapping[str, Any]],
                      comparisons: Mapping[str, Mapping[str, Any]]) -> list[Table]:
    """The real-data validation (target ``validation``) as two tables.

    sar_rows : the rows of ``sar_rpc_real_orbits.csv`` (one per real orbit, ``case`` and its
        figures; CSV strings or numbers): a column per orbit, a row per figure.
    comparisons : case -> its ``comparison.json`` (``status`` ``compared``: ``images``,
        ``comparison`` and per secondary ``pairs``; ``data_absent``: ``message``): one row
        for our DSM of the case and, where the case has several secondaries, one per pair.
    """
    keys = [k for k in (sar_rows[0] if sar_rows else {}) if k != "case"]
    sar = Table(id="validation_sar_rpc", title="SAR RPCs fitted to real orbits",
                header=["figure"] + [str(r.get("case", "")) for r in sar_rows],
                rows=[[k] + [_fmt(_number(str(r.get(k, "")))) for r in sar_rows] for k in keys])
    rows = []
    for case, rep in comparisons.items():
        if rep.get("status") != "compared":
            rows.append([case, str(rep.get("status")), str(rep.get("message", ""))]
                        + ["—"] * len(S2P_COLUMNS))
            continue
        images = list(rep.get("images") or [])
        pairs = rep.get("pairs") or {}
        views = " + ".join(images) + (", all rays" if len(images) > 2 else "")
        entries = [(views, rep.get("comparison") or {})]
        if len(pairs) > 1:
            entries += [(f"{images[0]} + {name}", p.get("comparison") or {})
                        for name, p in pairs.items()]
        for label, comp in entries:
            rows.append([case, "compared", label] + [_fmt(comp.get(k)) for _, k in S2P_COLUMNS])
    s2p = Table(id="validation_s2p", title="s2p's Pleiades cases: our DSM against s2p's",
                header=["case", "status", "our DSM"] + [h for h, _ in S2P_COLUMNS], rows=rows)
    return [sar, s2p]
