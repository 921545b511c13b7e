"""saropt.tiling.layout: layouts partition the image, merges are seamless and duplicate-free,
and tiled semi-global matching equals the untiled one with the default overlap."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from saropt import tiling
from saropt.errors import InputError

#: SGM winners that may differ between a tiled and an untiled run inside the overlap
#: zone (within `overlap` px of an inner core border): a tile border is an artificial
#: path start, so an occasional tie can flip there [fraction of those pixels].
SGM_BORDER_TOLERANCE = 0.002


@settings(max_examples=60, deadline=None)
@given(
    rows=st.integers(1, 700), cols=st.integers(1, 700),
    size=st.integers(16, 300), overlap=st.integers(0, 80),
    align=st.sampled_from([1, 2, 4, 8]),
)
def test_layout_cores_partition_the_image(rows, cols, size, overlap, align):
    tiles = tiling.tile_layout((rows, cols), size, overlap, align=align)
    tiling.check_partition((rows, cols), tiles)  # raises unless exactly one core per pixel
    names = [t.name for t in tiles]
    assert len(set(names)) == len(names)
    for t in tiles:
        r0, r1, c0, c1 = t.core
        o0, o1, q0, q1 = t.outer
        # the outer window is the core grown by the overlap, clipped to the image
        assert (o0, o1, q0, q1) == (max(0, r0 - overlap), min(rows, r1 + overlap),
                                    max(0, c0 - overlap), min(cols, c1 + overlap))
        # inner core edges sit on the hierarchy alignment; no core is wider than asked
        # (up to the alignment rounding and joining) and none thinner than MIN_CORE_PX unless the image is
        for e, n in ((r0, rows), (r1, rows), (c0, cols), (c1, cols)):
            assert e in (0, n) or e % align == 0
        # a would-be core thinner than MIN_CORE_PX is joined to its neighbour
        longest = size + align + tiling.MIN_CORE_PX
        assert r1 - r0 <= longest and c1 - c0 <= longest
        assert r1 - r0 >= min(rows, tiling.MIN_CORE_PX) and c1 - c0 >= min(cols, tiling.MIN_CORE_PX)


def test_layout_counts_and_round_trip():
    tiles = tiling.tile_layout((2000, 3000), 1024, 64, align=8)
    assert len(tiles) == 2 * 3
    assert {t.core_shape for t in tiles} == {(1000, 1000)}
    shape, back = tiling.layout_from_dict(tiling.layout_to_dict((2000, 3000), tiles, overlap_px=64))
    assert shape == (2000, 3000) and back == tiles
    # an image smaller than one tile is one tile without overlap
    (only,) = tiling.tile_layout((100, 50), 1024, 64)
    assert only.core == only.outer == (0, 100, 0, 50)


def test_layout_record_that_does_not_partition_is_refused():
    tiles = tiling.tile_layout((100, 100), 50, 4)
    record = tiling.layout_to_dict((100, 100), tiles[:-1])
    with pytest.raises(InputError, match="partition"):
        tiling.layout_from_dict(record)
    with pytest.raises(InputError, match="tile_size"):
        tiling.tile_layout((100, 100), 4, 0)


def test_overlap_from_search_range_and_context():
    # 41 hypotheses (+-20 m at 1 m), census 7 x 9 -> half 4, context 32: 77 -> aligned to 8: 80
    assert tiling.overlap_px(41, window=(7, 9), levels=4, sgm_context_px=32) == 80
    assert tiling.overlap_px(41, window=(7, 9), levels=1, sgm_context_px=32) == 41 + 4 + 32
    assert tiling.overlap_px(1, window=(1, 1), levels=1, sgm_context_px=0) == 1
    with pytest.raises(InputError):
        tiling.overlap_px(0)


def test_merge_of_crops_is_the_untiled_array():
    rng = np.random.default_rng(7)
    full = rng.normal(size=(3, 257, 311)).astype(np.float32)  # bands, rows, cols
    tiles = tiling.tile_layout(full.shape[1:], 64, 13, align=4)
    merged = tiling.merge_rasters(full.shape[1:], tiles, [tiling.crop(full, t) for t in tiles], fill=np.nan)
    np.testing.assert_array_equal(merged, full)


def test_merge_of_a_local_filter_is_seamless():
    """A windowed operation computed per tile equals the untiled one when the window
    half-size fits in the overlap: merging takes each pixel from its core."""
    rng = np.random.default_rng(3)
    full = rng.normal(size=(200, 230))
    window = 9
    untiled = ndimage.uniform_filter(full, window, mode="nearest")
    tiles = tiling.tile_layout(full.shape, 48, window // 2)
    parts = [ndimage.uniform_filter(tiling.crop(full, t), window, mode="nearest") for t in tiles]
    merged = tiling.merge_rasters(full.shape, tiles, parts)
    np.testing.assert_allclose(merged, untiled, rtol=0, atol=1e-12)
    # with no overlap the seams show: the test above can fail
    parts0 = [ndimage.uniform_filter(tiling.crop(full, t), window, mode="nearest")
              for t in tiling.tile_layout(full.shape, 48, 0)]
    merged0 = tiling.merge_rasters(full.shape, tiling.tile_layout(full.shape, 48, 0), parts0)
    assert np.abs(merged0 - untiled).max() > 1e-3


def test_merge_refuses_wrong_shapes():
    tiles = tiling.tile_layout((50, 50), 25, 2)
    with pytest.raises(InputError, match="outer window shape"):
        tiling.merge_rasters((50, 50), tiles, [np.zeros((3, 3))] * len(tiles))


def test_point_cloud_merge_keeps_each_sar_pixel_once():
    shape = (90, 120)
    tiles = tiling.tile_layout(shape, 40, 7)
    clouds = []
    for t in tiles:  # one point per SAR pixel of the outer window, positions tile-local
        rr, cc = np.mgrid[0:t.outer_shape[0], 0:t.outer_shape[1]]
        r_full, c_full = rr + t.outer[0], cc + t.outer[2]
        xyz = np.column_stack([c_full.ravel() * 1.0, -r_full.ravel() * 1.0, np.zeros(rr.size)])
        clouds.append((xyz, {"sar_row": rr.ravel().astype(np.float32) + 0.3,
                             "sar_col": cc.ravel().astype(np.float32) - 0.4}))
    xyz, extra = tiling.merge_point_clouds(tiles, clouds, local=True)
    assert len(xyz) == shape[0] * shape[1]
    pix = np.floor(extra["sar_row"] + 0.5).astype(int) * shape[1] + np.floor(extra["sar_col"] + 0.5).astype(int)
    assert np.unique(pix).size == pix.size  # no duplicated SAR pixel
    np.testing.assert_allclose(xyz[:, 0], np.floor(extra["sar_col"] + 0.5))  # the right points kept
    with pytest.raises(InputError, match="sar_row"):
        tiling.merge_point_clouds(tiles[:1], [(xyz[:1], {"x": np.zeros(1)})])


def test_border_mask_marks_only_inner_borders():
    tiles = tiling.tile_layout((100, 100), 50, 5)
    mask = tiling.border_mask((100, 100), tiles, 3)
    assert mask[47:53, :].all() and mask[:, 47:53].all()
    assert not mask[:3, 10].any() and not mask[10, :3].any() and not mask[20, 20]


def test_tiled_sgm_equals_untiled_with_the_default_overlap():
    """Semi-global aggregation (16 paths) over a noisy cost volume of a smooth surface:
    winners computed per tile with overlap_px(D) equal the untiled winners away from tile
    borders, and within SGM_BORDER_TOLERANCE near them; with no overlap they do not."""
    sgm = pytest.importorskip("saropt.matching.sgm")
    rng = np.random.default_rng(0)
    rows, cols, ndisp = 200, 230, 21
    yy, xx = np.mgrid[0:rows, 0:cols]
    true = np.round(10 + 8 * np.sin(xx / 40) * np.cos(yy / 55)).astype(int)
    cost = np.abs(np.arange(ndisp)[None, None] - true[..., None]) * 60 + rng.integers(0, 400, (rows, cols, ndisp))
    cost = np.minimum(cost, 1000).astype(np.uint16)
    p1, p2 = 60, 400

    def winners(c):
        return sgm.aggregate_paths(np.ascontiguousarray(c), p1, p2, paths=16).argmin(-1)

    untiled = winners(cost)
    overlap = tiling.overlap_px(ndisp, window=(1, 1), levels=1)
    tiles = tiling.tile_layout((rows, cols), 96, overlap)
    assert len(tiles) > 1
    merged = tiling.merge_rasters((rows, cols), tiles, [winners(cost[t.outer_slices]) for t in tiles])
    near = tiling.border_mask((rows, cols), tiles, overlap)
    np.testing.assert_array_equal(merged[~near], untiled[~near])
    assert np.mean(merged[near] != untiled[near]) <= SGM_BORDER_TOLERANCE
    # without overlap the tile borders change the result: the comparison above can fail
    tiles0 = tiling.tile_layout((rows, cols), 96, 0)
    merged0 = tiling.merge_rasters((rows, cols), tiles0, [winners(cost[t.outer_slices]) for t in tiles0])
    assert np.mean(merged0 != untiled) > SGM_BORDER_TOLERANCE
