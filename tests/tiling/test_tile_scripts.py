"""Per-tile rule scripts (tile_layout, match_tile, merge_match_tiles, reconstruct_tile,
merge_reconstruct_tiles) on a small scene with affine RPCs: a windowed stand-in matcher run
per tile and merged gives exactly its untiled output (so cropping, RPC shifts and the merge
are exact), and the tiled reconstruction gives the untiled point cloud, DSM and summary."""

from __future__ import annotations

import json

import numpy as np
import pytest
from affine import Affine

from saropt.geoid import egm96_undulation
from saropt.io.dem import write_dem
from saropt.io.las import read_points
from saropt.io.raster import read_raster, write_raster
from saropt.io.rpc_formats import write_rpc_json
from saropt.sensors.rpc import RPCModel

from tests.conftest import SCRIPTS, load_script, snakemake_like
LON0, LAT0 = 11.57, 48.14
M_PER_DEG_LAT = 111_200.0
SAR_SHAPE = (150, 170)
OPT_SHAPE = (220, 240)
#: the same pixel localized with the full and with the cropped RPC: float rounding only [m]
POINT_TOL_M = 1e-6
#: two-ray figures recomputed on the merged cloud [m]
TWO_RAY_TOL_M = 1e-6

# The stand-in matcher: for every SAR pixel, the optical sample it sees at 500 m (through
# both RPCs, so a wrong crop offset changes it) plus a 5 x 5 mean of the SAR image (a
# windowed operation, so a missing overlap changes it).
FAKE_MATCH = '''
import numpy as np
from scipy import ndimage
from saropt.io.atomic import write_json
from saropt.io.raster import read_raster, write_raster
from saropt.io.rpc_formats import read_rpc

def main(snakemake):
    sar, _ = read_raster(snakemake.input.sar)
    opt, _ = read_raster(snakemake.input.optical)
    srpc, orpc = read_rpc(snakemake.input.sar_rpc), read_rpc(snakemake.input.optical_rpc)
    r, c = np.mgrid[0:sar.shape[0], 0:sar.shape[1]].astype(float)
    lon, lat = srpc.localize(r, c, np.full(r.shape, 500.0))
    orow, ocol = orpc.project(lon, lat, np.full(r.shape, 500.0))
    orow, ocol = np.rint(orow).astype(int), np.rint(ocol).astype(int)
    inside = (orow >= 0) & (orow < opt.shape[0]) & (ocol >= 0) & (ocol < opt.shape[1])
    sample = np.where(inside, opt[np.clip(orow, 0, opt.shape[0] - 1), np.clip(ocol, 0, opt.shape[1] - 1)], 0)
    height = 500.0 + 0.01 * sample + 0.004 * ndimage.uniform_filter(sar.astype(float), 5, mode="nearest")
    valid = (inside & (sample % 7 != 0)).astype(np.uint8)
    write_raster(snakemake.output.height, height.astype(np.float32), nodata=-9999.0)
    write_raster(snakemake.output.disparity, (height - 500.0).astype(np.float32))
    write_raster(snakemake.output.valid, valid)
    write_raster(snakemake.output.confidence, (0.001 * sample).astype(np.float32), nodata=np.nan)
    write_json(snakemake.output.summary, {"matching": {snakemake.wildcards.cost: {
        "window_px": 5, "valid_pixels": int(valid.sum())}}})
'''


def _load(name, path=None):
    return load_script(path or SCRIPTS / f"{name}.py")


