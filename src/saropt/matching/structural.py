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

Orientations are those of the image axes in which the descriptor is computed; in the
epipolar matcher the other image is first resampled into the reference geometry at each
height hypothesis (:meth:`saropt.matching.epipolar_volume.EpipolarLevel.cost_volume`), so
both descriptors share the reference axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numba import njit, prange

from saropt.errors import InputError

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
    spatial_sigma_px: float = 2.0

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


def local_fill(image, ok, sigma_px: float = FILL_SIGMA_PX):
    """``image`` with its invalid pixels replaced by the Gaussian-weighted mean of the valid
    ones around them (normalised convolution; 0 where none is near): a local fill, so a tile
    and the whole image fill alike wherever their data agree."""
    img = np.where(ok, image, 0.0).astype(np.float32)
    w = ok.astype(np.float32)
    num = cv2.GaussianBlur(img, (0, 0), sigma_px, borderType=cv2.BORDER_REFLECT)
    den = cv2.GaussianBlur(w, (0, 0), sigma_px, borderType=cv2.BORDER_REFLECT)
    fill = np.where(den > 1e-6, num / np.maximum(den, 1e-6), 0.0)
    return np.where(ok, image, fill).astype(np.float32)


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


@njit(parallel=True, cache=True)
def _channels(gx, gy, cos_t, sin_t, out):
    h, w = gx.shape
    n = cos_t.size
    for r in prange(h):
        for c in range(w):
            a = gx[r, c]
            b = gy[r, c]
            for i in range(n):
                out[i, r, c] = abs(a * cos_t[i] + b * sin_t[i])


@njit(inline="always")
def _centred(ch, r, c, tmp):
    """Pixel (r, c) of the (n, H, W) channels smoothed by [1, 2, 1] / 4 across orientation
    (circular) and centred, into ``tmp``; returns its L2 norm."""
    n = ch.shape[0]
    mean = 0.0
    for i in range(n):
        v = 0.25 * ch[(i - 1) % n, r, c] + 0.5 * ch[i, r, c] + 0.25 * ch[(i + 1) % n, r, c]
        tmp[i] = v
        mean += v
    mean /= n
    ss = 0.0
    for i in range(n):
        tmp[i] -= mean
        ss += tmp[i] * tmp[i]
    return np.sqrt(ss)


@njit(parallel=True, cache=True)
def _orient_smooth_normalise(ch, out):
    """[1, 2, 1] / 4 across orientation (circular), centre, L2-normalise: (n, H, W) ->
    (H, W, n)."""
    n, h, w = ch.shape
    for r in prange(h):
        tmp = np.empty(n, np.float32)
        for c in range(w):
            norm = _centred(ch, r, c, tmp)
            if norm < FLAT_NORM:
                for i in range(n):
                    out[r, c, i] = 0.0
            else:
                for i in range(n):
                    out[r, c, i] = tmp[i] / norm


def descriptor_from_gradient(gx, gy, *, n_orient: int = 9, spatial_sigma_px: float = 2.0):
    """(H, W, n_orient) float32 descriptor from a gradient (steps 2-4 of the module
    docstring)."""
    ch = smoothed_channels(gx, gy, n_orient, spatial_sigma_px)
    out = np.empty((*gx.shape, n_orient), np.float32)
    _orient_smooth_normalise(ch, out)
    return out


def structural_descriptor(image, valid=None, *, gradient: str = "dog",
                          params: StructuralParams = StructuralParams()):
    """(H, W, n_orient) float32 CFOG descriptor of ``image`` with the named gradient
    ("roewa" for SAR amplitude / intensity, "dog" for optical grey values); each pixel's
    vector is zero-mean with unit L2 norm, or zero where the image is flat."""
    params.validate()
    gx, gy = gradient_of(image, valid, gradient, params)
    return descriptor_from_gradient(gx, gy, n_orient=int(params.n_orient),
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


@njit(parallel=True, cache=True)
def _smooth_normalise_cost(ch, dref, ok, ref_valid, out, k, weight, scale):
    """:func:`_orient_smooth_normalise` of the other image's channels fused with
    :func:`add_structural_cost` (the same float32 descriptor values, the same sums), without
    storing the other descriptor."""
    n, h, w = ch.shape
    for r in prange(h):
        tmp = np.empty(n, np.float32)
        for c in range(w):
            if not (ok[r, c] and ref_valid[r, c]):
                continue
            norm = _centred(ch, r, c, tmp)
            dot = 0.0
            if norm >= FLAT_NORM:
                for i in range(n):
                    dot += dref[r, c, i] * np.float32(tmp[i] / norm)
            v = out[r, c, k] + weight * scale * 0.5 * (1.0 - dot) + 0.5
            out[r, c, k] = np.uint16(min(v, 65535.0))


def gradient_of(image, valid, gradient: str, params: StructuralParams):
    """The named gradient (gx, gy) of an image with the descriptor's parameters."""
    if gradient == "roewa":
        return roewa_gradient(image, valid, alpha_px=params.roewa_alpha_px)
    if gradient == "dog":
        return dog_gradient(image, valid, sigma_px=params.dog_sigma_px)
    raise InputError(f"gradient must be one of {GRADIENTS}, got {gradient!r}", field="gradient")


def smoothed_channels(gx, gy, n_orient: int, spatial_sigma_px: float):
    """(n_orient, H, W) float32 oriented-gradient channels, spatially smoothed (steps 2-3)."""
    theta = np.arange(n_orient) * np.pi / n_orient
    ch = np.empty((n_orient, *gx.shape), np.float32)
    _channels(np.ascontiguousarray(gx, np.float32), np.ascontiguousarray(gy, np.float32),
              np.cos(theta).astype(np.float32), np.sin(theta).astype(np.float32), ch)
    for i in range(n_orient):
        ch[i] = cv2.GaussianBlur(ch[i], (0, 0), spatial_sigma_px, borderType=cv2.BORDER_REFLECT)
    return ch


def add_structural_cost_of_image(out, k, dref, image, ok, ref_valid, weight: float,
                                 params: StructuralParams, gradient: str, scale: float):
    """out[:, :, k] += the structural cost of ``image`` (the other image at hypothesis k,
    in reference geometry) against the reference descriptor ``dref``: the same numbers as
    :func:`add_structural_cost` with :func:`structural_descriptor` of ``image``, in one
    pass over the channels."""
    gx, gy = gradient_of(image, ok, gradient, params)
    ch = smoothed_channels(gx, gy, int(params.n_orient), params.spatial_sigma_px)
    _smooth_normalise_cost(ch, dref, ok, ref_valid, out, int(k), float(weight), float(scale))


def structural_cost_reference(dref, dother, ok, ref_valid, weight: float, scale: int):
    """Plain numpy :func:`add_structural_cost` for one hypothesis (tests): the increment."""
    dot = np.einsum("hwn,hwn->hw", dref.astype(np.float64), dother.astype(np.float64))
    inc = weight * scale * 0.5 * (1.0 - dot)
    return np.where(ok & ref_valid, inc, 0.0)
