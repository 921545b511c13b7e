"""Multimodal similarity of SAR and optical patches (automatic tie points, :mod:`saropt.adjustment.tiepoints.match`).

- a gradient-orientation descriptor (absolute projections of the gradient on ``N_ORIENT``
  directions, spatially smoothed, normalised per pixel; insensitive to the contrast
  reversals between SAR and optical, like CFOG / HOPC), compared by normalised correlation;
- Mutual Information of the intensities;
- census: the Hamming distance of census codes (the matcher's own cost, :mod:`saropt.matching.census`);
- structural: the matcher's CFOG descriptor (ROEWA on the SAR, derivative of Gaussian on the
  optical; :mod:`saropt.matching.structural`), scored by the mean per-pixel correlation r
  of the descriptors over the template.

Every ``*_map`` function scores a template at every offset in a larger image;
:func:`sar_features` and :func:`optical_features` turn the images into what they compare.
"""

from __future__ import annotations

import cv2
import numpy as np

#: orientation channels of the descriptor [-] (20 deg apart over 0-180 deg)
N_ORIENT = 9
#: Gaussian smoothing of the descriptor channels [px]
DESCRIPTOR_SIGMA_PX = 2.0
#: bins of the Mutual Information histogram [-]
MI_BINS = 16
#: reach of each similarity's SAR features [px]: a feature pixel depends on the image this
#: far around it (census (7, 9): 4; orientation: Sobel 1 + DESCRIPTOR_SIGMA_PX's 17-tap
#: OpenCV kernel 8; mi: none)
#: structural: ROEWA's exponential half-window (4 alpha = 8) + the channels' Gaussian (4 sigma = 8)
FEATURE_REACH_PX = {"census": 4, "orientation": 9, "mi": 0, "structural": 16}


def orientation_descriptor(image, *, log_amplitude: bool = False,
                           sigma_px: float = DESCRIPTOR_SIGMA_PX) -> np.ndarray:
    """Dense gradient-orientation descriptor, (rows, cols, N_ORIENT) float32.

    Channel j holds |gx cos(t_j) + gy sin(t_j)| (t_j = j * 180 / N_ORIENT deg), so a contrast
    reversal (bright roof in SAR, dark in optical) gives the same descriptor; channels are
    Gaussian-smoothed and normalised to unit length per pixel.
    """
    img = np.nan_to_num(np.asarray(image, np.float64))
    if log_amplitude:
        img = np.log1p(np.maximum(img, 0.0))
    img = img.astype(np.float32)
    gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3)
    th = np.arange(N_ORIENT) * np.pi / N_ORIENT
    d = np.abs(gx[..., None] * np.cos(th) + gy[..., None] * np.sin(th)).astype(np.float32)
    for j in range(N_ORIENT):
        d[..., j] = cv2.GaussianBlur(d[..., j], (0, 0), sigma_px)
    norm = np.sqrt(np.sum(d**2, axis=-1, keepdims=True))
    return d / np.maximum(norm, 1e-12)


def mutual_information(a, b, bins: int = MI_BINS) -> float:
    """Mutual information [bits] of two equally shaped arrays, equal-count quantisation."""
    def quant(x):
        x = np.ravel(x)
        edges = np.quantile(x, np.linspace(0, 1, bins + 1)[1:-1])
        return np.searchsorted(edges, x)
    qa, qb = quant(a), quant(b)
    joint = np.bincount(qa * bins + qb, minlength=bins * bins).reshape(bins, bins)
    p = joint / joint.sum()
    pa, pb = p.sum(1, keepdims=True), p.sum(0, keepdims=True)
    nz = p > 0
    return float(np.sum(p[nz] * np.log2(p[nz] / (pa @ pb)[nz])))


def ncc_map(image, templ):
    """Normalised cross-correlation of a multi-channel template at every offset.

    image : (H, W, C); templ : (h, w, C). Returns (H - h + 1, W - w + 1): the correlation
    of the mean-free stacked vectors (means per channel), in [-1, 1].
    """
    image = np.ascontiguousarray(image, np.float32)
    t = np.asarray(templ, np.float64)
    t = t - t.mean(axis=(0, 1))
    num = cv2.matchTemplate(image, t.astype(np.float32), cv2.TM_CCORR).astype(np.float64)
    th, tw = t.shape[:2]

    def window_sum(a):  # sums over every th x tw window, by an integral image
        c = np.zeros((a.shape[0] + 1, a.shape[1] + 1) + a.shape[2:])
        c[1:, 1:] = a.cumsum(0).cumsum(1)
        return c[th:, tw:] - c[:-th, tw:] - c[th:, :-tw] + c[:-th, :-tw]

    img = image.astype(np.float64)
    s1 = window_sum(img)
    s2 = window_sum(img**2)
    n = th * tw
    var = np.maximum((s2 - s1**2 / n).sum(axis=-1), 0.0)
    return num / np.maximum(np.sqrt(var) * np.sqrt(np.sum(t**2)), 1e-12)


def structural_map(image, templ):
    """Mean per-pixel correlation of structural descriptors at every offset.

    image : (H, W, C); templ : (h, w, C), each pixel's vector zero-mean with unit norm
    (:func:`saropt.matching.structural.structural_descriptor`). Returns (H - h + 1, W - w + 1),
    the mean over the template of the dot products, in [-1, 1] (1 - 2 x the matcher's cost).
    """
    image = np.ascontiguousarray(image, np.float32)
    t = np.ascontiguousarray(templ, np.float32)
    num = cv2.matchTemplate(image, t, cv2.TM_CCORR).astype(np.float64)
    return num / float(t.shape[0] * t.shape[1])


