"""The structural (CFOG) descriptor and cost of saropt.matching.structural: hand-computed
descriptors of straight edges, a plain numpy / scipy descriptor, the invariances the
SAR-optical cost relies on (contrast reversal, multiplicative gain), the cost kernel and the
epipolar cost volume against numpy references, rectified matching across a contrast
reversal, and tiled against untiled epipolar matching."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from saropt import tiling
from saropt.matching import match_rectified, mi
from saropt.matching.costs import COST_SCALE
from saropt.matching.epipolar_volume import EpipolarLevel, _level_coef, match_epipolar, warp_slice
from saropt.matching.hierarchy import SGMParams
from saropt.matching.projection_grid import fit_projection_grid
from saropt.matching.structural import (
    FILL_BLOCK_PX,
    local_fill,
    FLAT_NORM,
    ROEWA_FLOOR,
    StructuralParams,
    add_structural_cost,
    descriptor_from_gradient,
    dog_gradient,
    roewa_gradient,
    structural_cost_reference,
    structural_descriptor,
)
from tests.conftest import SMALL_SGM
from tests.matching.conftest import TiltedCamera, texture

SEED = 40
#: float32 descriptor (OpenCV filters, numba) against the float64 numpy / scipy reference;
#: a descriptor component is in [-1, 1]; measured 4e-6 on these images [-]
DESC_ATOL = 1e-5
#: a step edge's descriptor against its |cos| profile: 10 px from the edge the gradient is
#: 1e-4 of its peak and the filters' float32 rounding across the edge tilts it; measured
#: 2e-5 [-]
EDGE_ATOL = 1e-4
#: float32 gradients against their float64 references [log ratio or grey / px]; measured
#: 4e-7 (ROEWA) and 2e-7 (DoG) on these images, relative to the largest gradient
GRAD_ATOL = 1e-5
#: descriptor of I and of 10 I (ROEWA) or of I and max - I (DoG): float32 rounding of the
#: filters, amplified by the normalisation; measured 7e-6 and 7e-6 [-]
INVARIANCE_ATOL = 1e-4
#: ROEWA of I against 1/I on a speckled texture: the weighted mean of 1/I is not 1 / the
#: weighted mean of I, so the gradient changes sign only where each side of the pixel is
#: uniform (a straight step edge: exact); measured mean correlation 0.70 on the speckled
#: texture below [-]
ROEWA_RECIPROCAL_MEAN_R = 0.6
#: rectified pair with a contrast reversal: shares of the 80 x 88 px core (columns 16 px
#: from each side) within 1 px of the truth, measured structural 0.82 (valid 0.90),
#: census 0.00 (census bits all flip: the truth is its worst hypothesis), structural_census
#: 0.00 (census decides), MI 1.00 (invariant to any one-to-one grey mapping)
REVERSAL_STRUCTURAL_MIN = 0.6
REVERSAL_CENSUS_MAX = 0.05
#: tiled against untiled epipolar matching: the bounds tests/workflow/test_tiled_workflow.py sets
#: for census (HEIGHT_TOL_M, HEIGHT_DIFF_SHARE, VALIDITY_DIFF_SHARE). Measured here on
#: 6 tiles of a 192 x 256 px reference: census 0 / 0 (identical), structural validity
#: 0.20 %, |dh| > 0.1 m 0.18 % (every tile fits its own projection grid, whose 0.002 px
#: interpolation error moves the continuous structural cost, where census bits do not flip)
HEIGHT_TOL_M = 0.1
HEIGHT_DIFF_SHARE = 0.01
VALIDITY_DIFF_SHARE = 0.02


# ----------------------------------------------------------------------------- references
def orientation_profile(channels: np.ndarray) -> np.ndarray:
    """Steps 3 (across orientation) and 4 of the descriptor on (..., n) channels, numpy:
    [1, 2, 1] / 4 circular, minus the mean, over the L2 norm (zero below FLAT_NORM)."""
    s = 0.25 * np.roll(channels, 1, -1) + 0.5 * channels + 0.25 * np.roll(channels, -1, -1)
    s = s - s.mean(-1, keepdims=True)
    norm = np.linalg.norm(s, axis=-1, keepdims=True)
    return np.where(norm >= FLAT_NORM, s / np.maximum(norm, FLAT_NORM), 0.0)


def descriptor_reference(gx, gy, n_orient=9, spatial_sigma_px=1.0):
    """Steps 2-4 in float64 with scipy: |gx cos t + gy sin t|, a Gaussian with OpenCV's
    reach (4 sigma) and reflected border, then :func:`orientation_profile`."""
    theta = np.arange(n_orient) * np.pi / n_orient
    ch = np.abs(gx[..., None] * np.cos(theta) + gy[..., None] * np.sin(theta))
    ch = np.stack([ndimage.gaussian_filter(ch[..., i], spatial_sigma_px, mode="reflect",
                                           truncate=4.0) for i in range(n_orient)], -1)
    return orientation_profile(ch)


def dog_reference(img, sigma_px=1.0):
    """Derivative of Gaussian by scipy (same kernel: reach 4 sigma, reflected border)."""
    img = np.asarray(img, np.float64)
    kw = dict(mode="reflect", truncate=4.0)
    return (ndimage.gaussian_filter(img, sigma_px, order=(0, 1), **kw),
            ndimage.gaussian_filter(img, sigma_px, order=(1, 0), **kw))


def roewa_reference(img, alpha_px=2.0):
    """ROEWA by its definition: log of the exp(-|k| / alpha)-weighted mean of the pixels
    after over that before (k = 1..4 alpha), two-sided exponential mean across."""
    img = np.asarray(img, np.float64)
    half = int(np.ceil(4.0 * alpha_px))
    k = np.arange(-half, half + 1)
    w = np.exp(-np.abs(k) / alpha_px)
    two = w / w.sum()
    one = np.where(k > 0, w, 0.0) / w[k > 0].sum()
    pad = np.pad(img, half, mode="symmetric")       # OpenCV's BORDER_REFLECT
    h, wd = img.shape

    def filt(wr, wc):                                # sum_ij wr[i] wc[j] img[r + i, c + j]
        out = np.zeros((h, wd))
        for i, a in zip(k, wr):
            for j, b in zip(k, wc):
                if a and b:
                    out += a * b * pad[half + i:half + i + h, half + j:half + j + wd]
        return out

    gx = np.log(filt(two, one) / filt(two, one[::-1]))
    gy = np.log(filt(one, two) / filt(one[::-1], two))
    return gx, gy


def _grey(shape, seed, sigma_px=1.0):
    """An optical-like grey texture in [0, 255], float32."""
    t = ndimage.gaussian_filter(np.random.default_rng(seed).random(shape), sigma_px)
    return (255.0 * (t - t.min()) / np.ptp(t)).astype(np.float32)


def _speckled(shape, seed, looks=4.0):
    """A SAR-like intensity: a smooth positive texture times gamma speckle of ``looks``."""
    rng = np.random.default_rng(seed)
    t = ndimage.gaussian_filter(rng.random(shape), 2.0)
    t = 1.0 + 9.0 * (t - t.min()) / np.ptp(t)
    return (t * rng.gamma(looks, 1.0 / looks, shape)).astype(np.float32)


# ----------------------------------------------------------------------------- (a) by hand
def test_channels_of_a_constant_gradient_are_abs_cosines():
    """A constant gradient of direction phi: channel i is |cos(theta_i - phi)| everywhere
    (the spatial Gaussian keeps a constant), theta_i = i pi / n; the descriptor is that
    profile smoothed across orientation, centred and normalised."""
    n = 8
    theta = np.arange(n) * np.pi / n
    for phi, peak in ((0.0, 0), (np.pi / 2, 4), (np.pi / 4, 2), (-np.pi / 4, 6)):
        gx = np.full((10, 12), 3.0 * np.cos(phi), np.float32)
        gy = np.full((10, 12), 3.0 * np.sin(phi), np.float32)
        d = descriptor_from_gradient(gx, gy, n_orient=n)
        expected = orientation_profile(np.abs(np.cos(theta - phi)))
        np.testing.assert_allclose(d, np.broadcast_to(expected, d.shape), atol=DESC_ATOL)
        assert np.all(d.argmax(-1) == peak)
    # pure gx, n = 9: |cos(0)|, |cos(20 deg)|, ... ; after [1, 2, 1] / 4 channel 0 is
    # (|cos 160| + 2 |cos 0| + |cos 20|) / 4 = (2 cos 20 + 2) / 4, minus the mean
    theta9 = np.arange(9) * np.pi / 9
    d = descriptor_from_gradient(np.ones((4, 4), np.float32), np.zeros((4, 4), np.float32))
    s = (2 * np.cos(np.pi / 9) + 2) / 4
    mean = np.abs(np.cos(theta9)).mean()                 # smoothing keeps the mean
    c = 0.25 * np.roll(np.abs(np.cos(theta9)), 1) + 0.5 * np.abs(np.cos(theta9)) \
        + 0.25 * np.roll(np.abs(np.cos(theta9)), -1)
    assert d[0, 0, 0] == pytest.approx((s - mean) / np.linalg.norm(c - mean), abs=DESC_ATOL)


@pytest.mark.parametrize("gradient", ["dog", "roewa"])
def test_step_edges_peak_at_their_gradient_direction(gradient):
    """A vertical step edge (columns 0..7 dark, 8.. bright) has only gx: its largest
    channel is theta = 0; a horizontal one (rows) only gy: theta = pi / 2 (channel 4 of 8).
    Every pixel's vector is the profile of |cos theta| (|sin theta|), or zero beyond the
    reach of the edge (the last columns: flat)."""
    n = 8
    theta = np.arange(n) * np.pi / n
    p = StructuralParams(n_orient=n)
    vertical = np.full((16, 20), 2.0, np.float32)
    vertical[:, 8:] = 8.0
    for img, profile, peak, axis in ((vertical, np.abs(np.cos(theta)), 0, 1),
                                     (vertical.T.copy(), np.abs(np.sin(theta)), 4, 0)):
        d = structural_descriptor(img, gradient=gradient, params=p)
        seen = np.linalg.norm(d, axis=-1) > 0
        assert np.take(seen, np.arange(2, 14), axis=axis).all()   # 6 px either side
        assert np.all(d.argmax(-1)[seen] == peak)
        np.testing.assert_allclose(d[seen], np.broadcast_to(orientation_profile(profile),
                                                            d[seen].shape), atol=EDGE_ATOL)
        assert np.all(d[~seen] == 0.0)


@pytest.mark.parametrize("gradient", ["dog", "roewa"])
def test_descriptor_equals_numpy_reference(gradient):
    """Gradient against its definition (scipy / explicit sums), then the projected
    channels through the same steps in numpy; every vector zero-mean with unit norm."""
    img = _speckled((40, 48), SEED) if gradient == "roewa" else \
        _grey((40, 48), SEED)
    gx, gy = (roewa_gradient(img) if gradient == "roewa" else dog_gradient(img))
    rx, ry = (roewa_reference(img) if gradient == "roewa" else dog_reference(img))
    scale = np.abs(rx).max()
    np.testing.assert_allclose(gx, rx, atol=GRAD_ATOL * scale)
    np.testing.assert_allclose(gy, ry, atol=GRAD_ATOL * scale)
    d = structural_descriptor(img, gradient=gradient)
    np.testing.assert_allclose(d, descriptor_reference(rx, ry), atol=DESC_ATOL)
    assert d.shape == (40, 48, 9) and d.dtype == np.float32
    np.testing.assert_allclose(d.sum(-1), 0.0, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0, atol=1e-5)


@pytest.mark.parametrize("shape", [(4, 4), (5, 31), (40, 48)])
@pytest.mark.parametrize("sigma", [1.0, 1.5, 3.0])
def test_fused_descriptor_equals_numpy_reference_at_every_scale(shape, sigma):
    """The fused row kernel (ring of channel rows, separable Gaussian, orientation smoothing
    and normalisation) against the scipy reference, at several spatial sigmas and on images
    smaller than the kernel (the reflected border folds more than once)."""
    img = _grey(shape, SEED + 6)
    rx, ry = dog_reference(img)
    d = descriptor_from_gradient(rx.astype(np.float32), ry.astype(np.float32),
                                 spatial_sigma_px=sigma)
    np.testing.assert_allclose(d, descriptor_reference(rx, ry, spatial_sigma_px=sigma),
                               atol=DESC_ATOL)


def _fill_reference(image, ok, sigma_px=4.0):
    """local_fill on the whole image at once, scipy (normalised convolution)."""
    kw = dict(mode="reflect", truncate=4.0)
    num = ndimage.gaussian_filter(np.where(ok, image, 0.0).astype(np.float64), sigma_px, **kw)
    den = ndimage.gaussian_filter(ok.astype(np.float64), sigma_px, **kw)
    return np.where(ok, image, np.where(den > 1e-6, num / np.maximum(den, 1e-6), 0.0))


def test_local_fill_in_blocks_equals_the_whole_image_fill():
    """The fill computed only in the blocks that hold an invalid pixel (each with the
    kernel's reach) is the whole image's normalised convolution: a hole, strips along two
    borders (blocks on both sides of the image), scattered pixels (the whole-image branch),
    a block-sized image; valid pixels unchanged."""
    rng = np.random.default_rng(SEED)
    h, w = 3 * FILL_BLOCK_PX + 17, 2 * FILL_BLOCK_PX + 5
    img = _grey((h, w), SEED + 7)
    hole = np.ones((h, w), bool)
    hole[70:95, 60:100] = False
    strips = np.ones((h, w), bool)
    strips[:, :9] = False
    strips[-4:, :] = False
    for ok in (hole, strips, rng.random((h, w)) > 0.02, hole[:40, :50]):
        im = img[:ok.shape[0], :ok.shape[1]]
        out = local_fill(im, ok)
        np.testing.assert_array_equal(out[ok], im[ok])
        np.testing.assert_allclose(out, _fill_reference(im, ok), atol=1e-3)   # grey 0-255


@pytest.mark.parametrize("gradient", ["dog", "roewa"])
def test_flat_image_gives_the_zero_vector(gradient):
    d = structural_descriptor(np.full((12, 14), 7.0, np.float32), gradient=gradient)
    assert np.all(d == 0.0)


# ----------------------------------------------------------------------------- (b), (c)
def test_dog_is_invariant_to_contrast_reversal():
    img = _grey((48, 56), SEED + 1)
    a = structural_descriptor(img, gradient="dog")
    b = structural_descriptor(img.max() - img, gradient="dog")
    np.testing.assert_allclose(a, b, atol=INVARIANCE_ATOL)


def test_roewa_reciprocal_flips_the_gradient_sign_on_edges_only():
    """The descriptor folds the gradient sign exactly: (gx, gy) and (-gx, -gy) give the
    same vectors. ROEWA of 1/I is -ROEWA of I where each side of the pixel is uniform
    (a straight step: descriptor equal), not in general (E[1/I] != 1/E[I]): on speckle the
    two descriptors only correlate (ROEWA_RECIPROCAL_MEAN_R)."""
    img = _speckled((48, 56), SEED + 2)
    gx, gy = roewa_gradient(img)
    np.testing.assert_array_equal(descriptor_from_gradient(gx, gy),
                                  descriptor_from_gradient(-gx, -gy))
    step = np.full((16, 20), 2.0, np.float32)
    step[:, 8:] = 8.0
    # within 6 px of the edge (columns 2..13): beyond it the gradient is float32 rounding
    # (about 1e-7 of log 4), which the normalisation makes a unit vector or, under
    # FLAT_NORM, the zero vector, at random between I and 1/I
    near = (slice(None), slice(2, 14))
    np.testing.assert_allclose(structural_descriptor(step, gradient="roewa")[near],
                               structural_descriptor(1 / step, gradient="roewa")[near],
                               atol=INVARIANCE_ATOL)
    sx, _ = roewa_gradient(step)
    rx, _ = roewa_gradient(1 / step)
    assert sx[0, 7] == pytest.approx(np.log(4.0)) and rx[0, 7] == pytest.approx(-np.log(4.0))
    r = np.sum(structural_descriptor(img, gradient="roewa")
               * structural_descriptor(1 / img, gradient="roewa"), -1)
    assert r.mean() > ROEWA_RECIPROCAL_MEAN_R


def test_roewa_is_invariant_to_a_multiplicative_gain():
    img = _speckled((48, 56), SEED + 3)
    for a, b in zip(roewa_gradient(img), roewa_gradient(10.0 * img)):
        np.testing.assert_allclose(a, b, atol=GRAD_ATOL)
    np.testing.assert_allclose(structural_descriptor(img, gradient="roewa"),
                               structural_descriptor(10.0 * img, gradient="roewa"),
                               atol=INVARIANCE_ATOL)


# ----------------------------------------------------------------------------- (d) kernel
def _random_descriptors(shape, n, rng):
    d = rng.normal(size=(*shape, n))
    d -= d.mean(-1, keepdims=True)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    d[0, 0] = 0.0                                        # a flat pixel: r = 0, cost 1/2
    return d.astype(np.float32)


def test_structural_cost_kernel_equals_reference():
    rng = np.random.default_rng(SEED)
    h, w, n, nd = 13, 17, 9, 3
    dref, dother = _random_descriptors((h, w), n, rng), _random_descriptors((h, w), n, rng)
    dother[1, 1] = dref[1, 1]                            # r = 1: cost 0
    dother[1, 2] = -dref[1, 2]                           # r = -1: the whole weight
    ok = rng.random((h, w)) > 0.2
    ref_valid = rng.random((h, w)) > 0.2
    ok[1, 1:3] = ref_valid[1, 1:3] = ref_valid[0, 0] = ok[0, 0] = True
    out = rng.integers(0, 600, (h, w, nd)).astype(np.uint16)
    before = out.copy()
    weight = 0.7
    add_structural_cost(out, 1, dref, dother, ok, ref_valid, weight, float(COST_SCALE))
    inc = structural_cost_reference(dref, dother, ok, ref_valid, weight, COST_SCALE)
    expected = before[:, :, 1] + np.floor(inc + 0.5)     # rounded half up
    # float32 products in the kernel, float64 in the reference: a rounding can differ
    # only where the increment sits on a half
    tie = np.abs(inc - np.floor(inc) - 0.5) < 1e-4
    assert np.all((out[:, :, 1] == expected) | tie)
    np.testing.assert_array_equal(out[:, :, [0, 2]], before[:, :, [0, 2]])
    np.testing.assert_array_equal(out[:, :, 1][~(ok & ref_valid)],
                                  before[:, :, 1][~(ok & ref_valid)])
    assert out[1, 1, 1] == before[1, 1, 1]                          # (1 - 1) / 2 = 0
    assert out[1, 2, 1] == before[1, 2, 1] + round(weight * COST_SCALE)   # (1 + 1) / 2
    assert out[0, 0, 1] == before[0, 0, 1] + round(weight * COST_SCALE / 2)
    # saturates at the uint16 maximum instead of wrapping
    full = np.full((h, w, 1), 65000, np.uint16)
    add_structural_cost(full, 0, dref, -dref, np.ones((h, w), bool), np.ones((h, w), bool),
                        1.0, float(COST_SCALE))
    assert full.max() == 65535 and full[1:].min() == 65535


# ----------------------------------------------------------------------------- (e) volume
def _epipolar_level(other_shape=(100, 130), other_hole=True, window=None):
    """One level of the epipolar matcher on the TiltedCamera pair of
    tests/matching/test_epipolar_volume.py (15 hypotheses of 0.5 m from 16 m), reference nodata
    (5 % of the pixels) and optionally an other-image nodata hole; with the default
    other shape some hypotheses leave the other image. ``window``: (rows, cols) slices of
    the reference to build the level on (coefficients cropped from the whole level's)."""
    ref = TiltedCamera(1.0, 0.0, 0.0, shape=(40, 52))
    other = TiltedCamera(0.5, -1.0, 0.3, q=1e-4, shape=other_shape, x0=-10.0, y0=10.0)
    rng = np.random.default_rng(SEED)
    other_img = texture(other.shape, 3).astype(np.float32)
    ref_img = _speckled(ref.shape, SEED + 4)
    ref_valid = rng.random(ref.shape) > 0.05
    other_valid = np.ones(other.shape, bool)
    if other_hole:
        other_valid[40:55, 60:80] = False
    grid = fit_projection_grid(ref, other, ref.shape, 0.0, 40.0)
    q = mi.quantisation(ref_img, ref_valid, 32)
    coef = _level_coef(grid, ref.shape, 1)
    sl = (slice(None), slice(None)) if window is None else window
    h0 = np.full(ref.shape, 16.0)
    return EpipolarLevel(ref_img[sl], ref_valid[sl], other_img, other_valid,
                         np.ascontiguousarray(coef[sl]), h0[sl], 0.5, 15, grid.h_mid,
                         grid.h_half, q, q, 32)


@pytest.fixture(scope="module")
def epipolar_level():
    return _epipolar_level()


def test_epipolar_structural_volume_equals_numpy_reference(epipolar_level):
    """Cost "structural": for each hypothesis k the other image warped at k, its DoG
    descriptor against the reference's ROEWA one, round(COST_SCALE (1 - r) / 2); COST_SCALE
    where the warp has no data, 0 where the reference has none."""
    lev = epipolar_level
    sp = StructuralParams()
    cost = lev.cost_volume(0.0, 0.0, None, (5, 5), w_struct=1.0, structural=sp)
    assert cost.shape == (*lev.shape, lev.n_hyp) and cost.dtype == np.uint16
    # the library's ROEWA nodata: the floor intensity
    dref = descriptor_reference(*roewa_reference(np.where(lev.ref_valid, lev.ref, ROEWA_FLOOR)))
    n_ties = n_out = 0
    for k in range(lev.n_hyp):
        img, ok = lev.warped(k)
        # the library's DoG nodata fill: the local Gaussian mean of the valid pixels
        dk = descriptor_reference(*dog_reference(local_fill(img, ok) if not ok.all() else img))
        r = np.sum(dref * dk, -1)
        exact = np.floor(COST_SCALE * (1.0 - r) / 2.0 + 0.5)
        expected = np.where(ok, exact, COST_SCALE)
        expected = np.where(lev.ref_valid, expected, 0)
        # float32 descriptors (DESC_ATOL) move the cost by up to COST_SCALE * DESC_ATOL
        diff = np.abs(cost[:, :, k].astype(float) - expected)
        assert diff.max() <= 1, k
        n_ties += int((diff > 0).sum())
        n_out += int((~ok & lev.ref_valid).sum())
        # and exactly the library's own descriptor through the numpy cost reference
        lib = structural_descriptor(img, ok, gradient="dog", params=sp)
        inc = structural_cost_reference(lev.ref_descriptor(sp), lib, ok, lev.ref_valid, 1.0,
                                        COST_SCALE)
        tie = np.abs(inc - np.floor(inc) - 0.5) < 1e-4
        want = np.where(ok & lev.ref_valid, np.floor(inc + 0.5),
                        np.where(lev.ref_valid, COST_SCALE, 0))
        assert np.all((cost[:, :, k] == want) | tie), k
    assert n_ties <= 0.01 * cost.size
    assert n_out > 0                                         # the nodata branch was used


#: the descriptor's reach [px]: ROEWA 4 alpha = 8 px (DoG 4 sigma = 4 px), then the spatial
#: Gaussian 4 sigma = 4 px (8 px at sigma 2: the bound kept)
REACH_PX = 16
CUT = (slice(4, 38), slice(6, 50))


def _cut_and_whole(**kw):
    part = _epipolar_level(window=CUT, **kw).cost_volume(0.0, 0.0, None, (5, 5), w_struct=1.0)
    whole = _epipolar_level(**kw).cost_volume(0.0, 0.0, None, (5, 5), w_struct=1.0)[CUT]
    inner = (slice(REACH_PX, part.shape[0] - REACH_PX), slice(REACH_PX, part.shape[1] - REACH_PX))
    return part, whole, inner


def test_epipolar_structural_volume_is_local_where_the_warps_have_data():
    """A cut-out level (the whole level's coefficients cropped) gives the whole volume's
    costs REACH_PX inside its border when every warp has data: what a tile needs of its
    overlap (tiling.overlap_px counts the census half-window, 4 px, plus the SGM context)."""
    part, whole, inner = _cut_and_whole(other_shape=(200, 260), other_hole=False)
    np.testing.assert_array_equal(part[inner], whole[inner])
    assert np.any(part[:4] != whole[:4])                     # the cut border does change costs


def test_epipolar_structural_volume_is_local_near_warps_without_data():
    """dog_gradient fills a warp's nodata with a local mean (saropt.matching.structural.
    local_fill), so a cut-out level's costs equal the whole image's inside the reach, up to
    one cost unit of rounding (the fill's blur reflects at the cut) on a few pixels."""
    part, whole, inner = _cut_and_whole()
    diff = np.abs(part[inner].astype(int) - whole[inner].astype(int))
    assert diff.max() <= 1 and (diff > 0).mean() < 0.01


# ----------------------------------------------------------------------------- (f) rectified
def test_rectified_structural_recovers_a_contrast_reversed_shift():
    """right(x - d) = 255 - left(x) with d = 6 px: the structural cost (ROEWA left, DoG
    right, 8 paths, one level) recovers d for most pixels, census (every bit flipped)
    for none. Measured shares of the core within 1 px: structural 0.82 (valid 0.90),
    census 0.00 (valid 0.58)."""
    d, (h, w) = 6, (80, 120)
    t = 20.0 + 215.0 / 255.0 * _grey((h, w + d), SEED + 5, sigma_px=1.2)
    left = t[:, :w].astype(np.float32)
    right = (255.0 - t[:, d:d + w]).astype(np.float32)      # right(x') = 255 - t(x' + d)
    share = {}
    for cost in ("structural", "census"):
        disp = match_rectified(left, right, 0, 15, cost=cost, **SMALL_SGM)
        core = disp[:, 16:-16]
        share[cost] = float(np.mean(np.isfinite(core) & (np.abs(core - d) <= 1)))
    assert share["structural"] >= REVERSAL_STRUCTURAL_MIN, share
    assert share["census"] <= REVERSAL_CENSUS_MAX, share


# ----------------------------------------------------------------------------- (g) tiled
def test_tiled_epipolar_matching_equals_untiled_within_the_census_bounds():
    """The reference cut into 6 tiles with overlap_px (default SGM context), each matched
    alone with the whole image's height step (px_per_m) and a reference model shifted to
    its window, merged by cores: heights and validity as the untiled run's within the
    bounds tests/workflow/test_tiled_workflow.py sets for census, for census and structural.
    Measured (overlap 73 px): census identical; structural validity differs at 0.20 %,
    |dh| > 0.1 m at 0.18 % of the pixels valid in both."""
    shape = (192, 256)
    ref = TiltedCamera(1.0, 0.0, 0.0, shape=shape)
    other = TiltedCamera(0.5, -1.0, 0.3, q=1e-4, shape=(440, 600), x0=-10.0, y0=10.0)
    truth = np.full(shape, 20.0)
    truth[20:60, 30:80] = 28.0
    truth[100:150, 140:200] = 24.0
    other_img = texture(other.shape, 1).astype(np.float32)
    grid = fit_projection_grid(ref, other, shape, 0.0, 50.0)
    ref_img = np.empty(shape, np.float32)
    ok = np.empty(shape, np.bool_)
    warp_slice(_level_coef(grid, shape, 1), truth, 0.0, 1.0, grid.h_mid, grid.h_half,
               other_img, np.ones(other.shape, bool), ref_img, ok)
    assert ok.all()
    kw = dict(base_height=24.0, halfrange_m=5.0)
    for cost in ("census", "structural"):
        p = SGMParams(**{**SMALL_SGM, "cost": cost})
        whole = match_epipolar(ref_img, other_img, ref, other, params=p, **kw)
        overlap = tiling.overlap_px(whole.n_hyp, window=p.census_window, levels=p.levels)
        tiles = tiling.tile_layout(shape, 96, overlap)
        assert len(tiles) == 6
        heights, valids = [], []
        for t in tiles:
            r0, r1, c0, c1 = t.outer
            model = TiltedCamera(1.0, 0.0, 0.0, shape=(r1 - r0, c1 - c0), x0=float(c0),
                                 y0=-float(r0))
            m = match_epipolar(ref_img[r0:r1, c0:c1], other_img, model, other, params=p,
                               px_per_m=whole.px_per_m, **kw)
            heights.append(m.height)
            valids.append(m.valid)
        height = tiling.merge_rasters(shape, tiles, heights, fill=np.nan)
        valid = tiling.merge_rasters(shape, tiles, valids, fill=False)
        both = valid & whole.valid
        assert both.mean() > 0.7, cost
        validity = np.mean(valid != whole.valid)
        high = np.mean(np.abs(height - whole.height)[both] > HEIGHT_TOL_M)
        assert validity <= VALIDITY_DIFF_SHARE, (cost, validity)
        assert high <= HEIGHT_DIFF_SHARE, (cost, high)


# ----------------------------------------------------------------------------- (h) config
def test_params_from_config_reads_the_descriptor_scales():
    """matching.structural_sigma_px / structural_roewa_alpha_px / structural_dog_sigma_px
    reach SGMParams.structural; the shipped values are StructuralParams()'s."""
    from tests.conftest import config_section
    from saropt.matching.epipolar_volume import params_from_config

    assert params_from_config(config_section("matching"), "structural").structural == \
        StructuralParams()
    cfg = config_section("matching", structural_sigma_px=1.5, structural_roewa_alpha_px=3.0,
                         structural_dog_sigma_px=0.7)
    assert params_from_config(cfg, "structural_census").structural == StructuralParams(
        spatial_sigma_px=1.5, roewa_alpha_px=3.0, dog_sigma_px=0.7)


def test_window_matchability_takes_the_descriptor_parameters():
    """window_matchability(structural=StructuralParams(...)) measures with those scales and
    records them in the summary; structural=True is the default descriptor."""
    from saropt.matchability import summary, window_matchability

    sar = _speckled((120, 120), SEED + 8)
    opt = 255.0 - 20.0 * sar
    default = window_matchability(sar, opt, structural=True)
    sp = StructuralParams(spatial_sigma_px=1.0, roewa_alpha_px=1.0)
    fine = window_matchability(sar, opt, structural=sp)
    assert default.structural_params == StructuralParams() and fine.structural_params == sp
    assert summary(fine)["protocol"]["structural"]["spatial_sigma_px"] == 1.0
