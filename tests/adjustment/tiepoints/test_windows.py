"""Automatic tie points from windows: the block-wise corners (saropt.adjustment.tiepoints.corners) equal
sar_corners / goodFeaturesToTrack (same rows, cols and order) on the study areas' SAR images
and on small synthetic ones; SAR patches and optical resamplings read by windows
(saropt.adjustment.tiepoints.windows) equal the whole-image ones bit for bit; find_tie_points and the
adjustment (saropt.adjustment.pair) gives the same result from readers as from whole images."""

from __future__ import annotations


import numpy as np
import pytest

from saropt.adjustment.tiepoints.corners import block_corners, corner_response, select_spaced
from saropt.errors import InputError
from saropt.io.raster import read_raster, write_raster
from saropt.io.raster_windows import WindowReader
from saropt.adjustment.tiepoints.similarity import smooth_log_amplitude
from saropt.adjustment.tiepoints.windows import (
    ArrayReader,
    WholeOptical,
    WholeSar,
    WindowedOptical,
    WindowedSar,
)
from saropt.adjustment.tiepoints.match import find_tie_points, sar_corners, tie_point_candidates
from tests.adjustment.conftest import (
    CFG,
    H0,
    adjust_outputs,
    make_census_pair,
    write_scene_files,
)
from tests.conftest import REPO_ROOT

#: the study areas' preprocessed SAR images (written by the workflow; skipped when absent)
STUDY_SAR = [REPO_ROOT / "results" / a / "preprocess" / "sar.tif" for a in ("munich", "berlin")]
#: the adjust rule's border for its default template (20) and search (12) [px]
RULE_BORDER_PX = 2 * (20 + 12) + 1
SEED = 38


def _speckle(shape, seed=SEED):
    """Gamma speckle on a blocky scene with a few bright lines (positive float32)."""
    rng = np.random.default_rng(seed)
    scene = np.ones(shape, np.float32)
    for _ in range(40):
        r, c = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        scene[r:r + rng.integers(3, 30), c:c + rng.integers(3, 30)] = rng.uniform(0.2, 20)
    return (scene * rng.gamma(2.0, 0.5, shape)).astype(np.float32)


def _greedy_reference(rows, cols, n, d):
    """O(n^2) greedy spacing: the plain definition select_spaced implements with a grid."""
    taken = []
    for y, x in zip(rows, cols):
        if all((x - tx) ** 2 + (y - ty) ** 2 >= d * d for ty, tx in taken):
            taken.append((y, x))
            if len(taken) == n:
                break
    return np.array(taken, np.int64).reshape(-1, 2)


# ------------------------------------------------------------------------- corners
@pytest.mark.parametrize("path", STUDY_SAR, ids=["munich", "berlin"])
def test_block_corners_equal_sar_corners_on_the_study_areas(path):
    if not path.exists():
        pytest.skip(f"{path} not built (run the workflow's preprocess)")
    img, _ = read_raster(path)
    for smoothing in (0.0, 1.5):
        ref = sar_corners(smooth_log_amplitude(img, smoothing), 200, border_px=RULE_BORDER_PX)
        assert ref[0].size == 200
        with WindowReader(path) as rd:
            for block in (1024, 320):  # 320 does not divide the 1000 x 1500 image
                got = block_corners(rd, rd.shape, 200, border_px=RULE_BORDER_PX,
                                    smoothing_px=smoothing, block_px=block)
                assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])
        # and the candidates the rule takes, from the file
        with WindowReader(path) as rd:
            c_win = tie_point_candidates(rd, 200, sar_smoothing_px=smoothing)
        c_ref = tie_point_candidates(img, 200, sar_smoothing_px=smoothing)
        assert np.array_equal(c_win[0], c_ref[0]) and np.array_equal(c_win[1], c_ref[1])


def test_corner_response_of_a_window_equals_the_whole_image_inside_the_halo():
    img = _speckle((300, 700))
    whole = corner_response(img)
    # a window starting on an aligned column keeps its interior bit for bit
    win = corner_response(img[37:260, 128:520])
    assert np.array_equal(win[16:-16, 16:-16], whole[37 + 16:260 - 16, 128 + 16:520 - 16])


