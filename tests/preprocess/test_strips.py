"""Preprocessing by strips (issue 8): every strip path equals the whole-image path bit for bit.

Library layer (strip_stats, preprocess_strips) against cv2.blur, np.percentile, and
saropt.preprocess.resample's whole-image functions; io layer (raster_strips) against
write_raster / read_raster, byte for byte; rule preprocess's entry point
(saropt.preprocess.files.preprocess_pair) on a small written pair
against the whole-image arithmetic it replaced, file bytes and summary figures.
"""

from __future__ import annotations

import filecmp

import cv2
import numpy as np
import pytest

from saropt.errors import InputError
from saropt.io.raster import read_raster, write_raster
from saropt.io.raster_strips import RowReader, RowWriter, raster_info
from saropt.preprocess import resample as P
from saropt.preprocess import strips as S
from saropt.preprocess.files import VENDOR_RPC_TAGS, preprocess_pair
from saropt.preprocess.strip_stats import (
    RunningBoxMean,
    SpeckleCV,
    TailPercentiles,
    row_running_sums,
)

NLM = {"h": 0.3, "patch_px": 5, "search_px": 15}


def _speckle(shape, seed=0, zeros=0):
    """Single-look-like amplitude over a blocky scene (float32), ``zeros`` pixels set to 0."""
    rng = np.random.default_rng(seed)
    scene = np.kron(rng.gamma(2.0, 50.0, (shape[0] // 8 + 1, shape[1] // 8 + 1)),
                    np.ones((8, 8)))[:shape[0], :shape[1]]
    amp = scene * np.sqrt(rng.exponential(1.0, shape))
    amp.flat[rng.choice(amp.size, zeros, replace=False)] = 0.0
    return amp.astype(np.float32)


def _bits(a):
    a = np.ascontiguousarray(a)
    return a.view(np.uint8)


# --------------------------------------------------------------------------- strip_stats


@pytest.mark.parametrize("shape", [(120, 97), (14, 9), (1, 30), (40, 1)])
@pytest.mark.parametrize("chunk", [1, 7, 1000])
def test_running_box_mean_is_cv2_blur_bit_for_bit(shape, chunk):
    rng = np.random.default_rng(3)
    a = rng.gamma(1.0, 100.0, shape).astype(np.float32).astype(np.float64)
    for square in (False, True):
        ref = cv2.blur(a * a if square else a, (15, 15))
        box, got = RunningBoxMean(shape[0], 15), {}
        for r0 in range(0, shape[0], chunk):
            got.update(box.push(row_running_sums(a[r0:r0 + chunk], 15, square=square)))
        got.update(box.finish())
        assert sorted(got) == list(range(shape[0]))
        assert np.array_equal(_bits(np.stack([got[y] for y in range(shape[0])])), _bits(ref))


def test_a_strip_blurred_alone_differs_so_the_running_sums_are_needed():
    """The reason for RunningBoxMean: cv2.blur's column sums run from the image top."""
    a = np.random.default_rng(4).gamma(1.0, 100.0, (300, 50)).astype(np.float32).astype(np.float64)
    sq = a * a
    alone = cv2.blur(sq[100 - 7:200 + 7], (15, 15))[7:-7]
    assert not np.array_equal(alone, cv2.blur(sq, (15, 15))[100:200])


def test_box_mean_refuses_wrong_row_counts():
    box = RunningBoxMean(5, 3)
    box.push(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="4 of 5 rows"):
        box.finish()
    with pytest.raises(ValueError, match="more than the 5 rows"):
        box.push(np.zeros((2, 2)))


@pytest.mark.parametrize("chunk", [16, 45, 400])
def test_speckle_cv_by_strips_equals_the_whole_image(chunk):
    amp = _speckle((333, 212), zeros=50)
    cv = SpeckleCV(amp.shape)
    for r0 in range(0, amp.shape[0], chunk):
        cv.push(amp[r0:r0 + chunk])
    assert cv.result() == P.speckle_cv(amp)


@pytest.mark.parametrize("n", [1, 2, 3, 999, 1000, 1001, 54321])
def test_tail_percentiles_equal_np_percentile(n):
    rng = np.random.default_rng(n)
    v = rng.normal(0.0, 3.0, n)
    v[rng.random(n) < 0.2] = v.min()  # ties, as the pixels <= 0 are in the log amplitude
    tails = TailPercentiles(n, P.NLM_RANGE_PERCENT)
    for r0 in range(0, n, 700):
        tails.push(v[r0:r0 + 700])
    assert np.array_equal(tails.result(), np.percentile(v, P.NLM_RANGE_PERCENT))
    assert tails.k_low <= 0.001 * n + 2 and tails.k_high <= 0.001 * n + 2


def test_tail_percentiles_repeated_values_and_counts():
    v = np.concatenate([np.full(5000, -2.0), np.linspace(0.0, 1.0, 3000)])
    tails = TailPercentiles(v.size, (0.1, 50.0, 99.9))
    tails.push_repeated(-2.0, 5000)
    tails.push(v[5000:])
    assert np.array_equal(tails.result(), np.percentile(v, (0.1, 50.0, 99.9)))
    short = TailPercentiles(10, (1.0,))
    short.push(np.arange(9.0))
    with pytest.raises(ValueError, match="9 values were fed, 10 announced"):
        short.result()


# --------------------------------------------------------------------------- preprocess_strips

GRIDS = {
    "optical 2x": P.ResampleGrid(20.3, 2.0000000001, 11.7, 1.9999999999, (130, 90)),
    "sar-like": P.ResampleGrid(7.35, 1.1764705883, 5.8, 0.9408845463, (150, 160)),
    "reaching outside": P.ResampleGrid(-40.2, 1.3, -5.0, 1.1, (260, 120)),
    "flipped rows": P.ResampleGrid(250.5, -1.25, 3.0, 1.0, (180, 140)),
    "upsampling": P.ResampleGrid(30.0, 0.5, 10.0, 0.5, (100, 100)),
}


@pytest.mark.parametrize("name", sorted(GRIDS))
@pytest.mark.parametrize("rows_per_strip", [1, 13, 64, 1000])
def test_resample_rows_equal_the_whole_image_resampling(name, rows_per_strip):
    grid = GRIDS[name]
    img = np.random.default_rng(5).integers(0, 2047, (300, 200)).astype(np.uint16)
    for fill in (0.0, -7.5):
        whole = P.resample(img, grid, fill=fill)
        reads: list[int] = []

        def read_rows(r0, r1, reads=reads):
            reads.append(r1 - r0)
            return img[r0:r1]

        parts = [S.resample_rows(read_rows, img.shape, grid, k0, k1, fill=fill)
                 for k0, k1 in S.strips(grid.shape[0], rows_per_strip)]
        assert np.array_equal(_bits(np.concatenate(parts)), _bits(whole))
        if rows_per_strip == 13:  # a strip reads its footprint, not the image
            assert max(reads) < 0.5 * img.shape[0]


def test_sar_amplitude_rows_equal_the_whole_image_path():
    grid = GRIDS["sar-like"]
    rng = np.random.default_rng(6)
    amp = _speckle((300, 200))
    slc = (rng.normal(size=(300, 200)) + 1j * rng.normal(size=(300, 200))).astype(np.complex64)
    for raw, intensity in ((amp, amp.astype("float64") ** 2),
                           (slc, slc.real.astype("float64") ** 2 + slc.imag.astype("float64") ** 2)):
        whole = P.resample(intensity, grid) ** 0.5
        parts = [S.sar_amplitude_rows(lambda r0, r1, raw=raw: raw[r0:r1], raw.shape, grid, k0, k1)
                 for k0, k1 in S.strips(grid.shape[0], 37)]
        got = np.concatenate(parts)
        if raw.dtype.kind == "c":  # |s|^2 through hypot: equal to float32 rounding
            np.testing.assert_allclose(got, whole, rtol=1e-6)
        else:
            assert np.array_equal(_bits(got), _bits(whole))


@pytest.mark.parametrize("speckle_filter,zeros,rows_per_strip", [
    ("nlmeans", 0, 40), ("nlmeans", 300, 23), ("nlmeans", 0, 500), ("none", 10, 40)])
def test_filter_sar_strips_equals_the_whole_image_filter(speckle_filter, zeros, rows_per_strip):
    amp = _speckle((210, 170), seed=1, zeros=zeros)
    out = np.full(amp.shape, np.nan, np.float32)
    order = []

    def write_rows(k0, rows):
        order.append(k0)
        out[k0:k0 + rows.shape[0]] = rows

    cv0, cv1 = S.filter_sar_strips(lambda k0, k1: amp[k0:k1], amp.shape, write_rows,
                                   speckle_filter=speckle_filter, rows_per_strip=rows_per_strip,
                                   **NLM)
    ref = P.nlmeans_log_amplitude(amp, **NLM) if speckle_filter == "nlmeans" else amp
    assert order == sorted(order) and len(order) == len(S.strips(amp.shape[0], rows_per_strip))
    assert np.array_equal(_bits(out), _bits(ref))
    assert (cv0, cv1) == (P.speckle_cv(amp), P.speckle_cv(ref))
    if speckle_filter == "nlmeans":
        assert cv1 < cv0


def test_filter_sar_strips_all_zero_image_is_passed_through():
    amp = np.zeros((40, 30), np.float32)
    out = np.full(amp.shape, 1.0, np.float32)

    def write_rows(k0, rows):
        out[k0:k0 + rows.shape[0]] = rows

    S.filter_sar_strips(lambda k0, k1: amp[k0:k1], amp.shape, write_rows,
                        speckle_filter="nlmeans", rows_per_strip=16, **NLM)
    assert np.array_equal(out, P.nlmeans_log_amplitude(amp, **NLM))


def test_strip_rows_hold_the_budget_whatever_the_width():
    assert S.strip_rows(1000, budget_px=512_000) == 512
    assert S.strip_rows(2000, budget_px=512_000) == 256  # the same pixels per strip
    assert S.strip_rows(100_000, budget_px=512_000) == S.STRIP_MIN_ROWS
    assert S.strips(10, 4) == [(0, 4), (4, 8), (8, 10)]


# --------------------------------------------------------------------------- raster_strips


@pytest.mark.parametrize("dtype,rows_per_strip", [("float32", 256), ("float32", 37),
                                                  ("uint16", 100), ("uint16", 700)])
def test_row_writer_files_are_byte_identical_to_write_raster(tmp_path, dtype, rows_per_strip):
    from saropt.rpcfit import fit_rpc
    from saropt.sensors.sar_synthetic import synthetic_model

    m = synthetic_model(11.56, 48.14, 570.0, off_nadir_deg=22.99, rows=700, cols=300,
                        line_interval=1.2e-4, range_pixel_spacing_m=0.45, wavelength_m=0.031)
    rpc, _ = fit_rpc(m, height_range=(500.0, 700.0), grid_size=6, layers=4)
    img = np.random.default_rng(8).gamma(1.0, 300.0, (700, 300)).astype(dtype)
    kw = {"tags": {"UNITS": "DN"}, "rpc": rpc}
    write_raster(tmp_path / "whole.tif", img, dtype=dtype, **kw)
    with RowWriter(tmp_path / "strips.tif", img.shape, dtype, **kw) as w:
        for k0, k1 in S.strips(img.shape[0], rows_per_strip):
            w(k0, img[k0:k1])
    assert filecmp.cmp(tmp_path / "whole.tif", tmp_path / "strips.tif", shallow=False)
    info = raster_info(tmp_path / "strips.tif")
    assert info["shape"] == (700, 300) and info["dtype"] == dtype and info["rpc"].shape == (700, 300)
    with RowReader(tmp_path / "strips.tif") as r:
        assert r.shape == (700, 300) and r.dtype == np.dtype(dtype)
        assert np.array_equal(r(250, 517), read_raster(tmp_path / "whole.tif")[0][250:517])
        with pytest.raises(InputError, match="rows 650:701"):
            r(650, 701)


def test_row_writer_leaves_nothing_when_incomplete_or_failed(tmp_path):
    dest = tmp_path / "out.tif"
    with pytest.raises(InputError, match="only 256 of 300 rows"), \
            RowWriter(dest, (300, 40), "float32") as w:
        w(0, np.zeros((256, 40), np.float32))
    with pytest.raises(RuntimeError), RowWriter(dest, (300, 40), "float32") as w:
        w(0, np.zeros((300, 40), np.float32))
        raise RuntimeError("a failing job")
    with pytest.raises(InputError, match="does not fit"), \
            RowWriter(dest, (300, 40), "float32") as w:
        w(200, np.zeros((256, 40), np.float32))
    with pytest.raises(InputError, match="after its first 10 rows"), \
            RowWriter(dest, (300, 40), "float32") as w:
        w(0, np.zeros((10, 40), np.float32))
        w(20, np.zeros((10, 40), np.float32))  # rows must come in order
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- the entry point


def _whole_image_preprocess(inp, out, cfg, area):
    """Rule preprocess's rasters and figures as it computed them before the strips
    (whole images in memory), kept here as the reference."""
    from saropt.io.terrasarx import read_tsx_annotation

    spacing, shape = float(cfg["pixel_spacing_m"]), (area["study"]["rows"], area["study"]["cols"])
    lon, lat, h0 = area["centre"]["lon"], area["centre"]["lat"], area["mean_height_m"]
    sar_model, _ = read_tsx_annotation(inp["sar_annotation"])
    sar, _ = read_raster(inp["sar"])
    opt, opt_meta = read_raster(inp["optical"])
    rpc = opt_meta["rpc"]
    sar_c = sar_model.project(lon, lat, h0)
    sar_grid = P.centred_grid(sar_c, P.sar_steps(sar_model, sar_c, spacing, h0), shape)
    opt_c = rpc.project(lon, lat, h0)
    opt_grid = P.centred_grid(opt_c, P.optical_steps(rpc, opt_c, spacing, h0), shape)
    sar = abs(sar.astype("float64")) if sar.dtype.kind == "c" else sar.astype("float64")
    amp = P.resample(sar * sar, sar_grid) ** 0.5
    cv_before = P.speckle_cv(amp)
    amp = P.nlmeans_log_amplitude(amp, h=cfg["nlmeans_h"], patch_px=cfg["nlmeans_patch_px"],
                                  search_px=cfg["nlmeans_search_px"])
    opt_new = P.resample(opt, opt_grid)
    write_raster(out["sar"], amp.astype("float32"), tags={"UNITS": "amplitude DN"})
    write_raster(out["optical"], opt_new.round(), rpc=P.resampled_rpc(rpc, opt_grid), dtype=opt.dtype,
                 tags=VENDOR_RPC_TAGS)  # its RPC is the vendor's (issue 17)
    return cv_before, P.speckle_cv(amp)


@pytest.fixture(scope="module")
def written_pair(tmp_path_factory):
    from saropt.io.points import PointTable, write_points
    from saropt.io.terrasarx import write_tsx_annotation
    from saropt.rpcfit import fit_rpc
    from saropt.sensors.sar_synthetic import synthetic_model

    d = tmp_path_factory.mktemp("pair")
    sar = synthetic_model(11.56, 48.14, 570.0, off_nadir_deg=22.99, rows=760, cols=260,
                          line_interval=1.2e-4, range_pixel_spacing_m=0.45, wavelength_m=0.031,
                          ascending=False)
    rpc, _ = fit_rpc(sar, height_range=(500.0, 700.0), grid_size=6, layers=4)
    write_tsx_annotation(d / "sar.xml", sar, {})
    write_raster(d / "sar.tif", _speckle((760, 260), seed=2, zeros=40))
    opt = np.random.default_rng(9).integers(0, 2047, (760, 260)).astype(np.uint16)
    write_raster(d / "optical.tif", cv2.GaussianBlur(opt, (0, 0), 1.5), rpc=rpc)
    pts = PointTable(np.array(["a", "b"]), np.array([300.0, 400.5]), np.array([100.0, 120.0]),
                     np.array([310.0, 390.0]), np.array([90.0, 130.0]))
    write_points(d / "tie.csv", pts)
    write_points(d / "check.csv", pts)
    inp = {"sar": d / "sar.tif", "sar_annotation": d / "sar.xml", "optical": d / "optical.tif",
           "tie_points": d / "tie.csv", "check_points": d / "check.csv"}
    area = {"study": {"rows": 600, "cols": 200}, "centre": {"lon": 11.56, "lat": 48.14},
            "mean_height_m": 570.0}
    return d, {k: str(v) for k, v in inp.items()}, area


def test_script_by_strips_writes_the_whole_image_files(written_pair, monkeypatch):
    import json

    d, inp, area = written_pair
    cfg = {"pixel_spacing_m": 1.0, "speckle_filter": "nlmeans", "nlmeans_h": 0.3,
           "nlmeans_patch_px": 5, "nlmeans_search_px": 15}
    monkeypatch.setattr(S, "STRIP_BUDGET_PX", 1)  # STRIP_MIN_ROWS (64) rows: 10 strips
    names = ["sar", "sar_annotation", "optical", "tie_points", "check_points", "summary"]
    files = ["sar.tif", "sar.xml", "optical.tif", "tie.csv", "check.csv", "summary.json"]
    out = {k: str(d / "strips" / f) for k, f in zip(names, files)}
    summary = preprocess_pair(inp, out, area=area, cfg=cfg)["preprocess"]
    ref = {k: str(d / "whole" / f) for k, f in zip(names, files)}
    cv_before, cv_after = _whole_image_preprocess(inp, ref, cfg, area)
    for k in ("sar", "optical"):
        assert filecmp.cmp(out[k], ref[k], shallow=False), k
    assert (summary["sar_cv_before_filter"], summary["sar_cv_after_filter"]) == (cv_before, cv_after)
    with open(out["summary"]) as f:
        assert json.load(f)["preprocess"]["shape"] == [600, 200]
