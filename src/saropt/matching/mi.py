"""Mutual-information matching cost (Hirschmueller 2008, section 3.1.2, Eq. 3-10).

Intensities are quantised into ``nbins`` bins (8-bit input keeps its grey levels when
nbins is 256; 16-bit and float input are scaled linearly between robust percentiles). From
the pixel correspondences of a previous disparity (or hypothesis) map the joint histogram
P of (reference bin i, matched bin k) is accumulated; with a Gaussian Parzen window g

    h_12(i, k) = -log(P(i, k) * g) * g,   h_1(i) = -log(P_1(i) * g) * g,   same for h_2

(the 1/n factor of the paper is dropped: the table is normalised below), and
mi(i, k) = h_1(i) + h_2(k) - h_12(i, k); the matching cost is C = -mi (Eq. 10).

Normalisation (for alpha*MI + (1-alpha)*Census, paper Eq. 43): the table is mapped
linearly so that the expected cost of the histogram's own correspondences
(sum P(i, k) C(i, k)) becomes 0 and the expected cost of two unrelated pixels
(sum P_1(i) P_2(k) C(i, k)) half the cost scale, then clipped to [0, scale]. Census has
the same scale (unrelated pixels differ in about half their bits), so both costs are
comparable. The table minimum is not used: it sits in rare bins and would squeeze the
useful range.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter, gaussian_filter1d

from saropt.errors import InputError

#: default number of intensity bins
DEFAULT_BINS = 256
#: Parzen window standard deviation [bins]; with truncate 3 it is the paper's 7 x 7 kernel
PARZEN_SIGMA_BINS = 1.0
#: robust percentiles [%] mapped to the first and last bin for 16-bit and float input
QUANTISE_PERCENTILES = (0.5, 99.5)
#: floor on smoothed probabilities before the logarithm (avoids log 0)
PROB_FLOOR = 1e-12


def quantisation(image: np.ndarray, valid: np.ndarray, nbins: int = DEFAULT_BINS):
    """(offset, scale) so that bin = clip(round((v - offset) * scale), 0, nbins - 1)."""
    if image.dtype == np.uint8 and nbins == 256:
        return 0.0, 1.0
    vals = np.asarray(image, np.float64)[valid & np.isfinite(image)]
    if vals.size == 0:
        return 0.0, 1.0
    lo, hi = np.percentile(vals, QUANTISE_PERCENTILES)
    if hi <= lo:
        return float(lo), 1.0
    return float(lo), float((nbins - 1) / (hi - lo))


def quantise(image: np.ndarray, offset: float, scale: float, nbins: int = DEFAULT_BINS):
    """Image to (H, W) uint16 bins in [0, nbins); NaN goes to bin 0 (mask it separately)."""
    v = np.rint((np.nan_to_num(np.asarray(image, np.float64)) - offset) * scale)
    return np.clip(v, 0, nbins - 1).astype(np.uint16)


def joint_histogram(bins_ref: np.ndarray, bins_match: np.ndarray, valid: np.ndarray,
                    nbins: int = DEFAULT_BINS) -> np.ndarray:
    """Counts of (reference bin, matched bin) over the valid correspondences.

    bins_ref, bins_match : same-shape integer bins; valid : bool of that shape.
    Returns (nbins, nbins) float64, axis 0 the reference bin.
    """
    a = bins_ref[valid].astype(np.int64)
    b = bins_match[valid].astype(np.int64)
    return np.bincount(a * nbins + b, minlength=nbins * nbins).astype(np.float64).reshape(
        nbins, nbins)


def mi_cost_table(hist: np.ndarray, *, sigma: float = PARZEN_SIGMA_BINS) -> np.ndarray:
    """Matching cost C = -mi(i, k) of every bin pair (Hirschmueller 2008, Eq. 5-10).

    hist : (nbins, nbins) joint histogram counts (axis 0 reference).
    sigma : Parzen window [bins]; 0 switches the smoothing off.
    Returns (nbins, nbins) float64 cost, lower is better (not normalised).
    """
    n = hist.sum()
    if n <= 0:
        raise InputError("mutual information needs at least one valid correspondence; "
                         "the joint histogram is empty (all-nodata tile?)", field="hist")
    p = hist / n
    if sigma > 0:
        g2 = lambda a, mode: gaussian_filter(a, sigma, mode=mode)  # noqa: E731
        g1 = lambda a, mode: gaussian_filter1d(a, sigma, mode=mode)  # noqa: E731
    else:
        g2 = g1 = lambda a, mode: a  # noqa: E731
    p12 = np.maximum(g2(p, "constant"), PROB_FLOOR)
    h12 = g2(-np.log(p12), "nearest")
    p1 = np.maximum(g1(p.sum(axis=1), "constant"), PROB_FLOOR)
    p2 = np.maximum(g1(p.sum(axis=0), "constant"), PROB_FLOOR)
    h1 = g1(-np.log(p1), "nearest")
    h2 = g1(-np.log(p2), "nearest")
    mi = h1[:, None] + h2[None, :] - h12
    return -mi


def normalise_mi_table(cost: np.ndarray, hist: np.ndarray, scale: int) -> np.ndarray:
    """MI cost table to uint16 on [0, scale]: correspondences' mean cost 0, unrelated-pair
    mean cost scale/2 (see module docstring)."""
    p = hist / hist.sum()
    m1 = p.sum(axis=1)
    m2 = p.sum(axis=0)
    c_rand = float(m1 @ cost @ m2)
    c_min = float((p * cost).sum())
    unit = c_rand - c_min
    if not unit > 0:
        unit = 1.0
    out = np.clip(0.5 * (cost - c_min) / unit, 0.0, 1.0) * scale
    return np.rint(out).astype(np.uint16)
