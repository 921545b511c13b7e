"""The synthetic pair as a perfect matcher would see it, and how hard it is.

:func:`optical_in_sar` resamples the (preprocessed) optical image into the (preprocessed)
SAR geometry through the truth DSM: for every SAR pixel the range-Doppler locus (the
pixel's localization as the height runs from the top of the scene to its bottom; a straight
segment to within a centimetre over the scene's height span) is marched down through the
DSM, counting every crossing into the surface (more than one: layover, several scatterers
at the same range). The pixel's point is the highest crossing the SAR sees (one in radar
shadow is skipped for the next one down the locus); it is projected into the optical image
with the true (bias-corrected) optical model. A pixel counts as seen by both when that point
is also not hidden from the optical camera (both tested by a march towards each sensor).

:func:`pair_statistics` gives the global correlation and the mutual information (32 bins)
of the pair over that mask, the numbers the issue compares with real urban SAR-optical
pairs (0.09-0.25 and 0.05-0.16 bits).
"""

from __future__ import annotations

import logging

import numpy as np


log = logging.getLogger(__name__)

#: bins of the mutual information histogram (per image) [-]
MI_BINS = 32
#: percentiles clipping each image before binning [%]
MI_CLIP_PERCENT = (0.5, 99.5)
def mutual_information_bits(a, b, bins: int = MI_BINS) -> float:
    """Mutual information [bits] of two samples, equal-width bins between the
    MI_CLIP_PERCENT percentiles of each."""
    a = np.asarray(a, float).ravel()
    b = np.asarray(b, float).ravel()
    la, ha = np.percentile(a, MI_CLIP_PERCENT)
    lb, hb = np.percentile(b, MI_CLIP_PERCENT)
    joint, _, _ = np.histogram2d(np.clip(a, la, ha), np.clip(b, lb, hb), bins=bins,
                                 range=[[la, ha + 1e-12], [lb, hb + 1e-12]])
    p = joint / joint.sum()
    pa = p.sum(1, keepdims=True)
    pb = p.sum(0, keepdims=True)
    nz = p > 0
    return float(np.sum(p[nz] * np.log2(p[nz] / (pa @ pb)[nz])))


def pair_statistics(sar, optical_in_sar_img, mask) -> dict:
    """Correlation and MI of SAR amplitude vs optical grey value over ``mask``."""
    m = (mask > 0) & np.isfinite(optical_in_sar_img) & np.isfinite(sar)
    # the selected pixels only in float64 (not whole-image float64 copies first)
    a = np.asarray(sar)[m].astype(float)
    b = np.asarray(optical_in_sar_img)[m].astype(float)
    if a.size < 100:
        return {"pixels": int(a.size), "correlation": None, "mutual_information_bits": None}
    return {"pixels": int(a.size), "correlation": float(np.corrcoef(a, b)[0, 1]),
            "mutual_information_bits": mutual_information_bits(a, b), "mi_bins": MI_BINS}