def _quantize(x, bins: int = MI_BINS):
    """Equal-count quantisation of an array into ``bins`` levels (NaN-free input)."""
    edges = np.quantile(x, np.linspace(0, 1, bins + 1)[1:-1])
    return np.searchsorted(edges, x)


def mi_map(image, templ, bins: int = MI_BINS):
    """Mutual information [bits] of a 2-D template at every offset in a 2-D image.

    Both are quantised once (equal-count levels over the whole template / image); the
    joint histograms of all offsets come from one ``bincount``.
    """
    th, tw = templ.shape
    qt = _quantize(np.ravel(templ), bins).reshape(th, tw)
    qi = _quantize(np.ravel(image), bins).reshape(image.shape)
    win = np.lib.stride_tricks.sliding_window_view(qi, (th, tw))
    oh, ow = win.shape[:2]
    idx = (np.arange(oh * ow).reshape(oh, ow, 1, 1) * bins * bins + qt * bins + win)
    joint = np.bincount(idx.ravel(), minlength=oh * ow * bins * bins)
    p = joint.reshape(oh, ow, bins, bins) / float(th * tw)
    pa = p.sum(axis=3, keepdims=True)
    pb = p.sum(axis=2, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(p > 0, p * np.log2(p / (pa * pb)), 0.0)
    return terms.sum(axis=(2, 3))


# ------------------------------------------------------------------------- census
#: census window of the tie-point similarity (rows, cols) [px]: the matcher's default
CENSUS_WINDOW = (7, 9)


def census_codes(image, window=CENSUS_WINDOW) -> np.ndarray:
    """Census codes (uint64, (H, W)) of an image; NaN compares as false.

    Census compares each pixel with its neighbours only, so it is unchanged by any monotonic
    radiometric mapping: the SAR log amplitude and the optical intensity need no common scale.
    """
    from saropt.matching.census import census_transform

    return census_transform(np.asarray(image, np.float32), window)


def _popcount(x: np.ndarray) -> np.ndarray:
    """Set bits of every element of a uint64 array."""
    if hasattr(np, "bitwise_count"):  # numpy >= 2.0
        return np.bitwise_count(x)
    return np.unpackbits(x.view(np.uint8).reshape(*x.shape, 8), axis=-1).sum(-1)


def census_map(image_codes, templ_codes, window=CENSUS_WINDOW, weight=None) -> np.ndarray:
    """Census similarity of a template at every offset in an image, in [-1, 1].

    image_codes : (H, W) uint64; templ_codes : (h, w) uint64 (from :func:`census_codes`
    with the same ``window``); weight : optional (h, w) >= 0 weight of each template pixel
    (e.g. 0 where the template's pixels do not lie on the plane its mapping assumes).
    Returns (H - h + 1, W - w + 1): 1 - 2 * (weighted) mean Hamming distance / bits per code,
    so identical codes give 1 and unrelated images about 0.
    """
    nbits = int(window[0]) * int(window[1]) - 1
    t = np.ascontiguousarray(templ_codes, np.uint64)
    win = np.lib.stride_tricks.sliding_window_view(np.asarray(image_codes, np.uint64), t.shape)
    pc = _popcount(win ^ t)
    if weight is None:
        ham = pc.sum(axis=(2, 3), dtype=np.int64) / float(t.size)
    else:
        wt = np.asarray(weight, np.float64)
        ham = np.tensordot(pc.astype(np.float32), wt.astype(np.float32), axes=2) / max(wt.sum(), 1e-12)
    return 1.0 - 2.0 * ham / float(nbits)


# ------------------------------------------------------------------------- features
def smooth_log_amplitude(image, sigma_px: float, *, floor: float | None = None) -> np.ndarray:
    """Gaussian smoothing of the SAR log amplitude [sigma in px] (multi-looking for the
    template similarity: single-look speckle dominates a 41 x 41 px MI histogram).

    Zero, negative and NaN pixels take ``floor``, by default the image's smallest positive
    pixel (1.0 when none); a window of a larger image passes the whole image's.
    """
    a = np.asarray(image, np.float32)
    if sigma_px <= 0:
        return a
    pos = a > 0
    if floor is None:
        floor = float(a[pos].min()) if pos.any() else 1.0
    la = np.log(np.where(pos, a, floor))
    return np.exp(cv2.GaussianBlur(la, (0, 0), float(sigma_px))).astype(np.float32)


def sar_features(sar_image, similarity: str) -> np.ndarray:
    """The SAR image as the similarity compares it: descriptor, log amplitude or census codes."""
    if similarity == "orientation":
        return orientation_descriptor(sar_image, log_amplitude=True)
    if similarity == "structural":
        from saropt.matching.structural import structural_descriptor

        return structural_descriptor(np.nan_to_num(np.asarray(sar_image, np.float32)),
                                     gradient="roewa")
    la = np.log1p(np.maximum(np.nan_to_num(np.asarray(sar_image, float)), 0))
    return census_codes(la) if similarity == "census" else la


def optical_features(patch, similarity: str) -> np.ndarray:
    """A resampled optical patch as the similarity compares it (same margins as the SAR)."""
    if similarity == "orientation":
        return orientation_descriptor(patch)
    if similarity == "structural":
        from saropt.matching.structural import structural_descriptor

        return structural_descriptor(np.nan_to_num(np.asarray(patch, np.float32)), gradient="dog")
    return census_codes(patch) if similarity == "census" else patch
