"""Cost-volume construction: Census, MI and their weighted sum (paper Eq. 43).

A cost volume is (H, W, D) uint16 with D the hypothesis index. Costs are normalised: 0 is
a perfect match, `COST_SCALE` the worst; unrelated pixels cost about COST_SCALE / 2 with
either measure, so ``alpha * MI + (1 - alpha) * Census`` mixes comparable numbers.
Hypotheses whose match falls outside the other image or on its nodata cost `COST_SCALE`;
reference nodata pixels cost 0 everywhere (neutral for their neighbours' paths) and are
masked in the result.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from saropt.errors import InputError
from saropt.matching.census import popcount64
from saropt.matching.scale import COST_SCALE

#: the cost functions by name: the paper's (census, mi and their Eq. 43 mix) and the
#: structural descriptor's (:mod:`saropt.matching.structural`) alone and mixed with census
COSTS = ("census", "mi", "mi_census", "structural", "structural_census")


def cost_weights(cost: str, alpha: float, beta: float = 0.5) -> tuple[float, float, float]:
    """(weight of MI, of Census, of the structural cost) for a cost name, the alpha of
    Eq. 43 (MI in mi_census) and beta (the structural cost in structural_census: Eq. 43
    extended, ``beta * structural + (1 - beta) * census``)."""
    if cost not in COSTS:
        raise InputError(f"cost must be one of {COSTS}, got {cost!r}", field="cost")
    for name, v in (("alpha (weight of MI in Eq. 43)", alpha),
                    ("structural_weight (beta)", beta)):
        if not (0.0 <= float(v) <= 1.0):
            raise InputError(f"{name} must lie in [0, 1], got {v}", field=name.split()[0])
    alpha, beta = float(alpha), float(beta)
    return {"census": (0.0, 1.0, 0.0), "mi": (1.0, 0.0, 0.0),
            "mi_census": (alpha, 1.0 - alpha, 0.0), "structural": (0.0, 0.0, 1.0),
            "structural_census": (0.0, 1.0 - beta, beta)}[cost]


def check_cost(cost: str, alpha: float, beta: float = 0.5) -> tuple[float, float]:
    """(weight of MI, weight of Census) for a cost name (see :func:`cost_weights`)."""
    return cost_weights(cost, alpha, beta)[:2]


#: fixed-point shift of the Hamming-to-cost multiplier (lut[h] = (h * mul + 2^15) >> 16)
LUT_SHIFT = 16
LUT_ROUND = 1 << (LUT_SHIFT - 1)


@njit(cache=True)
def _lut_multiplier(lut):
    """Multiplier m with lut[h] == (h * m + 2^15) >> 16 for every h, or 0 if none is
    found (the table is then looked up)."""
    nbits = lut.size - 1
    if nbits < 1:
        return np.int64(0)
    m = np.int64(np.round(np.float64(lut[nbits]) * (1 << LUT_SHIFT) / nbits))
    for hh in range(nbits + 1):
        if ((np.int64(hh) * m + LUT_ROUND) >> LUT_SHIFT) != lut[hh]:
            return np.int64(0)
    return m


@njit(inline="always")
def _census_costs(o, a, crr, mul):
    """o[i] = normalised Hamming cost of a against crr[i] (vectorises: no look-up, no
    negative index)."""
    for i in range(o.size):
        o[i] = np.uint16((np.int64(popcount64(a ^ crr[i])) * mul + LUT_ROUND) >> LUT_SHIFT)


@njit(parallel=True, cache=True)
def rectified_cost_volume(cl, cr, bl, br, valid_l, valid_r, min_disp, ndisp,
                          lut, table, w_mi, w_census, out):
    """Fill ``out[r, c, k]`` for left (r, c) against right (r, c - min_disp - k).

    cl, cr : (H, W) uint64 census codes; bl, br : (H, W) uint16 MI bins (any when w_mi = 0).
    lut : Hamming distance -> normalised uint16; table : (nbins, nbins) uint16 MI cost.
    w_mi, w_census : float weights (Eq. 43), summing to 1.
    """
    h, w = cl.shape
    invalid = np.uint16(COST_SCALE)
    use_mi = w_mi > 0.0
    use_cen = w_census > 0.0
    mul = _lut_multiplier(lut)
    for r in prange(h):
        crr = cr[r, ::-1].copy()                 # cr[r, base - k] = crr[w - 1 - base + k]
        for c in range(w):
            k0 = max(0, c - min_disp - (w - 1))
            k1 = min(ndisp, c - min_disp + 1)
            o = out[r, c]
            for k in range(0, min(k0, ndisp)):
                o[k] = invalid
            for k in range(max(k1, 0), ndisp):
                o[k] = invalid
            base = c - min_disp
            if use_cen and not use_mi and mul > 0:
                if k1 > k0:                      # no table look-up, 0-based slices:
                    _census_costs(o[k0:k1], cl[r, c], crr[w - 1 - base + k0:], mul)
            elif use_cen and not use_mi:
                a = cl[r, c]
                for k in range(k0, k1):
                    o[k] = lut[popcount64(a ^ cr[r, base - k])]
            elif use_mi and not use_cen:
                row = table[bl[r, c]]
                for k in range(k0, k1):
                    o[k] = row[br[r, base - k]]
            else:
                a = cl[r, c]
                row = table[bl[r, c]]
                for k in range(k0, k1):
                    v = w_mi * row[br[r, base - k]] + w_census * lut[popcount64(a ^ cr[r, base - k])]
                    o[k] = np.uint16(v + 0.5)
        for cc in range(w):
            if not valid_r[r, cc]:
                for k in range(ndisp):
                    c = cc + min_disp + k
                    if c >= 0 and c < w:
                        out[r, c, k] = invalid
        for c in range(w):
            if not valid_l[r, c]:
                for k in range(ndisp):
                    out[r, c, k] = 0


@njit(parallel=True, cache=True)
def apply_band(cost, lo, hi):
    """Restrict each pixel to hypotheses lo[r, c] <= k <= hi[r, c] (hierarchical search
    range): costs outside the band become COST_SCALE, in place."""
    h, w, nd = cost.shape
    for r in prange(h):
        for c in range(w):
            a = max(lo[r, c], 0)
            b = min(hi[r, c], nd - 1)
            for k in range(0, min(a, nd)):
                cost[r, c, k] = COST_SCALE
            for k in range(max(b + 1, 0), nd):
                cost[r, c, k] = COST_SCALE