def _affine_rpc(shape, tan_e, tan_n):
    """Image coordinates linear in local east, north [m at 1 m pixels] and height."""
    k_lon = M_PER_DEG_LAT * np.cos(np.radians(LAT0))
    lat_s, lon_s, h_s, l_s, s_s = 0.01, 0.01, 500.0, 100.0, 100.0
    line, samp = [0.0] * 20, [0.0] * 20
    line[2], line[3] = -lat_s * M_PER_DEG_LAT / l_s, -h_s * tan_n / l_s
    samp[1], samp[3] = lon_s * k_lon / s_s, h_s * tan_e / s_s
    den = [1.0] + [0.0] * 19
    d = {"LINE_OFF": shape[0] / 2, "SAMP_OFF": shape[1] / 2, "LAT_OFF": LAT0, "LONG_OFF": LON0,
         "HEIGHT_OFF": 500.0, "LINE_SCALE": l_s, "SAMP_SCALE": s_s, "LAT_SCALE": lat_s,
         "LONG_SCALE": lon_s, "HEIGHT_SCALE": h_s, "LINE_NUM_COEFF": line, "LINE_DEN_COEFF": den,
         "SAMP_NUM_COEFF": samp, "SAMP_DEN_COEFF": den}  # fmt: skip
    return RPCModel(d, shape=shape, height_range=(0.0, 1000.0))


def _smk(inputs, outputs, params, log, wildcards, threads=1):
    return snakemake_like(input=inputs, output=outputs, params=params, log=[log], wildcards=wildcards, threads=threads)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tiles")
    rng = np.random.default_rng(5)
    sar_rpc, opt_rpc = _affine_rpc(SAR_SHAPE, -0.9, 0.0), _affine_rpc(OPT_SHAPE, 0.1, 0.05)
    write_rpc_json(tmp / "sar.rpc.json", sar_rpc)
    write_rpc_json(tmp / "opt.rpc.json", opt_rpc)
    # integer amplitudes: the stand-in's window sums are exact, tiled or not
    write_raster(tmp / "sar.tif", rng.integers(0, 4000, SAR_SHAPE).astype(np.float32))
    write_raster(tmp / "optical.tif", rng.integers(0, 2000, OPT_SHAPE).astype(np.uint16), rpc=opt_rpc)
    step = 1.0 / 3600.0
    tr = Affine(step, 0, LON0 - 0.02, 0, -step, LAT0 + 0.01)
    cc, rr = np.meshgrid(np.arange(144) + 0.5, np.arange(72) + 0.5)
    plon, plat = tr.c + cc * step, tr.f - rr * step
    write_dem(tmp / "srtm.tif", 500.0 + 5.0 * np.sin(cc / 9.0) - egm96_undulation(plon, plat), tr)
    (tmp / "fake_match.py").write_text(FAKE_MATCH)
    inputs = {"sar": tmp / "sar.tif", "optical": tmp / "optical.tif", "sar_rpc": tmp / "sar.rpc.json",
              "optical_rpc": tmp / "opt.rpc.json", "srtm": tmp / "srtm.tif"}
    return tmp, inputs


MATCHING = {"height_halfrange_m": 4.0, "levels": 2, "census_window": [5, 5], "height_source": "srtm"}
TILING = {"tile_size_px": 64, "overlap_px": 0, "sgm_context_px": 0, "crop_optical": True}
RECON = {"dsm_resolution_m": 1.0, "intersection_tolerance_m": 0.01}
OUTS = ("height", "disparity", "valid", "confidence", "summary")