@pytest.mark.parametrize("shape, n, border, min_dist, smoothing, block", [
    ((203, 517), 80, 0, 15.0, 0.0, 64),     # blocks smaller than the image, odd sizes
    ((203, 517), 0, 5, 7.5, 0.0, 128),      # no limit, non-integer spacing
    ((150, 160), 30, 20, 0.5, 2.0, 64),     # no spacing (< 1 px), smoothed
    ((90, 70), 500, 1, 3.0, 1.0, 1024),     # one block, more corners asked than exist
])
def test_block_corners_equal_sar_corners_on_synthetic_images(shape, n, border, min_dist,
                                                             smoothing, block):
    img = _speckle(shape)
    img[5:9, 5:9] = 0.0  # zero and NaN pixels take the smoothing floor
    img[40, 30] = np.nan
    ref = sar_corners(smooth_log_amplitude(img, smoothing), n, border_px=border,
                      min_distance_px=min_dist)
    got = block_corners(ArrayReader(img), img.shape, n, border_px=border,
                        min_distance_px=min_dist, smoothing_px=smoothing, block_px=block)
    assert ref[0].size > 5
    assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])


def test_block_corners_break_ties_as_opencv():
    # a tiled pattern: equal responses at many places, ordered by position (later first)
    rng = np.random.default_rng(SEED)
    img = np.tile(rng.gamma(2.0, 0.5, (32, 32)).astype(np.float32), (5, 7))
    ref = sar_corners(img, 300, min_distance_px=4.0)
    got = block_corners(ArrayReader(img), img.shape, 300, min_distance_px=4.0, block_px=64)
    eig = corner_response(img)
    vals = eig[ref[0].astype(int), ref[1].astype(int)]
    assert np.sum(vals[1:] == vals[:-1]) > 10  # the test really has ties
    assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])


def test_block_corners_empty_mask_and_flat_image():
    img = _speckle((40, 40))
    assert block_corners(ArrayReader(img), img.shape, 10, border_px=20)[0].size == 0
    flat = np.ones((50, 60), np.float32)
    assert sar_corners(flat, 10)[0].size == 0
    assert block_corners(ArrayReader(flat), flat.shape, 10)[0].size == 0


def test_select_spaced_is_the_greedy_definition():
    rng = np.random.default_rng(SEED)
    rows, cols = rng.integers(0, 200, 3000), rng.integers(0, 300, 3000)
    for n, d in ((50, 15.0), (0, 9.6), (400, 1.0), (7, 40.0)):
        ref = _greedy_reference(rows, cols, n, d)
        got = np.column_stack(select_spaced(rows, cols, n, d))
        assert np.array_equal(got, ref), (n, d)


# ------------------------------------------------------------------------- patches
@pytest.mark.parametrize("similarity", ["census", "orientation", "mi"])
@pytest.mark.parametrize("smoothing", [0.0, 1.5])
def test_windowed_sar_patches_equal_the_whole_image_features(similarity, smoothing):
    img = _speckle((180, 260))
    img[0:3, :] = 0.0
    whole = WholeSar(smooth_log_amplitude(img, smoothing), similarity)
    win = WindowedSar(ArrayReader(img), similarity, smoothing_px=smoothing)
    half = 20
    for r0, c0 in ((20, 20), (90, 130), (159, 239), (100, 70), (21, 238)):
        assert win.inside(r0, c0, half) and whole.inside(r0, c0, half)
        assert np.array_equal(win.patch(r0, c0, half), whole.patch(r0, c0, half)), (r0, c0)
    assert not win.inside(19, 100, half) and not win.inside(100, 240, half)


def test_windowed_optical_remap_equals_the_whole_image():
    rng = np.random.default_rng(SEED)
    opt = rng.uniform(0, 2047, (150, 210)).astype(np.uint16)
    whole, win = WholeOptical(opt), WindowedOptical(ArrayReader(opt))
    g = np.arange(-30.0, 31.0)
    gr, gc = np.meshgrid(g, g, indexing="ij")
    centres = [(75.3, 100.7), (31.0, 31.0), (10.2, 180.9), (-5.0, 60.0), (148.6, 209.4),
               (300.0, 90.0), (75.03125, 99.984375)]
    for k, (r, c) in enumerate(centres):
        rot = 0.1 * k
        qr = (r + np.cos(rot) * gr - np.sin(rot) * gc + 0.001 * gc**2).astype(np.float32)
        qc = (c + np.sin(rot) * gr + np.cos(rot) * gc).astype(np.float32)
        if k % 2:  # a box too small: the resampling must read a window that holds it
            win.prepare(r - 2, r + 2, c - 2, c + 2)
        else:
            win.prepare(qr.min(), qr.max(), qc.min(), qc.max())
        a, b = win.remap(qr, qc), whole.remap(qr, qc)
        assert np.array_equal(a, b, equal_nan=True), (r, c)
    assert win.reloads >= 2 and win.reads >= len(centres)
    # integer coordinates on the last row: the pixel beyond the edge is NaN in both
    qr = np.full((3, 3), 149.0, np.float32)
    qc = np.arange(9, dtype=np.float32).reshape(3, 3) + 100
    assert np.array_equal(win.remap(qr, qc), whole.remap(qr, qc), equal_nan=True)


