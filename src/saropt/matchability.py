"""Window matchability of a co-registered SAR-optical pair: how hard the pair is for local
matching, as the share of windows whose best offset under a similarity lands on the truth.

Protocol (fixed, because the real-pair figures of the project's issue were measured with it;
the defaults of :class:`MatchabilityParams` are that protocol):

1. Each image is stretched to 8 bit (0..255, uint8) linearly between its own 1st and 99th
   percentiles over the mask pixels, clipped (:func:`stretch_to_uint8`).
2. Windows of 48 x 48 px, top-left corners at ``8 + 24 k`` (the 24 px grid offset by the
   search radius, so that window plus +-8 px search stays inside both images). A window is
   used when at least ``MIN_MASK_FRACTION`` of its SAR-side pixels are in the mask; its
   costs are computed over those pixels only.
3. For every integer offset (dr, dc) in -8..+8 (17 x 17), the SAR window at (r, c) is
   compared with the optical window at (r + dr, c + dc):

   - census: 7 x 7 census of each whole 8-bit image (48 bits, ``neighbour < centre``,
     :func:`saropt.matching.census.census_transform`), mean Hamming distance; best = minimum;
   - Mutual Information: 16 bins (``value // 16``), joint histogram of the window's masked
     pixels, MI in bits; best = maximum;
   - structural (on request, ``structural=True``): the CFOG descriptor of
     :mod:`saropt.matching.structural` of each whole 8-bit image, once (SAR with the ROEWA
     gradient, optical with the derivative of Gaussian, default
     :class:`~saropt.matching.structural.StructuralParams`), mean over the window's masked
     pixels of (1 - r) / 2, r the dot product (correlation) of the SAR pixel's descriptor
     and the shifted optical pixel's; best = minimum.

4. A window is a hit when its best offset is within ``hit_tolerance_px`` (1 px) of the true
   offset in both axes; matchability = hits / windows used. Chance level (a uniform best
   offset) is 9 / 289 = 0.031.

Ties keep the first offset in scan order (dr, then dc, from -8), as ``np.argmin`` /
``np.argmax`` do: a flat window (equal costs everywhere) lands on (-8, -8), a miss.
Offsets are (row, column) throughout.
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass, field

import numpy as np
from numba import njit, prange

from saropt.errors import InputError
from saropt.matching.census import census_transform, popcount64
from saropt.matching.structural import StructuralParams, structural_descriptor
from saropt.parallel import PARALLEL_BODY_ERRORS, run_chunks

logger = logging.getLogger(__name__)

#: census window (rows, cols) [px]: 7 x 7 = 48 neighbour bits in a uint64
CENSUS_WINDOW = (7, 7)
#: Mutual Information bins [-]; an 8-bit value v falls in bin v // MI_BIN_WIDTH
MI_BINS = 16
#: grey levels per MI bin [DN of the 8-bit image]
MI_BIN_WIDTH = 256 // MI_BINS
#: percentiles [%] of the mask pixels mapped to 0 and 255 by the 8-bit stretch
STRETCH_PERCENTILES = (1.0, 99.0)
#: 8-bit value given to non-finite pixels (outside the mask by construction) [DN]
NONFINITE_FILL_DN = 0
#: window side [px]
WINDOW_PX = 48
#: spacing of the window grid [px]
STEP_PX = 24
#: search radius [px]: offsets -SEARCH_PX..+SEARCH_PX on both axes
SEARCH_PX = 8
#: least share of a window's SAR-side pixels in the mask for the window to be used [-]
MIN_MASK_FRACTION = 0.5
#: a best offset within this many px of the truth on both axes is a hit [px]
HIT_TOLERANCE_PX = 1
#: the structural descriptor's parameters: SAR gradient ROEWA, optical DoG (the matcher's)
STRUCTURAL = StructuralParams()


@dataclass(frozen=True)
class MatchabilityParams:
    """Window grid and hit rule; the defaults are the protocol (module docstring).

    window_px : window side [px]; step_px : grid spacing [px]; search_px : search radius
    [px]; min_mask_fraction : least masked share of a window [-]; hit_tolerance_px : hit
    tolerance per axis [px].
    """

    window_px: int = WINDOW_PX
    step_px: int = STEP_PX
    search_px: int = SEARCH_PX
    min_mask_fraction: float = MIN_MASK_FRACTION
    hit_tolerance_px: int = HIT_TOLERANCE_PX

    def __post_init__(self):
        ok = (int(self.window_px) >= 1 and int(self.step_px) >= 1 and int(self.search_px) >= 0
              and int(self.hit_tolerance_px) >= 0 and 0.0 < float(self.min_mask_fraction) <= 1.0)
        if not ok:
            raise InputError(f"window_px and step_px must be >= 1 px, search_px and "
                             f"hit_tolerance_px >= 0 px, min_mask_fraction in (0, 1]; got {self}",
                             field="params")


#: the protocol's grid and hit rule
PROTOCOL = MatchabilityParams()


@dataclass(frozen=True, eq=False)
class Matchability:
    """Window matchability of a pair.

    Attributes
    ----------
    census, mi : share of windows whose census / MI best offset is a hit [-], in [0, 1].
    structural : the same for the structural cost, or None when not measured.
    windows : number of windows used.
    true_offset : (dr, dc) the hits were counted against [px].
    params : the grid and hit rule.
    corners : (windows, 2) int, top-left (row, col) of each SAR window [px].
    census_offset, mi_offset : (windows, 2) int, best (dr, dc) of each window [px].
    structural_offset : the same for the structural cost, or None when not measured.
    structural_params : the descriptor's parameters of the structural cost.
    """

    census: float
    mi: float
    windows: int
    true_offset: tuple[int, int]
    params: MatchabilityParams
    corners: np.ndarray = field(repr=False)
    census_offset: np.ndarray = field(repr=False)
    mi_offset: np.ndarray = field(repr=False)
    structural: float | None = None
    structural_offset: np.ndarray | None = field(default=None, repr=False)
    structural_params: StructuralParams = STRUCTURAL


# ------------------------------------------------------------------------- inputs
def stretch_to_uint8(image: np.ndarray, mask: np.ndarray,
                     percentiles: tuple[float, float] = STRETCH_PERCENTILES) -> np.ndarray:
    """Linear 8-bit stretch between the image's own percentiles over the mask, clipped.

    Parameters
    ----------
    image : (H, W) float array, any unit (dB, DN, reflectance).
    mask : (H, W) bool, the pixels whose percentiles set the stretch (must be finite there).
    percentiles : (low, high) [%] mapped to 0 and 255 (numpy's linear percentile).

    Returns
    -------
    (H, W) uint8: ``clip((v - lo) / (hi - lo) * 255, 0, 255)`` truncated to an integer;
    non-finite pixels get ``NONFINITE_FILL_DN``.
    """
    img = np.asarray(image, np.float64)
    vals = img[mask]
    if vals.size == 0:
        raise InputError("the mask selects no pixel: nothing to set the 8-bit stretch from",
                         field="mask")
    lo, hi = np.percentile(vals, percentiles)
    if not hi > lo:
        raise InputError(f"flat image: the {percentiles[0]} and {percentiles[1]} percentiles "
                         f"of the mask pixels are both {lo!r}; an 8-bit stretch needs hi > lo",
                         field="image")
    with np.errstate(invalid="ignore"):
        out = np.clip((img - lo) * (255.0 / (hi - lo)), 0.0, 255.0)
    out[~np.isfinite(img)] = NONFINITE_FILL_DN
    return out.astype(np.uint8)


def window_corners(mask: np.ndarray, params: MatchabilityParams = PROTOCOL) -> np.ndarray:
    """Top-left (row, col) [px] of the windows used, (n, 2) int64, row-major order.

    Corners are ``search_px + k * step_px`` with the window plus the search inside the image;
    a window is kept when at least ``min_mask_fraction`` of its pixels are in ``mask``.
    """
    h, w = mask.shape
    win, s = int(params.window_px), int(params.search_px)
    rows = np.arange(s, h - win - s + 1, int(params.step_px))
    cols = np.arange(s, w - win - s + 1, int(params.step_px))
    if rows.size == 0 or cols.size == 0:
        return np.zeros((0, 2), np.int64)
    csum = np.zeros((h + 1, w + 1), np.int64)
    csum[1:, 1:] = mask.astype(np.int64).cumsum(0).cumsum(1)
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    count = csum[rr + win, cc + win] - csum[rr, cc + win] - csum[rr + win, cc] + csum[rr, cc]
    keep = count >= float(params.min_mask_fraction) * win * win
    return np.stack([rr[keep], cc[keep]], axis=1).astype(np.int64)


def _check_pair(sar, optical, mask):
    sar = np.asarray(sar, np.float64)
    optical = np.asarray(optical, np.float64)
    if sar.ndim != 2 or sar.shape != optical.shape:
        raise InputError(f"sar and optical must be 2-D arrays of one shape (co-registered), "
                         f"got {sar.shape} and {optical.shape}", field="optical")
    if mask is None:
        mask = np.ones(sar.shape, bool)
    mask = np.asarray(mask)
    if mask.shape != sar.shape or mask.dtype != bool:
        raise InputError(f"mask must be a bool array of shape {sar.shape}, got {mask.dtype} "
                         f"{mask.shape}", field="mask")
    return sar, optical, mask & np.isfinite(sar) & np.isfinite(optical)


def _nlog2n(n_max: int) -> np.ndarray:
    """Table of k log2 k for k = 0..n_max (0 at k = 0), float64."""
    k = np.arange(n_max + 1, dtype=np.float64)
    return k * np.log2(np.maximum(k, 1.0))


# ------------------------------------------------------------------------- kernel
@njit(inline="always")
def _masked_pixels(mask, r0, c0, window):
    """(rows, cols, count) of the masked pixels of the window at (r0, c0), row-major."""
    ii = np.empty(window * window, np.int64)
    jj = np.empty(window * window, np.int64)
    m = 0
    for i in range(window):
        for j in range(window):
            if mask[r0 + i, c0 + j]:
                ii[m] = r0 + i
                jj[m] = c0 + j
                m += 1
    return ii, jj, m


def _cost_volumes_kernel(sar_code, opt_code, sar_bin, opt_bin, mask, corners, window, search,
                         nlog2n):
    """Census mean Hamming distance and MI [bits] of every window at every offset.

    sar_code, opt_code : (H, W) uint64 census; sar_bin, opt_bin : (H, W) int64 MI bins;
    mask : (H, W) bool; corners : (n, 2) int64. Returns two (n, S, S) float64 volumes,
    S = 2 search + 1, axis 1 dr + search, axis 2 dc + search. MI uses
    N MI = N log2 N + sum h_ab log2 h_ab - sum h_a log2 h_a - sum h_b log2 h_b.
    """
    n = corners.shape[0]
    side = 2 * search + 1
    census = np.empty((n, side, side), np.float64)
    mi = np.empty((n, side, side), np.float64)
    run_chunks(_windows_volumes, n, sar_code, opt_code, sar_bin, opt_bin, mask, corners,
               int(window), int(search), nlog2n, census, mi)
    return census, mi


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _windows_volumes(sar_code, opt_code, sar_bin, opt_bin, mask, corners, window, search,
                     nlog2n, census, mi, k0, k1):
    """Windows k0..k1 of :func:`_cost_volumes_kernel` (in parallel: each on its own)."""
    for k in range(k0, k1):
        _window_volumes(sar_code, opt_code, sar_bin, opt_bin, mask, corners, window, search,
                        nlog2n, k, census, mi)


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _window_volumes(sar_code, opt_code, sar_bin, opt_bin, mask, corners, window, search,
                    nlog2n, k, census, mi):
    """Window k of :func:`_cost_volumes_kernel` into census[k] and mi[k]."""
    side = 2 * search + 1
    nb = MI_BINS
    r0 = corners[k, 0]
    c0 = corners[k, 1]
    ii, jj, m = _masked_pixels(mask, r0, c0, window)
    code = np.empty(m, np.uint64)
    abin = np.empty(m, np.int64)
    ha = np.zeros(nb, np.int64)
    for t in range(m):
        code[t] = sar_code[ii[t], jj[t]]
        abin[t] = sar_bin[ii[t], jj[t]] * nb
        ha[sar_bin[ii[t], jj[t]]] += 1
    if m == 0:
        census[k] = np.nan
        mi[k] = np.nan
        return
    base = nlog2n[m]
    for q in range(nb):
        base -= nlog2n[ha[q]]
    joint = np.empty(nb * nb, np.int64)
    hb = np.empty(nb, np.int64)
    for a in range(side):
        dr = a - search
        for b in range(side):
            dc = b - search
            joint[:] = 0
            hb[:] = 0
            ham = 0
            for t in range(m):
                rr = ii[t] + dr
                cc = jj[t] + dc
                ham += popcount64(code[t] ^ opt_code[rr, cc])
                ob = opt_bin[rr, cc]
                joint[abin[t] + ob] += 1
                hb[ob] += 1
            s = base
            for q in range(nb * nb):
                s += nlog2n[joint[q]]
            for q in range(nb):
                s -= nlog2n[hb[q]]
            census[k, a, b] = ham / m
            mi[k, a, b] = s / m


def cost_volumes(sar8: np.ndarray, opt8: np.ndarray, mask: np.ndarray, corners: np.ndarray,
                 params: MatchabilityParams = PROTOCOL):
    """Census and MI cost volumes of the windows (numba kernel).

    Parameters
    ----------
    sar8, opt8 : (H, W) uint8 stretched images; mask : (H, W) bool;
    corners : (n, 2) int top-left (row, col) [px], window plus search inside the image.

    Returns
    -------
    census : (n, S, S) float64 mean Hamming distance [bits], S = 2 search_px + 1,
        axis 1 = dr + search_px, axis 2 = dc + search_px.
    mi : (n, S, S) float64 Mutual Information [bits], same axes.
    """
    corners = np.ascontiguousarray(corners, np.int64).reshape(-1, 2)
    win, s = int(params.window_px), int(params.search_px)
    check_corners(corners, sar8.shape, win, s)
    sar_code = census_transform(sar8, CENSUS_WINDOW)
    opt_code = census_transform(opt8, CENSUS_WINDOW)
    sar_bin = (sar8 // MI_BIN_WIDTH).astype(np.int64)
    opt_bin = (opt8 // MI_BIN_WIDTH).astype(np.int64)
    return _cost_volumes_kernel(sar_code, opt_code, sar_bin, opt_bin,
                                np.ascontiguousarray(mask, np.bool_), corners, win, s,
                                _nlog2n(win * win))


def check_corners(corners, shape, win, s):
    if corners.size and (corners.min() < s or np.any(corners + win + s > np.asarray(shape))):
        raise InputError(f"window corners must lie in [{s}, shape - {win + s}] for the "
                         f"{shape} image, got rows {corners[:, 0].min()}..{corners[:, 0].max()}"
                         f", cols {corners[:, 1].min()}..{corners[:, 1].max()}", field="corners")


@njit(parallel=True, cache=True)
def _structural_volume_kernel(dsar, dopt, mask, corners, window, search):
    """Mean (1 - r) / 2 of every window at every offset: dsar, dopt (H, W, n) float32
    descriptors, mask (H, W) bool, corners (n, 2) int64; (n, S, S) float64 like
    :func:`_cost_volumes_kernel`'s."""
    n = corners.shape[0]
    side = 2 * search + 1
    nc = dsar.shape[2]
    out = np.empty((n, side, side), np.float64)
    for k in prange(n):
        r0 = corners[k, 0]
        c0 = corners[k, 1]
        ii, jj, m = _masked_pixels(mask, r0, c0, window)
        if m == 0:
            out[k] = np.nan
            continue
        for a in range(side):
            dr = a - search
            for b in range(side):
                dc = b - search
                s = 0.0
                for t in range(m):
                    dot = 0.0
                    for q in range(nc):
                        dot += np.float64(dsar[ii[t], jj[t], q]) * dopt[ii[t] + dr, jj[t] + dc, q]
                    s += 0.5 * (1.0 - dot)
                out[k, a, b] = s / m
    return out


def structural_descriptors(sar8: np.ndarray, opt8: np.ndarray,
                           structural: StructuralParams = STRUCTURAL):
    """The structural descriptors of the whole 8-bit images, (H, W, n_orient) float32 each:
    SAR with ``structural.ref_gradient`` (ROEWA), optical with ``other_gradient`` (DoG)."""
    return (structural_descriptor(sar8, gradient=structural.ref_gradient, params=structural),
            structural_descriptor(opt8, gradient=structural.other_gradient, params=structural))


def structural_volume(dsar: np.ndarray, dopt: np.ndarray, mask: np.ndarray,
                      corners: np.ndarray, params: MatchabilityParams = PROTOCOL):
    """Structural cost volume of the windows (numba kernel).

    Parameters
    ----------
    dsar, dopt : (H, W, n) float32 descriptors (:func:`structural_descriptors`);
    mask : (H, W) bool; corners : (n, 2) int top-left (row, col) [px].

    Returns
    -------
    (n, S, S) float64 mean (1 - r) / 2 over the window's masked pixels [-], in [0, 1],
    axes as :func:`cost_volumes`'.
    """
    corners = np.ascontiguousarray(corners, np.int64).reshape(-1, 2)
    win, s = int(params.window_px), int(params.search_px)
    check_corners(corners, dsar.shape[:2], win, s)
    return _structural_volume_kernel(np.ascontiguousarray(dsar, np.float32),
                                     np.ascontiguousarray(dopt, np.float32),
                                     np.ascontiguousarray(mask, np.bool_), corners, win, s)


# ------------------------------------------------------------------------- reference


def best_offsets(volume: np.ndarray, search_px: int, *, maximum: bool) -> np.ndarray:
    """Best (dr, dc) [px] of each (n, S, S) volume, (n, 2) int64; ties: first in scan order."""
    flat = volume.reshape(volume.shape[0], -1)
    idx = flat.argmax(axis=1) if maximum else flat.argmin(axis=1)
    side = volume.shape[1]
    return np.stack([idx // side, idx % side], axis=1).astype(np.int64) - int(search_px)


def hit_share(offsets: np.ndarray, true_offset=(0, 0),
              tolerance_px: int = HIT_TOLERANCE_PX) -> float:
    """Share [-] of best offsets ((n, 2) int (dr, dc) [px]) within ``tolerance_px`` of
    ``true_offset`` on both axes; NaN when n = 0."""
    off = np.asarray(offsets, np.int64).reshape(-1, 2)
    if off.shape[0] == 0:
        return float("nan")
    dist = np.abs(off - np.asarray(true_offset, np.int64).reshape(1, 2))
    return float(np.mean(np.all(dist <= int(tolerance_px), axis=1)))


def window_matchability(sar: np.ndarray, optical: np.ndarray, mask: np.ndarray | None = None, *,
                        true_offset: tuple[int, int] = (0, 0),
                        params: MatchabilityParams = PROTOCOL,
                        structural: bool | StructuralParams = False) -> Matchability:
    """Window matchability of a co-registered SAR-optical pair (protocol: module docstring).

    Parameters
    ----------
    sar, optical : (H, W) float arrays on one grid; SAR pixel (r, c) shows what optical pixel
        (r + dr, c + dc) shows, (dr, dc) = ``true_offset``.
    mask : (H, W) bool, pixels seen by / valid in both sensors (None: all); non-finite
        pixels of either image are removed from it.
    true_offset : (dr, dc) [px], the truth hits are counted against.
    params : grid and hit rule (defaults: the protocol).
    structural : also measure the structural cost (the CFOG descriptor; a 1024 x 1024 px
        pair on 2 cores: 7.5 s more than census and MI's 2.9 s): True with the matcher's
        default descriptor (STRUCTURAL), or the descriptor's StructuralParams.

    Returns
    -------
    :class:`Matchability`.

    Raises
    ------
    InputError : shapes differ, a flat image, or no window with enough mask pixels.
    """
    sar, optical, mask = _check_pair(sar, optical, mask)
    sar8 = stretch_to_uint8(sar, mask)
    opt8 = stretch_to_uint8(optical, mask)
    corners = window_corners(mask, params)
    if corners.shape[0] == 0:
        raise InputError(f"no {params.window_px} px window of the {sar.shape} image has "
                         f">= {params.min_mask_fraction:.0%} of its pixels in the mask (mask "
                         f"share {mask.mean():.1%}; the image needs >= "
                         f"{params.window_px + 2 * params.search_px} px per side)", field="mask")
    census_vol, mi_vol = cost_volumes(sar8, opt8, mask, corners, params)
    c_off = best_offsets(census_vol, params.search_px, maximum=False)
    m_off = best_offsets(mi_vol, params.search_px, maximum=True)
    truth = (int(true_offset[0]), int(true_offset[1]))
    tol = params.hit_tolerance_px
    s_off = s_share = None
    sp = structural if isinstance(structural, StructuralParams) else STRUCTURAL
    if structural:
        dsar, dopt = structural_descriptors(sar8, opt8, sp)
        struct_vol = structural_volume(dsar, dopt, mask, corners, params)
        s_off = best_offsets(struct_vol, params.search_px, maximum=False)
        s_share = hit_share(s_off, truth, tol)
    res = Matchability(census=hit_share(c_off, truth, tol), mi=hit_share(m_off, truth, tol),
                       windows=int(corners.shape[0]), true_offset=truth, params=params,
                       corners=corners, census_offset=c_off, mi_offset=m_off,
                       structural=s_share, structural_offset=s_off, structural_params=sp)
    logger.info("matchability census %.3f, MI %.3f, structural %s over %d windows", res.census,
                res.mi, "-" if s_share is None else f"{s_share:.3f}", res.windows)
    return res


def summary(result: Matchability) -> dict:
    """JSON-ready figures and protocol of a :class:`Matchability` (structural_matchability
    None, and no structural protocol, when it was not measured)."""
    p = result.params
    side = 2 * p.search_px + 1
    st = result.structural_params
    sp = {k: v for k, v in asdict(st).items() if not k.endswith("_gradient")}
    extra = {} if result.structural is None else {"structural": {
        "sar_gradient": st.ref_gradient, "optical_gradient": st.other_gradient,
        **sp, "cost": "mean over the window of (1 - r) / 2"}}
    return {
        "census_matchability": result.census,
        "mi_matchability": result.mi,
        "structural_matchability": result.structural,
        "windows": result.windows,
        "protocol": {
            **asdict(p),
            "grid_origin_px": p.search_px,
            "true_offset": list(result.true_offset),
            "stretch_percentiles": list(STRETCH_PERCENTILES),
            "census_window": list(CENSUS_WINDOW),
            "census_bits": CENSUS_WINDOW[0] * CENSUS_WINDOW[1] - 1,
            "census_rule": "neighbour < centre",
            "mi_bins": MI_BINS,
            "mi_bin_width_dn": MI_BIN_WIDTH,
            "chance_level": (2 * p.hit_tolerance_px + 1) ** 2 / side**2,
            **extra,
        },
    }
