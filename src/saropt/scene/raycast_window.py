"""The ray kernels of :mod:`saropt.scene.raycast` on a window of the DSM.

A caller that holds only the block ``full[oi:oi + h, oj:oj + w]`` of a (rows, cols) DSM (and
of its :func:`~saropt.scene.raycast.local_max_map`) passes the block, its offset (oi, oj) and
the full grid's (rows, cols). Every coordinate stays in the full grid's frame; only the
array reads subtract the offset. The kernels live in :mod:`saropt.scene.raycast`, whose
whole-grid kernels are the same code at offset 0, so, as long as a ray reads nothing outside
the block (the caller sizes the block for that, :func:`march_reach_cells`), the results are
those of the whole grid bit for bit (tests/scene/test_strips.py).
"""

from __future__ import annotations

import numpy as np

from saropt.scene.raycast import (  # noqa: F401  (the block kernels, re-exported)
    SKIP_RADIUS_FAR_CELLS,
    wnear,
    wbilinear,
    wfirst_hit,
    woccluded,
)

#: cells a local-maximum map must extend beyond the cells read, for its values there to be
#: those of the whole grid's map (its dilation radius, :func:`~saropt.scene.raycast.local_max_map`)
ZMAX_MARGIN_CELLS = SKIP_RADIUS_FAR_CELLS + 2


def march_reach_cells(march, z_span_m: float) -> float:
    """Horizontal reach [cells] of an :func:`~saropt.scene.raycast.occluded` march that
    starts at most ``z_span_m`` below the top of the scene: every position it reads lies
    within this distance of its start (it stops once above the top).

    march : (di, dj, rise) per step (:func:`~saropt.scene.raycast.march_direction`).
    Returns inf for a march that does not rise.
    """
    di, dj, rise = (float(x) for x in march)
    if not rise > 0.0:
        return float("inf")
    return float(np.hypot(di, dj) * (z_span_m / rise + 1.0))
