"""The file-level entry points of rules reconstruct, filter_srtm, evaluate, plot_evaluation
(saropt.reconstruction.files, saropt.evaluation.filter_files / files,
saropt.plots.evaluation_files) on a small scene with a known surface: affine SAR and optical
RPCs, a height map with noise and outliers, a LiDAR reference of the true surface, and an
SRTM-like DEM in EGM96 heights; and the four rule scripts, which give the same files."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from affine import Affine
from tests.conftest import SCRIPTS, config_section, load_script, snakemake_like

from saropt.io.crs import horizontal_epsg
from saropt.errors import InputError
from saropt.evaluation.files import bin_lidar_files, evaluate_files
from saropt.evaluation.filter_files import filter_srtm_files
from saropt.geodesy import lonlat_to_utm
from saropt.geoid import egm96_undulation
from saropt.io.dem import write_dem
from saropt.io.las import read_points, write_points
from saropt.io.raster import read_raster, write_raster
from saropt.io.rpc_formats import write_rpc_json
from saropt.plots.evaluation_files import plot_evaluation_files
from saropt.reconstruction.files import reconstruct_files
from saropt.sensors.rpc import RPCModel

LON0, LAT0, H0 = 11.57, 48.14, 520.0
EPSG = 32632
M_PER_DEG_LAT = 111_200.0
SHAPE = (120, 140)
#: height noise of the synthetic matcher [m]; its median |.| is 0.674 sigma
NOISE_M = 0.2
#: share of gross outliers (+30 m) in the height map [-]
OUTLIER_SHARE = 0.05
#: SRTM-like DEM bias above the true surface [m]
SRTM_BIAS_M = 1.5
#: the SRTM DEM is 1" posts of a gently curved surface, sampled bilinearly: the interpolation
#: error adds a few cm to its bias [m]
SRTM_TOL_M = 0.15
#: paper vs CloudCompare definition of the distance, median, for points within ~0.3 m of a
#: smooth surface [m]
DEFINITIONS_TOL_M = 2e-3
#: the two-ray intersection reproduces the SAR point to its stopping tolerance [m]
TWO_RAY_TOL_M = 1e-3


def _affine_rpc(tan_e, tan_n, gsd=1.0):
    """An RPC whose image coordinates are linear in local east, north and height above 500 m."""
    k_lon = M_PER_DEG_LAT * np.cos(np.radians(LAT0))
    lat_s, lon_s, h_o, h_s, l_s, s_s = 0.01, 0.01, 500.0, 500.0, 100.0, 100.0
    r0, c0 = SHAPE[0] / 2, SHAPE[1] / 2
    zero = [0.0] * 20
    line = list(zero)
    line[2], line[3] = -lat_s * M_PER_DEG_LAT / (gsd * l_s), -h_s * tan_n / (gsd * l_s)
    samp = list(zero)
    samp[1], samp[3] = lon_s * k_lon / (gsd * s_s), h_s * tan_e / (gsd * s_s)
    den = [1.0] + [0.0] * 19
    d = {"LINE_OFF": r0, "SAMP_OFF": c0, "LAT_OFF": LAT0, "LONG_OFF": LON0, "HEIGHT_OFF": h_o,
         "LINE_SCALE": l_s, "SAMP_SCALE": s_s, "LAT_SCALE": lat_s, "LONG_SCALE": lon_s,
         "HEIGHT_SCALE": h_s, "LINE_NUM_COEFF": line, "LINE_DEN_COEFF": den,
         "SAMP_NUM_COEFF": samp, "SAMP_DEN_COEFF": den}
    return RPCModel(d, shape=SHAPE, height_range=(0.0, 1000.0))


def _surface(e, n):
    """The true surface: ellipsoidal height [m] at UTM (e, n)."""
    e0, n0 = lonlat_to_utm(LON0, LAT0, EPSG)
    return H0 + 3.0 * np.sin((e - e0) / 25.0) + 0.02 * (n - n0)


def _scene(tmp: Path):
    sar = _affine_rpc(tan_e=-2.36, tan_n=0.0)
    opt = _affine_rpc(tan_e=0.09, tan_n=0.05)
    write_rpc_json(tmp / "sar.rpc.json", sar)
    write_rpc_json(tmp / "opt.rpc.json", opt)
    r, c = np.mgrid[0:SHAPE[0], 0:SHAPE[1]].astype(np.float64)
    h = np.full(SHAPE, H0)
    for _ in range(60):  # fixed point h = surface(localize(r, c, h)); contraction ~0.3
        lon, lat = sar.localize(r, c, h)
        h = _surface(*lonlat_to_utm(lon, lat, EPSG))
    rng = np.random.default_rng(11)
    measured = h + rng.normal(0, NOISE_M, SHAPE)
    outliers = rng.random(SHAPE) < OUTLIER_SHARE
    measured[outliers] += 30.0
    valid = np.ones(SHAPE, np.uint8)
    valid[:5] = 0
    write_raster(tmp / "height.tif", measured.astype(np.float32))
    write_raster(tmp / "valid.tif", valid)
    # LiDAR: the true surface every 0.5 m, 2 cm noise, over more than the scene
    e0, n0 = lonlat_to_utm(LON0, LAT0, EPSG)
    ge, gn = np.meshgrid(np.arange(e0 - 500, e0 + 200, 0.5), np.arange(n0 - 100, n0 + 100, 0.5))
    ge, gn = ge.ravel(), gn.ravel()
    lidar = np.column_stack([ge, gn, _surface(ge, gn) + rng.normal(0, 0.02, ge.size)])
    write_points(tmp / "lidar.laz", lidar, epsg=EPSG)
    # SRTM: the surface + bias at 1" posts, as EGM96 heights
    step = 1.0 / 3600.0
    tr = Affine(step, 0, LON0 - 0.01, 0, -step, LAT0 + 0.005)
    cc, rr = np.meshgrid(np.arange(72) + 0.5, np.arange(36) + 0.5)
    plon, plat = tr.c + cc * step, tr.f - rr * step
    z = _surface(*lonlat_to_utm(plon, plat, EPSG)) + SRTM_BIAS_M
    write_dem(tmp / "srtm.tif", z - egm96_undulation(plon, plat), tr)
    return sar, opt, h, outliers


#: the reconstruction and evaluation config of the tests (both validated sections' keys in
#: one dict, the shipped values but a tight two-ray tolerance)
CFG = {**config_section("reconstruction", intersection_tolerance_m=0.01),
       **config_section("evaluation")}


def _rec_io(tmp, d):
    """reconstruct_files' inputs (the scene in ``tmp``) and outputs (in ``d``)."""
    return ({"height": tmp / "height.tif", "valid": tmp / "valid.tif",
             "sar_rpc": tmp / "sar.rpc.json", "optical_rpc": tmp / "opt.rpc.json"},
            {"points": d / "points.laz", "dsm": d / "dsm.tif", "summary": d / "rec.json"})