# ------------------------------------------------------------------------- whole pipeline
@pytest.fixture(scope="module")
def census_pair():
    return make_census_pair()


@pytest.mark.parametrize("similarity", ["census", "mi", "orientation"])
def test_find_tie_points_from_readers_equals_whole_images(pair, census_pair,
                                                          similarity):
    sar, opt, sar_img, opt_img = census_pair if similarity == "census" else pair
    flat = lambda lon, lat: np.full(np.shape(lon), H0)
    kw = {"n_candidates": 40, "h_range": (H0 - 10, H0 + 30), "surface": flat,
          "template_px": 15, "search_px": 8, "similarity": similarity,
          "sar_smoothing_px": 1.0 if similarity == "mi" else 0.0}
    if similarity == "census":
        kw.update(plane_tol_m=2.0, min_score=0.2)
    ref = find_tie_points(sar_img, opt_img, sar, opt, **kw)
    got = find_tie_points(ArrayReader(sar_img), ArrayReader(opt_img), sar, opt, **kw)
    assert len(ref) >= 5
    for f in ("sar_row", "sar_col", "opt_row", "opt_col", "height_m", "score"):
        assert np.array_equal(getattr(got, f), getattr(ref, f)), f
    assert got.n_candidates == ref.n_candidates


def test_adjust_script_same_outputs_from_windows(pair, tmp_path):
    write_scene_files(tmp_path, pair, seed=SEED, lidar_step_m=1.5)
    inputs = {"sar_rpc": tmp_path / "sar.rpc.json", "sar": tmp_path / "sar.tif",
              "optical": tmp_path / "optical.tif", "tie_points": tmp_path / "tie.csv",
              "check_points": tmp_path / "check.csv", "lidar": tmp_path / "lidar.laz",
              "srtm": None, "truth": None}
    from saropt.adjustment.pair import adjust_pair

    cfg = dict(CFG, auto_candidates=40, auto_sar_smoothing_px=1.0)
    outs = {}
    for whole in (False, True):
        (tmp_path / str(whole)).mkdir()
        outs[whole] = adjust_outputs(tmp_path / str(whole))
        outs[whole]["result"] = adjust_pair(inputs, outs[whole], cfg, {"mean_height_m": H0},
                                            whole_images=whole)
    assert outs[True]["result"]["auto_tie_points_found"] >= 5
    assert outs[False]["result"] == outs[True]["result"]
    for key in ("rpc_json", "rpb", "table3", "table4", "summary", "figure"):
        assert outs[False][key].read_bytes() == outs[True][key].read_bytes(), key


# ------------------------------------------------------------------------- reader
def test_window_reader_reads_windows_and_names_bad_ones(tmp_path):
    img = _speckle((300, 280))
    write_raster(tmp_path / "a.tif", img)
    with WindowReader(tmp_path / "a.tif") as rd:
        assert rd.shape == (300, 280) and rd.dtype == np.float32
        assert np.array_equal(rd(10, 270, 3, 261), img[10:270, 3:261])
        assert np.array_equal(rd(0, 300, 0, 280), img)
        with pytest.raises(InputError, match="not inside"):
            rd(0, 301, 0, 10)
        with pytest.raises(InputError, match="not inside"):
            rd(5, 5, 0, 10)
        assert rd.windows == 2 and rd.pixels == 260 * 258 + 300 * 280
    with pytest.raises(InputError, match="not open"):
        rd(0, 1, 0, 1)
    with pytest.raises(InputError, match="not found"):
        WindowReader(tmp_path / "missing.tif").__enter__()
    with pytest.raises(InputError, match="band 2"):
        WindowReader(tmp_path / "a.tif", band=2).__enter__()
