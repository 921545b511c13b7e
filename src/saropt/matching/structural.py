"""A dense structural descriptor for SAR-optical matching, and its matching cost.

The paper's closing problem (Bagheri et al. 2018, 4.2): "a similarity measure specifically
designed for SAR-optical matching is required". The SAR-optical registration literature
answers it with dense descriptors of oriented gradients that survive the non-linear
radiometric relation and speckle. This module implements **CFOG**, the channel features of
orientated gradients of Ye, Bruzzone, Shan, Bovolo and Zhu, "Fast and robust matching for
multimodal remote sensing image registration", IEEE TGRS 57(11), 2019, with the SAR-specific
gradient of HOPC / AWOG-style methods:

1. **Gradient.** SAR: ROEWA, the ratio of exponentially weighted averages (Fjortoft, Lopes,
   Marinoni, Castanie, IEEE TGRS 36(3), 1998): along each axis, the log ratio of the
   exponentially weighted mean intensity on one side of the pixel to the other side
   (weights exp(-|k| / alpha), the pixel itself excluded; across the axis, the two-sided
   exponential mean), which is the gradient of log intensity that multiplicative speckle does
   not defeat. Optical: a derivative of Gaussian (sigma ``dog_sigma_px``) of the grey value.
2. **Channels.** For ``n_orient`` orientations theta_i = i pi / n_orient in [0, pi), the
   channel is ``|gx cos(theta_i) + gy sin(theta_i)|`` (CFOG's oriented gradient, with the
   absolute value instead of the positive part: the sign of orientation is folded, so a
   contrast reversal between the sensors, an edge dark-to-bright in one image and
   bright-to-dark in the other, does not change the descriptor).
3. **Smoothing.** A Gaussian across space (sigma ``spatial_sigma_px``, CFOG's 2-D Gaussian)
   and the kernel [1, 2, 1] / 4 across orientation, circularly (CFOG's smoothing along z).
4. **Normalisation.** Per pixel, the channels minus their mean, divided by their L2 norm (a
   flat pixel gives the zero vector). CFOG normalises by the L2 norm alone; centring makes the
   dot product of two descriptors the Pearson correlation r of their orientation profiles, in
   [-1, 1] with 0 for unrelated pixels, so the cost (1 - r) / 2 costs an unrelated pixel half
   the worst, as Census and MI do (:mod:`saropt.matching.costs`) and the SGM penalties keep
   their meaning.

Implementation: steps 2-4 run in one numba kernel, a chunk of rows per thread: the channel
rows in a ring buffer of 2 reach + 1 rows, the separable Gaussian (reach int(4 sigma + 0.5),
scipy's truncate 4, reflected borders, float32 sums) down the columns then along the row,
then the orientation smoothing and normalisation of that row, everything laid out channel by
channel along the row so that the inner loops vectorise; the matcher's cost fuses the dot
product with the reference in (:func:`add_structural_cost_of_image`), so the other image's
descriptor is never stored. (Issue 15: 3x less CPU per hypothesis than nine OpenCV blurs of
(n, H, W) channels followed by a per-pixel pass, the same definition to float32 rounding.)

Orientations are those of the image axes in which the descriptor is computed; in the
epipolar matcher the other image is first resampled into the reference geometry at each
height hypothesis (:meth:`saropt.matching.epipolar_volume.EpipolarLevel.cost_volume`), so
both descriptors share the reference axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numba import get_num_threads, njit, prange

from saropt.errors import InputError
from saropt.streaming import sizes

#: gradient operators by name
GRADIENTS = ("roewa", "dog")
#: smallest positive intensity in the ROEWA ratio (zero and nodata pixels) [-]
ROEWA_FLOOR = 1e-6
#: ROEWA half-window in units of alpha (exp(-4) = 1.8 % weight at the edge) [-]
ROEWA_REACH = 4.0
#: below this L2 norm a centred descriptor is flat (the zero vector) [-]
FLAT_NORM = 1e-6


@dataclass(frozen=True)
class StructuralParams:
    """Parameters of the descriptor (see the module docstring).

    ref_gradient, other_gradient : "roewa" (SAR) or "dog" (optical) for each image.
    n_orient : orientation channels in [0, pi).
    roewa_alpha_px : scale of ROEWA's exponential weights [px].
    dog_sigma_px : sigma of the derivative of Gaussian [px].
    spatial_sigma_px : sigma of the spatial smoothing of the channels [px].
    """

    ref_gradient: str = "roewa"
    other_gradient: str = "dog"
    n_orient: int = 9
    roewa_alpha_px: float = 2.0
    dog_sigma_px: float = 1.0
    spatial_sigma_px: float = 1.0

    def validate(self) -> None:
        for name in ("ref_gradient", "other_gradient"):
            if getattr(self, name) not in GRADIENTS:
                raise InputError(f"{name} must be one of {GRADIENTS}, got "
                                 f"{getattr(self, name)!r}", field=name)
        if not (2 <= int(self.n_orient) <= 32):
            raise InputError(f"n_orient must be in 2..32, got {self.n_orient}", field="n_orient")
        for name in ("roewa_alpha_px", "dog_sigma_px", "spatial_sigma_px"):
            if not (getattr(self, name) > 0):
                raise InputError(f"{name} must be positive, got {getattr(self, name)}",
                                 field=name)


def _exp_kernels(alpha: float):
    """(one-sided kernel towards +, two-sided smoothing kernel), normalised, as 1-D float32
    arrays of odd length centred on the pixel."""
    half = max(int(np.ceil(ROEWA_REACH * alpha)), 1)
    k = np.arange(-half, half + 1, dtype=np.float64)
    w = np.exp(-np.abs(k) / alpha)
    plus = np.where(k > 0, w, 0.0)
    return (plus / plus.sum()).astype(np.float32), (w / w.sum()).astype(np.float32)


def roewa_gradient(image, valid=None, *, alpha_px: float = 2.0):
    """ROEWA gradient of an intensity-like image: (gx, gy) float32, the log ratios of the
    exponentially weighted means after / before the pixel along columns and rows.

    image : (H, W) amplitude or intensity (any positive scale; a power of it only scales
    the result); valid : optional bool mask (invalid pixels take the floor)."""
    img = np.asarray(image, np.float32)
    img = np.where(np.isfinite(img) & (img > ROEWA_FLOOR), img, ROEWA_FLOOR).astype(np.float32)
    if valid is not None:
        img = np.where(valid, img, ROEWA_FLOOR).astype(np.float32)
    plus, smooth = _exp_kernels(alpha_px)
    minus = plus[::-1].copy()
    border = cv2.BORDER_REFLECT
    right = cv2.sepFilter2D(img, cv2.CV_32F, plus, smooth, borderType=border)
    left = cv2.sepFilter2D(img, cv2.CV_32F, minus, smooth, borderType=border)
    down = cv2.sepFilter2D(img, cv2.CV_32F, smooth, plus, borderType=border)
    up = cv2.sepFilter2D(img, cv2.CV_32F, smooth, minus, borderType=border)
    floor = np.float32(ROEWA_FLOOR)
    gx = np.log(np.maximum(right, floor) / np.maximum(left, floor))
    gy = np.log(np.maximum(down, floor) / np.maximum(up, floor))
    return gx.astype(np.float32), gy.astype(np.float32)


#: sigma of the local mean that fills invalid pixels before the derivative of Gaussian [px]
FILL_SIGMA_PX = 4.0


#: side of the blocks in which :func:`local_fill` computes its fill (only blocks with an
#: invalid pixel, each with the Gaussian's reach around it) [px]
FILL_BLOCK_PX = sizes.STRUCTURAL_FILL_BLOCK_PX
#: above this share of blocks with an invalid pixel the fill is computed on the whole image [-]
FILL_BLOCK_SHARE = 0.25


def local_fill(image, ok, sigma_px: float = FILL_SIGMA_PX):
    """``image`` with its invalid pixels replaced by the Gaussian-weighted mean of the valid
    ones around them (normalised convolution; 0 where none is near): a local fill, so a tile
    and the whole image fill alike wherever their data agree. The convolutions are computed
    only in the FILL_BLOCK_PX blocks that hold an invalid pixel, each with the kernel's
    reach around it (the same sums as on the whole image up to float32 rounding at the
    image's right edge, where OpenCV's vector loop ends differently)."""
    ok = np.asarray(ok, bool)
    out = np.array(image, np.float32)
    bad = ~ok
    if not bad.any():
        return out
    h, w = bad.shape
    b = FILL_BLOCK_PX
    rows = np.logical_or.reduceat(bad, np.arange(0, h, b), axis=0)
    blocks = np.logical_or.reduceat(rows, np.arange(0, w, b), axis=1)
    if blocks.mean() > FILL_BLOCK_SHARE:
        regions = [(0, h, 0, w)]
    else:
        regions = [(i * b, min((i + 1) * b, h), j * b, min((j + 1) * b, w))
                   for i, j in zip(*np.nonzero(blocks))]
    reach = int(round(4.0 * sigma_px * 2 + 1)) // 2 + 1   # OpenCV's float kernel half + 1
    for r0, r1, c0, c1 in regions:
        a0, a1, b0, b1 = max(r0 - reach, 0), min(r1 + reach, h), max(c0 - reach, 0), \
            min(c1 + reach, w)
        wgt = ok[a0:a1, b0:b1].astype(np.float32)
        img = np.where(ok[a0:a1, b0:b1], out[a0:a1, b0:b1], np.float32(0.0))
        num = cv2.GaussianBlur(img, (0, 0), sigma_px,
                               borderType=cv2.BORDER_REFLECT)[r0 - a0:r1 - a0, c0 - b0:c1 - b0]
        den = cv2.GaussianBlur(wgt, (0, 0), sigma_px,
                               borderType=cv2.BORDER_REFLECT)[r0 - a0:r1 - a0, c0 - b0:c1 - b0]
        fill = np.where(den > 1e-6, num / np.maximum(den, 1e-6), 0.0)
        core = out[r0:r1, c0:c1]
        sel = bad[r0:r1, c0:c1]
        core[sel] = fill[sel]
    return out


def dog_gradient(image, valid=None, *, sigma_px: float = 1.0):
    """Derivative-of-Gaussian gradient (gx, gy) float32 of a grey-value image [grey / px];
    invalid pixels take the local mean of the valid ones (:func:`local_fill`)."""
    img = np.asarray(image, np.float32)
    ok = np.isfinite(img) if valid is None else (np.asarray(valid, bool) & np.isfinite(img))
    img = local_fill(np.nan_to_num(img), ok) if not ok.all() else img
    half = max(int(np.ceil(4.0 * sigma_px)), 1)
    x = np.arange(-half, half + 1, dtype=np.float64)
    g = np.exp(-0.5 * (x / sigma_px) ** 2)
    g /= g.sum()
    dg = -x / sigma_px ** 2 * g  # d/dx of the Gaussian: a positive slope gives a positive gx
    g32, dg32 = g.astype(np.float32), dg[::-1].astype(np.float32)  # filter2D correlates
    gx = cv2.sepFilter2D(img, cv2.CV_32F, dg32, g32, borderType=cv2.BORDER_REFLECT)
    gy = cv2.sepFilter2D(img, cv2.CV_32F, g32, dg32, borderType=cv2.BORDER_REFLECT)
    return gx, gy


#: reach of the spatial Gaussian in sigmas (scipy's truncate, OpenCV's float reach) [-]
GAUSS_REACH = 4.0
#: least rows per parallel chunk of the fused blur (each chunk recomputes the channels of
#: 2 * reach rows around it; the results do not depend on the chunking) [px]
CHUNK_ROWS = sizes.STRUCTURAL_CHUNK_ROWS
#: chunks per thread (load balance against the recomputed rows) [-]
CHUNKS_PER_THREAD = sizes.STRUCTURAL_CHUNKS_PER_THREAD


def _chunk_rows(h: int) -> int:
    return max(CHUNK_ROWS, -(-int(h) // (CHUNKS_PER_THREAD * get_num_threads())))


def gaussian_taps(sigma_px: float) -> np.ndarray:
    """The normalised 1-D Gaussian of the spatial smoothing, float32, half-width
    int(GAUSS_REACH sigma + 0.5) (scipy's ``truncate``) [-]."""
    half = max(int(GAUSS_REACH * sigma_px + 0.5), 1)
    x = np.arange(-half, half + 1, dtype=np.float64)
    g = np.exp(-0.5 * (x / sigma_px) ** 2)
    return (g / g.sum()).astype(np.float32)


@njit(inline="always")
def _reflect(p, n):
    """OpenCV's BORDER_REFLECT (scipy's "reflect"): fedcba|abcdef|fedcba, repeated."""
    if n == 1:
        return 0
    while p < 0 or p >= n:
        if p < 0:
            p = -p - 1
        else:
            p = 2 * n - p - 1
    return p


@njit(inline="always")
def _channel_row(gx, gy, rr, cos_t, sin_t, dst):
    """Row ``rr`` of the oriented-gradient channels |gx cos t_i + gy sin t_i| into the
    (n, W) ``dst``."""
    w = gx.shape[1]
    src_x = gx[rr]
    src_y = gy[rr]
    for i in range(cos_t.size):
        ci = cos_t[i]
        si = sin_t[i]
        d = dst[i]
        for c in range(w):
            d[c] = abs(src_x[c] * ci + src_y[c] * si)


@njit(inline="always")
def _blurred_row(gx, gy, r, cos_t, sin_t, g, ring, ring_row, vpad, hout):
    """Row ``r`` of the spatially smoothed channels into the (n, W) ``hout``: the separable
    Gaussian ``g`` down the columns, then along the row, reflected borders, float32 sums
    (the centre tap, then the symmetric pairs from the outermost in). ``ring`` (len(g), n,
    W) holds the channel rows r - half .. r + half (slot = row mod len(g)); ``ring_row`` the
    row each slot holds; the missing ones are computed here; ``vpad`` (n, W + 2 half) is the
    column-smoothed row with reflected ends. (Every inner loop runs along a row, indexed by
    its loop variable alone: it vectorises.)"""
    h, w = gx.shape
    n = cos_t.size
    nt = g.size
    half = nt // 2
    for k in range(nt):                       # the channel rows r - half .. r + half
        if ring_row[(r + k - half + nt) % nt] != r + k - half:
            _channel_row(gx, gy, _reflect(r + k - half, h), cos_t, sin_t,
                         ring[(r + k - half + nt) % nt])
            ring_row[(r + k - half + nt) % nt] = r + k - half
    gc = g[half]
    for i in range(n):                        # down the columns (symmetric taps paired)
        mid = vpad[i, half:half + w]
        src = ring[r % nt, i]
        for c in range(w):
            mid[c] = gc * src[c]
        for k in range(half):
            gk = g[k]
            up = ring[(r + k - half + nt) % nt, i]
            down = ring[(r + half - k) % nt, i]
            for c in range(w):
                mid[c] += gk * (up[c] + down[c])
    for i in range(n):                        # reflected ends, then along the row
        v = vpad[i]
        for q in range(half):
            v[half - 1 - q] = v[half + _reflect(-1 - q, w)]
            v[half + w + q] = v[half + _reflect(w + q, w)]
        o = hout[i]
        centre = v[half:half + w]
        for c in range(w):
            o[c] = gc * centre[c]
        for k in range(half):
            gk = g[k]
            left = v[k:k + w]
            right = v[nt - 1 - k:nt - 1 - k + w]
            for c in range(w):
                o[c] += gk * (left[c] + right[c])


@njit(inline="always")
def _centred_row(hout, tmp, mean, ss):
    """The (n, W) smoothed channels of a row smoothed by [1, 2, 1] / 4 across orientation
    (circular) and centred, into ``tmp`` (n, W); their L2 norms into ``ss`` (W,): the
    smoothing in float32, the mean and the sum of squares in float64 (a centred vector sums
    to 0 within 1e-7)."""
    n, w = hout.shape
    q = np.float32(0.25)
    hq = np.float32(0.5)
    for c in range(w):
        mean[c] = 0.0
        ss[c] = 0.0
    for i in range(n):
        a = hout[n - 1 if i == 0 else i - 1]
        b = hout[i]
        d = hout[0 if i == n - 1 else i + 1]
        t = tmp[i]
        for c in range(w):
            v = q * a[c] + hq * b[c] + q * d[c]
            t[c] = v
            mean[c] += v
    for c in range(w):
        mean[c] /= n
    for i in range(n):
        t = tmp[i]
        for c in range(w):
            t[c] -= mean[c]
            ss[c] += t[c] * t[c]
    for c in range(w):
        ss[c] = np.sqrt(ss[c])


@njit(inline="always")
def _row_buffers(w, n, nt):
    ring = np.empty((nt, n, w), np.float32)
    ring_row = np.full(nt, -(1 << 30), np.int64)
    vpad = np.empty((n, w + nt - 1), np.float32)
    hout = np.empty((n, w), np.float32)
    tmp = np.empty((n, w), np.float32)
    return ring, ring_row, vpad, hout, tmp, np.empty(w, np.float64), np.empty(w, np.float64)


@njit(parallel=True, cache=True)
def _descriptor_kernel(gx, gy, cos_t, sin_t, g, chunk, out):
    """Steps 2-4 of the module docstring: (H, W) gradient -> (H, n, W) descriptor
    (channel-major)."""
    h, w = gx.shape
    n = cos_t.size
    for b in prange((h + chunk - 1) // chunk):
        ring, ring_row, vpad, hout, tmp, mean, norm = _row_buffers(w, n, g.size)
        for r in range(b * chunk, min(h, (b + 1) * chunk)):
            _blurred_row(gx, gy, r, cos_t, sin_t, g, ring, ring_row, vpad, hout)
            _centred_row(hout, tmp, mean, norm)
            for i in range(n):
                t = tmp[i]
                o = out[r, i]
                for c in range(w):
                    o[c] = t[c] / norm[c] if norm[c] >= FLAT_NORM else 0.0


@njit(parallel=True, cache=True)
def _cost_kernel(gx, gy, cos_t, sin_t, g, chunk, dref, ok, ref_valid, out, k, weight, scale):
    """:func:`_descriptor_kernel` of the other image fused with :func:`add_structural_cost`
    against the channel-major (H, n, W) reference descriptor ``dref`` (the same float32
    descriptor values, the same sums), without storing the descriptor; rows with no pixel
    to cost are skipped."""
    h, w = gx.shape
    n = cos_t.size
    for b in prange((h + chunk - 1) // chunk):
        ring, ring_row, vpad, hout, tmp, mean, norm = _row_buffers(w, n, g.size)
        dot = np.empty(w, np.float64)
        for r in range(b * chunk, min(h, (b + 1) * chunk)):
            need = False
            for c in range(w):
                if ok[r, c] and ref_valid[r, c]:
                    need = True
                    break
            if not need:
                continue
            _blurred_row(gx, gy, r, cos_t, sin_t, g, ring, ring_row, vpad, hout)
            _centred_row(hout, tmp, mean, norm)
            for c in range(w):
                dot[c] = 0.0
            for i in range(n):
                t = tmp[i]
                d = dref[r, i]
                for c in range(w):
                    dot[c] += d[c] * (np.float32(t[c] / norm[c]) if norm[c] >= FLAT_NORM
                                      else np.float32(0.0))
            for c in range(w):
                if ok[r, c] and ref_valid[r, c]:
                    v = out[r, c, k] + weight * scale * 0.5 * (1.0 - dot[c]) + 0.5
                    out[r, c, k] = np.uint16(min(v, 65535.0))


def _orientations(n_orient: int):
    theta = np.arange(n_orient) * np.pi / n_orient
    return np.cos(theta).astype(np.float32), np.sin(theta).astype(np.float32)


def descriptor_from_gradient(gx, gy, *, n_orient: int = 9, spatial_sigma_px: float = 1.0):
    """(H, W, n_orient) float32 descriptor from a gradient (steps 2-4 of the module
    docstring)."""
    return np.ascontiguousarray(descriptor_channel_major(
        gx, gy, n_orient=n_orient, spatial_sigma_px=spatial_sigma_px).transpose(0, 2, 1))


def descriptor_channel_major(gx, gy, *, n_orient: int = 9, spatial_sigma_px: float = 1.0):
    """:func:`descriptor_from_gradient` as a contiguous (H, n_orient, W) array (the layout
    of :func:`add_structural_cost_of_image`'s reference)."""
    cos_t, sin_t = _orientations(int(n_orient))
    h, w = np.shape(gx)
    out = np.empty((h, int(n_orient), w), np.float32)
    _descriptor_kernel(np.ascontiguousarray(gx, np.float32), np.ascontiguousarray(gy, np.float32),
                       cos_t, sin_t, gaussian_taps(spatial_sigma_px), _chunk_rows(h), out)
    return out


def structural_descriptor(image, valid=None, *, gradient: str = "dog",
                          params: StructuralParams = StructuralParams()):
    """(H, W, n_orient) float32 CFOG descriptor of ``image`` with the named gradient
    ("roewa" for SAR amplitude / intensity, "dog" for optical grey values); each pixel's
    vector is zero-mean with unit L2 norm, or zero where the image is flat."""
    return np.ascontiguousarray(structural_descriptor_channel_major(
        image, valid, gradient=gradient, params=params).transpose(0, 2, 1))


def structural_descriptor_channel_major(image, valid=None, *, gradient: str = "dog",
                                        params: StructuralParams = StructuralParams()):
    """:func:`structural_descriptor` as a contiguous (H, n_orient, W) array (the reference
    of :func:`add_structural_cost_of_image`)."""
    params.validate()
    gx, gy = gradient_of(image, valid, gradient, params)
    return descriptor_channel_major(gx, gy, n_orient=int(params.n_orient),
                                    spatial_sigma_px=params.spatial_sigma_px)


@njit(parallel=True, cache=True)
def add_structural_cost(out, k, dref, dother, ok, ref_valid, weight, scale):
    """out[:, :, k] += round(weight * scale * (1 - r) / 2) where the hypothesis is valid
    (``ok``) and the reference pixel has data; r is the dot product of the descriptors."""
    h, w, n = dref.shape
    for r in prange(h):
        for c in range(w):
            if not (ok[r, c] and ref_valid[r, c]):
                continue
            dot = 0.0
            for i in range(n):
                dot += dref[r, c, i] * dother[r, c, i]
            v = out[r, c, k] + weight * scale * 0.5 * (1.0 - dot) + 0.5
            out[r, c, k] = np.uint16(min(v, 65535.0))


def gradient_of(image, valid, gradient: str, params: StructuralParams):
    """The named gradient (gx, gy) of an image with the descriptor's parameters."""
    if gradient == "roewa":
        return roewa_gradient(image, valid, alpha_px=params.roewa_alpha_px)
    if gradient == "dog":
        return dog_gradient(image, valid, sigma_px=params.dog_sigma_px)
    raise InputError(f"gradient must be one of {GRADIENTS}, got {gradient!r}", field="gradient")


def add_structural_cost_of_image(out, k, dref_cm, image, ok, ref_valid, weight: float,
                                 params: StructuralParams, gradient: str, scale: float):
    """out[:, :, k] += the structural cost of ``image`` (the other image at hypothesis k,
    in reference geometry) against the channel-major (H, n, W) reference descriptor
    ``dref_cm`` (:func:`structural_descriptor_channel_major`): the same numbers as
    :func:`add_structural_cost` with :func:`structural_descriptor` of ``image``, fused
    (the channels of a few rows at a time, never the whole descriptor)."""
    gx, gy = gradient_of(image, ok, gradient, params)
    cos_t, sin_t = _orientations(int(params.n_orient))
    chunk = _chunk_rows(np.shape(image)[0])
    _cost_kernel(np.ascontiguousarray(gx, np.float32), np.ascontiguousarray(gy, np.float32),
                 cos_t, sin_t, gaussian_taps(params.spatial_sigma_px), chunk,
                 np.ascontiguousarray(dref_cm, np.float32), ok, ref_valid, out, int(k), float(weight), float(scale))


def structural_cost_reference(dref, dother, ok, ref_valid, weight: float, scale: int):
    """Plain numpy :func:`add_structural_cost` for one hypothesis (tests): the increment."""
    dot = np.einsum("hwn,hwn->hw", dref.astype(np.float64), dother.astype(np.float64))
    inc = weight * scale * 0.5 * (1.0 - dot)
    return np.where(ok & ref_valid, inc, 0.0)
