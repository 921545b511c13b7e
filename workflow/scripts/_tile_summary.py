"""Summary fragment of a tiled match: the merge of the per-tile fragments.

Figures every tile reports alike (parameters, units) are kept as they are; figures that
differ between tiles are recomputed from the merged rasters where a recipe is known
(:data:`RECOMPUTE`), and otherwise left out with a warning (never averaged into a number
nobody measured); their names are listed under ``tiles.not_merged``.
"""

from __future__ import annotations

import logging

log = logging.getLogger("merge_match_tiles")

#: summary leaves recomputed from the merged outputs: dotted key -> f(snakemake) -> value
RECOMPUTE: dict = {}


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict) and v:
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


def _set(d, dotted, value):
    keys = dotted.split(".")
    for k in keys[:-1]:
        d = d.setdefault(k, {})
    d[keys[-1]] = value


def merge_tile_summaries(parts, tiles, *, snakemake):
    """One ``{"matching": {cost: {...}}}`` fragment from the tiles' fragments."""
    flat = [_flatten(p) for p in parts]
    keys = sorted(set().union(*flat)) if flat else []
    out: dict = {}
    not_merged = []
    for key in keys:
        values = [f.get(key) for f in flat]
        if key in RECOMPUTE:
            _set(out, key, RECOMPUTE[key](snakemake))
        elif all(v == values[0] for v in values):
            _set(out, key, values[0])
        else:
            not_merged.append(key)
    if not_merged:
        log.warning("summary figures that differ between tiles and have no merge recipe (left out): %s",
                    not_merged)
    cost = snakemake.wildcards.cost
    out.setdefault("matching", {}).setdefault(cost, {})
    if not_merged:
        out["matching"][cost].setdefault("tiles", {})["not_merged"] = not_merged
    return out
