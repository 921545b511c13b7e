"""Is a synthetic pair as hard as a real one? Targets and their check.

A figure measured on a synthetic study area predicts what a user gets only if the pair is
as hard to match as a real pair. Four figures say how hard, each measured over the pixels
both sensors see, on the preprocessed SAR against the optical image resampled into the
SAR geometry through the truth DSM (perfect geometry):

- global correlation and mutual information (32 bins) of the grey values
  (:func:`saropt.scene.truth.pair_statistics`): real co-registered urban pairs give
  0.09-0.25 and 0.05-0.16 bits;
- window matchability with census and with MI (:mod:`saropt.matchability`): the share of
  48 px windows whose best offset in +-8 px lands within 1 px of the truth. Real urban
  pairs measured with the same code (``tools/benchmarks/real_pair_matchability.py``: six
  Sentinel-1 / Sentinel-2 pairs and the SpaceNet 6 Capella / WorldView-2 pair) give
  census 0.00-0.29 and MI 0.11-0.71 on whole images; a synthetic pair must not be easier
  than census 0.35 and MI 0.60.

The targets are upper and lower bounds of the real band; a scene is never tuned toward a
figure (one set of renderer laws serves every area), it is checked against them.
"""

from __future__ import annotations

#: (low, high) bounds of each figure for a pair as hard as real urban ones; None: unbounded
TARGETS = {
    "correlation": (0.09, 0.25),
    "mutual_information_bits": (0.05, 0.16),
    "census_matchability": (None, 0.35),
    "mi_matchability": (None, 0.60),
}
#: what real co-registered urban pairs gave with the same code (whole images) [-]
REAL_PAIRS_MEASURED = {
    "census_matchability": (0.00, 0.29),
    "mi_matchability": (0.11, 0.71),
    "source": "tools/benchmarks/real_pair_matchability.py: six Sentinel-1 / -2 urban pairs "
              "(s1s2_volkov) and the SpaceNet 6 Capella / WorldView-2 pair",
}


def check_realism(stats: dict) -> dict:
    """{figure: {"value", "target", "in_band"}} for each figure of :data:`TARGETS` in
    ``stats``, and ``"all_in_band"``. A missing or None figure is not in band."""
    out: dict = {}
    for key, (lo, hi) in TARGETS.items():
        v = stats.get(key)
        ok = v is not None and (lo is None or v >= lo) and (hi is None or v <= hi)
        out[key] = {"value": v, "target": [lo, hi], "in_band": bool(ok)}
    out["all_in_band"] = all(out[k]["in_band"] for k in TARGETS)
    return out
