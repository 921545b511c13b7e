"""Tables 5 and 6 figures from values read in chunks, equal bit for bit to numpy's whole-array
``mean``, ``std``, ``sqrt(mean(v * v))`` and ``quantile``
(:func:`saropt.evaluation.api.distance_quantiles`, :func:`saropt.evaluation.api.axis_statistics`).

The evaluation's per-point results stay on disk; its figures are computed from
:class:`~saropt.streaming.readers.ChunkedValues` sources by the streaming layer's exact chunked
statistics (:mod:`saropt.streaming.stats`: numpy's pairwise sums, exact order statistics).
"""

from __future__ import annotations

from saropt.errors import InputError
from saropt.streaming.readers import ArrayValues as ArrayValues  # re-exported (tests)
from saropt.streaming.readers import ChunkedValues
from saropt.streaming.stats import CHUNK_VALUES, mean, order_statistics, quantiles, rmse, std

__all__ = ["ArrayValues", "CHUNK_VALUES", "QUANTILES", "axis_figures", "distance_figures",
           "mean", "order_statistics", "quantiles", "rmse", "std"]

#: quantiles of |d| in Table 6 [-] (saropt.evaluation.api.QUANTILES)
QUANTILES = (0.25, 0.50, 0.75)


def distance_figures(abs_distance: ChunkedValues, chunk: int = CHUNK_VALUES) -> dict:
    """:func:`saropt.evaluation.api.distance_quantiles` of finite |d| values [m], bit for bit."""
    if abs_distance.size == 0:
        raise InputError("no finite distance: nothing to summarise", field="distance")
    q25, q50, q75 = quantiles(abs_distance, QUANTILES, chunk)
    return {"q25": q25, "q50": q50, "q75": q75, "mean": float(mean(abs_distance, chunk)),
            "points": int(abs_distance.size)}


def axis_figures(components: tuple[ChunkedValues, ChunkedValues, ChunkedValues],
                 chunk: int = CHUNK_VALUES) -> dict[str, dict[str, float]]:
    """:func:`saropt.evaluation.api.axis_statistics` of the X, Y, Z components [m], bit for bit."""
    if len(components) != 3 or components[0].size == 0:
        raise InputError("expected non-empty X, Y and Z components", field="components")
    return {axis: {"mean": float(mean(c, chunk)), "std": float(std(c, chunk)),
                   "rmse": float(rmse(c, chunk))} for axis, c in zip("xyz", components)}