@pytest.fixture(scope="module")
def matched(scene):
    """The stand-in matcher run untiled, and tiled through match_tile (its match_files
    replaced by the stand-in on the tile's cut-out files)."""
    import saropt.matching.files as mf

    tmp, inputs = scene
    fake = _load("fake_match", tmp / "fake_match.py")
    full = {k: tmp / "untiled" / f"{k}.{'json' if k == 'summary' else 'tif'}" for k in OUTS}
    wc = {"area": "t", "cost": "census"}
    fake.main(_smk(inputs, full, {"cfg": MATCHING, "area": {}}, str(tmp / "u.log"), wc))

    layout = tmp / "tiles" / "layout.json"
    _load("tile_layout").main(_smk({k: inputs[k] for k in ("sar", "sar_rpc", "optical_rpc", "srtm")}, {"layout": layout},
                                   {"cfg": TILING, "matching": MATCHING, "area": {"mean_height_m": 500.0}},
                                   str(tmp / "l.log"), {"area": "t"}))
    record = json.loads(layout.read_text())
    names = [t["name"] for t in record["tiles"]]
    match_tile = _load("match_tile")
    tile_out = {}
    real = mf.match_files

    def stand_in(files, out, *, cfg, area, cost, px_per_m=None):
        fake.main(_smk(files, out, {"cfg": cfg, "area": area, "px_per_m": px_per_m},
                       str(tmp / "fake.log"), {"area": "t", "cost": cost}))

    mf.match_files = stand_in
    try:
        for name in names:
            out = {k: tmp / "tiles" / name / f"{k}.{'json' if k == 'summary' else 'tif'}" for k in OUTS}
            match_tile.main(_smk({**inputs, "layout": layout}, out,
                                 {"cfg": MATCHING, "tiling": TILING, "area": {}},
                                 str(tmp / f"{name}.log"), {**wc, "tile": name}))
            tile_out[name] = out
    finally:
        mf.match_files = real
    merged = {k: tmp / "merged" / f"{k}.{'json' if k == 'summary' else 'tif'}" for k in OUTS}
    _load("merge_match_tiles").main(_smk(
        {"layout": layout, "sar_rpc": inputs["sar_rpc"],
         "height": [tile_out[n]["height"] for n in names], "disparity": [tile_out[n]["disparity"] for n in names],
         "valid": [tile_out[n]["valid"] for n in names],
         "confidence": [tile_out[n]["confidence"] for n in names], "summaries": [tile_out[n]["summary"] for n in names]},
        merged, {"cfg": MATCHING, "area": {}}, str(tmp / "m.log"), wc))
    return tmp, inputs, full, merged, layout, names, record


def test_layout_script_sizes_the_overlap(matched):
    *_, record = matched
    # parallax of the affine pair: SAR 0.9 px/m east, optical 0.1 east and 0.05 north ->
    # |(0.1 + 0.9, 0.05)| = 1.0012 px/m: steps of 0.9988 m, +-4 m -> 2 * 5 + 1 hypotheses
    assert record["px_per_m"] == pytest.approx(np.hypot(1.0, 0.05), abs=1e-3)
    assert record["n_hypotheses"] == 11
    # 11 hypotheses + census half 2 + context 0 = 13 -> aligned to lcm(2, 16): 16
    assert record["overlap_px"] == 16 and record["align_px"] == 16
    assert len(record["tiles"]) == 3 * 3


def test_tiled_matching_equals_untiled(matched):
    tmp, inputs, full, merged, *_ = matched
    for key in ("height", "disparity", "valid", "confidence"):
        a, ma = read_raster(full[key])
        b, mb = read_raster(merged[key])
        np.testing.assert_array_equal(b, a, err_msg=key)
        assert ma["dtype"] == mb["dtype"]
        assert ma["nodata"] == mb["nodata"] or (np.isnan(ma["nodata"]) and np.isnan(mb["nodata"]))
    summary = json.loads(merged["summary"].read_text())["matching"]["census"]
    untiled = json.loads(full["summary"].read_text())["matching"]["census"]
    assert summary["window_px"] == 5  # the same in every tile: kept
    assert summary["tiles"]["count"] == 9
    # recomputed on the merged rasters (height_map_summary), not summed over overlapping tiles
    assert summary["valid_pixels"] == untiled["valid_pixels"]
    assert summary["valid_fraction"] == pytest.approx(untiled["valid_pixels"] / (SAR_SHAPE[0] * SAR_SHAPE[1]))
    assert summary["tiles"]["not_merged"] == []
    # each tile saw only a window of the optical image, not all of it
    log = (tmp / "r000_c000.log").read_text()
    assert "optical window" in log