def _eval_io(d, lidar, srtm, out):
    """evaluate_files' inputs (the clouds in ``d``) and outputs (in ``out``)."""
    return ({"points": d / "points.laz", "filtered": d / "filtered.laz", "lidar": lidar,
             "srtm": srtm},
            {"accuracy": out / "accuracy.json", "distances": out / "distances.npz",
             "summary": out / "summary_part.json"})


def _evaluate(d, lidar, srtm, out, cost="census"):
    inputs, outputs = _eval_io(d, lidar, srtm, out)
    return evaluate_files(inputs, outputs, cfg=CFG, area={}, cost=cost)


def _plot_inputs(root, costs):
    return {"distances": [root / c / "distances.npz" for c in costs],
            "accuracy": [root / c / "accuracy.json" for c in costs]}


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("eval")
    sar, opt, truth, outliers = _scene(tmp)
    for cost in ("census", "mi"):
        d = tmp / cost
        d.mkdir()
        reconstruct_files(*_rec_io(tmp, d), cfg=CFG, area={}, cost=cost)
        filter_srtm_files({"points": d / "points.laz", "srtm": tmp / "srtm.tif"},
                          {"filtered": d / "filtered.laz"}, threshold_m=CFG["srtm_threshold_m"])
        _evaluate(d, tmp / "lidar.laz", tmp / "srtm.tif", d, cost)
    return tmp, truth, outliers


def test_reconstruct_outputs(evaluated):
    tmp, truth, _ = evaluated
    xyz, crs, extra = read_points(tmp / "census" / "points.laz")
    # UTM with ellipsoidal height: a 3-D CRS whose horizontal part is the area's zone
    assert len(crs.axis_info) == 3 and crs.to_2d().to_epsg() == EPSG
    assert len(xyz) == (SHAPE[0] - 5) * SHAPE[1]
    assert {"sar_row", "sar_col", "cost_id", "quality"} <= set(extra)
    assert np.all(extra["cost_id"] == 1) and extra["sar_row"].min() == 5
    rec = json.loads((tmp / "census" / "rec.json").read_text())["reconstruction"]["census"]
    assert rec["two_ray_check"]["max_m"] < TWO_RAY_TOL_M
    dsm, meta = read_raster(tmp / "census" / "dsm.tif")
    assert horizontal_epsg(meta["crs"]) == EPSG and meta["nodata"] == -9999.0
    assert rec["dsm_valid_cells"] == int((dsm != -9999.0).sum()) > 0


