"""Summary fragment of a tiled match, from the merged rasters and the tiles' fragments.

* The figures of the height map (valid share, truth errors: ``height_map_summary``) are
  computed again on the merged height / valid rasters, as match.py computes them on its own.
* Figures of the tiles' own runs are combined where the combination is a measured number:
  ``seconds`` (job time, summed), ``grid_max_error_px`` (largest of the tiles' largest).
* ``oracle`` (the oracle rates of :func:`saropt.matching.hierarchy.winner_near_truth`):
  the rates weighted by each tile's pixels with a truth height, over the tiles' outer
  windows (an overlap pixel counts in each tile that holds it).
* Figures every tile reports alike (height_source, ...) are kept as they are.
* Anything else that differs between tiles (the height step each tile chose from its own
  parallax, its grid's 99th percentile, ...) is not averaged into a number nobody
  measured: it is reported as ``{key}_tiles: [min, max]`` and listed in ``tiles.not_merged``.
"""

from __future__ import annotations

import logging

import numpy as np

log = logging.getLogger("merge_match_tiles")

#: per-tile figures combined by a reduction that is itself a measurement
REDUCE = {"seconds": lambda v: round(float(np.sum(v)), 2), "grid_max_error_px": lambda v: float(np.max(v))}


def merge_tile_summaries(parts, cost: str, recomputed: dict) -> dict:
    """One ``{"matching": {cost: {...}}}`` fragment.

    Parameters
    ----------
    parts : the tiles' fragments ``{"matching": {cost: {...}}}``.
    cost : the cost function name.
    recomputed : figures computed on the merged outputs (they win over the tiles').
    """
    tiles = [p["matching"][cost] for p in parts]
    keys = list(dict.fromkeys(k for t in tiles for k in t))
    out: dict = {}
    not_merged = []
    for key in keys:
        if key in recomputed:
            continue
        if key == "oracle":
            out[key] = merge_oracles([t.get(key) for t in tiles])
            continue
        values = [t.get(key) for t in tiles]
        if key in REDUCE and all(isinstance(v, (int, float)) for v in values):
            out[key] = REDUCE[key](values)
        elif all(v == values[0] for v in values):
            out[key] = values[0]
        elif all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            out[f"{key}_tiles"] = [min(values), max(values)]
            not_merged.append(key)
        else:
            not_merged.append(key)
    out.update(recomputed)
    if not_merged:
        log.info("per-tile figures reported as [min, max] over tiles: %s", not_merged)
    out["tiles"] = {"not_merged": not_merged}
    return {"matching": {cost: out}}


def merge_oracles(parts) -> dict | None:
    """Pixel-weighted oracle rates of the tiles (None where no tile has them)."""
    parts = [p for p in parts if p]
    n = sum(p["pixels_with_truth"] for p in parts)
    if not parts or n == 0:
        return None
    out = {k: parts[0][k] for k in ("tolerance_hypotheses",)}
    out["pixels_with_truth"] = int(n)
    for k in ("chance", "raw_cost", "filtered_cost", "aggregated_cost"):
        out[k] = float(sum(p[k] * p["pixels_with_truth"] for p in parts) / n)
    return out