def test_tiled_reconstruction_equals_untiled(matched):
    tmp, inputs, full, merged, layout, names, _ = matched
    wc = {"area": "t", "cost": "census"}
    rec_in = {"height": merged["height"], "valid": merged["valid"],
              "confidence": merged["confidence"], "sar_rpc": inputs["sar_rpc"],
              "optical_rpc": inputs["optical_rpc"], "sar": inputs["sar"]}
    untiled = {"points": tmp / "ru" / "points.laz", "dsm": tmp / "ru" / "dsm.tif", "summary": tmp / "ru" / "s.json"}
    _load("reconstruct").main(_smk(rec_in, untiled, {"cfg": RECON, "area": {}}, str(tmp / "ru.log"), wc))
    rt = _load("reconstruct_tile")
    points = []
    for name in names:
        p = tmp / "rt" / name / "points.npz"
        rt.main(_smk({**rec_in, "layout": layout}, {"points": p},
                     {"cfg": RECON, "area": {}},
                     str(tmp / f"rt_{name}.log"), {**wc, "tile": name}))
        points.append(p)
    tiled = {"points": tmp / "rm" / "points.laz", "dsm": tmp / "rm" / "dsm.tif", "summary": tmp / "rm" / "s.json"}
    _load("merge_reconstruct_tiles").main(_smk({**rec_in, "layout": layout, "points": points}, tiled,
                                               {"cfg": RECON, "area": {}}, str(tmp / "rm.log"), wc))
    xa, ca, ea = read_points(untiled["points"])
    xb, cb, eb = read_points(tiled["points"])
    assert ca == cb and len(xa) == len(xb)
    np.testing.assert_array_equal(eb["sar_row"], ea["sar_row"])  # same pixels, same order, once each
    np.testing.assert_array_equal(eb["sar_col"], ea["sar_col"])
    np.testing.assert_allclose(xb, xa, rtol=0, atol=1e-3)  # both stored on LAZ's 1 mm grid
    np.testing.assert_allclose(eb["quality"], ea["quality"], rtol=0, atol=1e-6)
    # the SAR amplitude as intensity, one scale for the image: the same in both
    np.testing.assert_array_equal(eb["intensity"], ea["intensity"])
    assert ea["intensity"].max() > 0 and np.all(ea["return_number"] == 1)
    da, _ = read_raster(untiled["dsm"])
    db, _ = read_raster(tiled["dsm"])
    np.testing.assert_allclose(db, da, rtol=0, atol=POINT_TOL_M)
    sa = json.loads(untiled["summary"].read_text())["reconstruction"]["census"]
    sb = json.loads(tiled["summary"].read_text())["reconstruction"]["census"]
    check_a, check_b = sa.pop("two_ray_check"), sb.pop("two_ray_check")
    assert sa == sb
    for k, v in check_a.items():
        assert check_b[k] == pytest.approx(v, abs=TWO_RAY_TOL_M), k


def test_tile_summaries_combine_only_measured_figures():
    from saropt.tiling.summaries import merge_tile_summaries as merge
    parts = [{"matching": {"mi": {"seconds": 2.0, "grid_max_error_px": 0.01, "step_m": 0.41,
                                  "height_source": "srtm", "valid_fraction": 0.5}}},
             {"matching": {"mi": {"seconds": 3.5, "grid_max_error_px": 0.03, "step_m": 0.43,
                                  "height_source": "srtm", "valid_fraction": 0.9}}}]
    out = merge(parts, "mi", {"valid_fraction": 0.7})["matching"]["mi"]
    assert out["seconds"] == 5.5 and out["grid_max_error_px"] == 0.03  # sum, max
    assert out["height_source"] == "srtm" and out["valid_fraction"] == 0.7  # alike; recomputed
    assert "step_m" not in out and out["step_m_tiles"] == [0.41, 0.43]  # never averaged
    assert out["tiles"]["not_merged"] == ["step_m"]