def test_accuracy_figures(evaluated):
    tmp, _, outliers = evaluated
    acc = json.loads((tmp / "census" / "accuracy.json").read_text())
    part = json.loads((tmp / "census" / "summary_part.json").read_text())["accuracy"]["census"]
    for key in ("original", "filtered", "srtm", "original_cloudcompare"):
        assert set(part[key]) == {"q25", "q50", "q75", "mean"}
    # near the surface the paper's and CloudCompare's definitions agree (measured 0.2 mm)
    assert abs(part["original_cloudcompare"]["q50"] - part["original"]["q50"]) < DEFINITIONS_TOL_M
    assert len(part["rmse_xyz_m"]) == 3 and part["points"] == acc["points"] > 0
    # the median is the noise's (0.674 sigma times the plane normal's z, ~1 here)
    assert abs(acc["original"]["q50"] - 0.674 * NOISE_M) < 0.03
    # the SRTM filter removes the +30 m outliers, so the mean drops to the noise level
    assert acc["filtered"]["mean"] < acc["original"]["mean"]
    assert acc["filtered"]["points"] == pytest.approx(acc["points"] * (1 - OUTLIER_SHARE), rel=0.02)
    # SRTM at the same positions: its bias, perpendicular to nearly level planes
    assert abs(acc["srtm"]["q50"] - SRTM_BIAS_M) < SRTM_TOL_M
    # Z dominates the split; the gentle slopes leave small X and Y components
    rx, ry, rz = part["rmse_xyz_m"]
    assert rz > 3 * rx and rz > 3 * ry


def test_plot_evaluation(evaluated):
    tmp, _, _ = evaluated
    costs = ["census", "mi"]
    out = tmp / "figures"
    pngs = plot_evaluation_files(_plot_inputs(tmp, costs), {"figures": out}, costs=costs,
                                 near_threshold_m=CFG["near_threshold_m"])
    names = sorted(p.name for p in out.glob("*.png"))
    assert pngs == [out / n for n in names]
    assert names == ["fig17_point_clouds.png", "fig18_histograms.png",
                     "fig19_histograms_filtered.png", "fig20_within_1m_image.png",
                     "fig21_within_1m_map.png", "fig22_costs_compared.png"]
    assert all((out / n).stat().st_size > 10_000 for n in names)


def test_lidar_in_another_crs_is_reprojected(evaluated, tmp_path):
    tmp, _, _ = evaluated
    xyz, _, _ = read_points(tmp / "lidar.laz")
    from saropt.evaluation.api import reproject_points

    write_points(tmp_path / "lidar_etrs.laz", reproject_points(xyz, EPSG, 25832), epsg=25832)
    d = tmp / "census"
    _evaluate(d, tmp_path / "lidar_etrs.laz", tmp / "srtm.tif", tmp_path)
    a = json.loads((tmp_path / "accuracy.json").read_text())
    b = json.loads((d / "accuracy.json").read_text())
    assert abs(a["original"]["q50"] - b["original"]["q50"]) < 1e-3


def test_empty_cloud_is_a_clear_error(evaluated, tmp_path):
    tmp, _, _ = evaluated
    write_points(tmp_path / "empty.laz", np.zeros((0, 3)), epsg=EPSG)
    inputs, outputs = _eval_io(tmp_path, tmp / "lidar.laz", tmp / "srtm.tif", tmp_path)
    inputs.update(points=tmp_path / "empty.laz", filtered=tmp_path / "empty.laz")
    with pytest.raises(InputError, match="empty"):
        evaluate_files(inputs, outputs, cfg=CFG, area={}, cost="census")
    assert not (tmp_path / "accuracy.json").exists()


def test_lidar_far_away_is_refused(evaluated, tmp_path):
    tmp, _, _ = evaluated
    xyz, _, _ = read_points(tmp / "lidar.laz")
    xyz[:, 0] += 50_000.0  # e.g. a reference in the wrong zone or frame
    write_points(tmp_path / "far.laz", xyz, epsg=EPSG)
    d = tmp / "census"
    with pytest.raises(InputError, match="within"):
        _evaluate(d, tmp_path / "far.laz", tmp / "srtm.tif", tmp_path)


def test_rule_scripts_write_the_library_files(evaluated, tmp_path):
    """Each rule script maps snakemake's input / output / params onto its entry point: run on
    the same inputs they write, byte for byte, what the library wrote (and log to log[0])."""
    tmp, _, _ = evaluated
    d, out = tmp / "census", tmp_path / "census"
    out.mkdir()

    def run(name, inputs, outputs, **params):
        log = tmp_path / f"{name}.log"
        load_script(SCRIPTS / f"{name}.py").main(snakemake_like(
            input=inputs, output=outputs, params={"cfg": CFG, "area": {}, **params}, log=[log],
            wildcards={"cost": "census", "area": "test"}, threads=1,
            resources=SimpleNamespace(tmpdir=str(tmp_path))))
        assert log.read_text(), name

    run("reconstruct", *_rec_io(tmp, out))
    run("filter_srtm", {"points": out / "points.laz", "srtm": tmp / "srtm.tif"},
        {"filtered": out / "filtered.laz"})
    run("evaluate", *_eval_io(out, tmp / "lidar.laz", tmp / "srtm.tif", out))
    run("bin_lidar", {"lidar": tmp / "lidar.laz"}, {"blocks": tmp_path / "lidar_blocks"})
    assert (tmp_path / "lidar_blocks" / "lidar.index.json").is_file()
    costs = ["census", "mi"]
    inputs = _plot_inputs(tmp, costs)
    run("plot_evaluation", inputs, {"figures": tmp_path / "figures"}, costs=costs)
    for name in ("points.laz", "dsm.tif", "rec.json", "filtered.laz", "accuracy.json",
                 "distances.npz", "summary_part.json"):
        assert (out / name).read_bytes() == (d / name).read_bytes(), name
    want = plot_evaluation_files(inputs, {"figures": tmp_path / "want"}, costs=costs,
                                 near_threshold_m=CFG["near_threshold_m"])
    names = sorted(p.name for p in (tmp_path / "figures").glob("*.png"))
    assert names == [p.name for p in want] and len(names) == 6
    for png in want:
        assert (tmp_path / "figures" / png.name).read_bytes() == png.read_bytes(), png.name
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith("evaluate_lidar_")] == []


def test_lidar_binned_once_gives_the_same_evaluation(evaluated, tmp_path):
    """Rule bin_lidar's store (the area's LiDAR binned once for every cost) gives each cost's
    evaluate job the outputs it writes binning the LiDAR itself, byte for byte; a store in
    another CRS or block size is not used (the LiDAR is binned again: the same bytes)."""
    tmp, _, _ = evaluated
    blocks = tmp_path / "lidar_blocks"
    meta = bin_lidar_files({"lidar": tmp / "lidar.laz"}, {"blocks": blocks}, cfg=CFG, area={})
    assert horizontal_epsg(meta["crs_wkt"]) == EPSG  # the UTM zone of the LiDAR's centre
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".lidar_blocks")]
    other = tmp_path / "lidar_blocks_25832"
    bin_lidar_files({"lidar": tmp / "lidar.laz"}, {"blocks": other}, cfg=CFG,
                    area={"utm_epsg": 25832})
    coarse = tmp_path / "lidar_blocks_coarse"
    bin_lidar_files({"lidar": tmp / "lidar.laz"}, {"blocks": coarse},
                    cfg={**CFG, "block_size_m": 2 * CFG["block_size_m"]}, area={})
    for cost in ("census", "mi"):
        for store in (blocks, other, coarse):
            out = tmp_path / cost / store.name
            out.mkdir(parents=True)
            inputs, outputs = _eval_io(tmp / cost, tmp / "lidar.laz", tmp / "srtm.tif", out)
            evaluate_files({**inputs, "lidar_blocks": store}, outputs, cfg=CFG, area={}, cost=cost)
            for name in ("accuracy.json", "distances.npz", "summary_part.json"):
                assert (out / name).read_bytes() == (tmp / cost / name).read_bytes(), (cost, store, name)


def test_a_damaged_lidar_store_is_a_clear_error(evaluated, tmp_path):
    tmp, _, _ = evaluated
    blocks = tmp_path / "lidar_blocks"
    bin_lidar_files({"lidar": tmp / "lidar.laz"}, {"blocks": blocks}, cfg=CFG, area={})
    inputs, outputs = _eval_io(tmp / "census", tmp / "lidar.laz", tmp / "srtm.tif", tmp_path)
    victim = sorted(blocks.glob("lidar_*_*.f8"))[0]
    victim.write_bytes(victim.read_bytes()[:-8])
    with pytest.raises(InputError, match=f"{victim.name}.*index says"):
        evaluate_files({**inputs, "lidar_blocks": blocks}, outputs, cfg=CFG, area={}, cost="census")
    (blocks / "lidar.index.json").write_text("{")
    with pytest.raises(InputError, match="lidar.index.json.*malformed"):
        evaluate_files({**inputs, "lidar_blocks": blocks}, outputs, cfg=CFG, area={}, cost="census")
    assert not (tmp_path / "accuracy.json").exists()
