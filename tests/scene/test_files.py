"""The tiny synthetic area through generate_scene, preprocess and scene_truth (their library
entry points, :func:`saropt.scene.files.generate_scene_files`,
:func:`saropt.preprocess.files.preprocess_pair`,
:func:`saropt.scene.truth_files.scene_truth_files`): files, geometric truth of the delivered
products, bias convention; and each rule script's ``main`` hands its ``snakemake`` on to its
entry point."""

from __future__ import annotations

import json

import numpy as np
import pytest

from saropt.config import load_area

from tests.conftest import REPO_ROOT, SCRIPTS, load_script, snakemake_like

#: the delivered optical RPC (bias removed) vs the pushbroom model [px] (issue 4: 0.01 px)
RPC_TOL_PX = 0.01
#: truth_* point columns vs the preprocessed products' models [px]
POINT_TOL_PX = 0.01
#: SRTM-like DEM (ellipsoidal) vs the DSM's mean over the same box [m]: bias 1.5 m + noise
SRTM_MEAN_TOL_M = 4.0

SCHEMA = REPO_ROOT / "workflow" / "schemas" / "area.schema.yaml"
PRE_CFG = {"pixel_spacing_m": 1.0, "speckle_filter": "nlmeans", "nlmeans_h": 0.6,
           "nlmeans_patch_px": 5, "nlmeans_search_px": 15}
SCENE_FILES = {"sar": "sar.tif", "sar_annotation": "sar.xml", "optical": "optical.tif",
               "lidar": "lidar.laz", "srtm": "srtm.tif", "tie_points": "tie_points.csv",
               "check_points": "check_points.csv", "truth_dsm": "truth_dsm.tif",
               "truth": "truth.json"}
PRE_FILES = {"sar": "sar.tif", "sar_annotation": "sar.xml", "optical": "optical.tif",
             "tie_points": "tie_points.csv", "check_points": "check_points.csv",
             "summary": "summary_part.json"}


#: numba threads of the renderers and the truth blocks (the rules' ``threads: 2``)
THREADS = 2


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    from numba import set_num_threads

    from saropt.preprocess.files import preprocess_pair
    from saropt.scene.files import generate_scene_files
    from saropt.scene.truth_files import scene_truth_files

    set_num_threads(THREADS)
    d = tmp_path_factory.mktemp("tiny")
    area = load_area(REPO_ROOT / "config" / "areas" / "tiny.yaml", SCHEMA)
    scene = {k: str(d / "scene" / v) for k, v in SCENE_FILES.items()}
    scene["figure"] = str(d / "figures" / "fig07_scene_images.png")
    generate_scene_files(area, scene, pixel_spacing_m=PRE_CFG["pixel_spacing_m"])
    pre = {k: str(d / "preprocess" / v) for k, v in PRE_FILES.items()}
    preprocess_pair({k: scene[k] for k in PRE_FILES if k != "summary"}, pre, area=area,
                    cfg=PRE_CFG)
    truth_out = {"coregistered": str(d / "scene" / "truth_optical_in_sar.tif"),
                 "summary": str(d / "scene" / "summary_part.json"),
                 "figure": str(d / "figures" / "fig08_pair_in_sar_geometry.png")}
    scene_truth_files({"sar": pre["sar"], "sar_annotation": pre["sar_annotation"],
                       "optical": pre["optical"], "truth_dsm": scene["truth_dsm"],
                       "truth": scene["truth"]}, truth_out, area=area)
    return d, area, scene, pre, truth_out


@pytest.mark.parametrize("script, module, entry", [
    ("generate_scene", "saropt.scene.files", "generate_scene_files"),
    ("preprocess", "saropt.preprocess.files", "preprocess_pair"),
    ("scene_truth", "saropt.scene.truth_files", "scene_truth_files"),
])
def test_script_main_calls_its_entry_point(script, module, entry, tmp_path, monkeypatch):
    """The rule's input / output / params reach the entry point as plain dicts and keywords,
    the log goes to ``snakemake.log[0]``; numba runs on the rule's threads (generate_scene:
    the scene config's ``render_threads`` when set)."""
    import importlib
    import logging

    import numba

    calls = []
    monkeypatch.setattr(importlib.import_module(module), entry,
                        lambda *a, **k: calls.append((a, k)))
    area, cfg = {"name": "tiny", "mean_height_m": 500.0}, {"render_threads": 1}
    log_file = tmp_path / "rule.log"
    sm = snakemake_like(input={"sar": tmp_path / "in.tif"}, output={"sar": tmp_path / "out.tif"},
                        params={"area": area, "cfg": cfg, "preprocess": {"pixel_spacing_m": 1}},
                        log=[log_file], wildcards={"area": "tiny"}, threads=THREADS)
    before = numba.get_num_threads()
    try:
        load_script(SCRIPTS / f"{script}.py").main(sm)
        threads = numba.get_num_threads()
    finally:
        numba.set_num_threads(before)
        for h in [h for h in logging.root.handlers
                  if getattr(h, "baseFilename", None) == str(log_file)]:
            logging.root.removeHandler(h)
            h.close()
    (args, kwargs), = calls
    ins, outs = {"sar": str(tmp_path / "in.tif")}, {"sar": str(tmp_path / "out.tif")}
    if script == "generate_scene":
        assert args == (area, outs) and kwargs == {"pixel_spacing_m": 1.0} and threads == 1
        assert type(kwargs["pixel_spacing_m"]) is float
    elif script == "preprocess":
        assert args == (ins, outs) and kwargs == {"area": area, "cfg": cfg}
        assert type(kwargs["area"]) is dict and type(kwargs["cfg"]) is dict
    else:
        assert args == (ins, outs) and kwargs == {"area": area} and threads == THREADS
    assert all(type(a) is dict for a in args)
    assert log_file.exists()


def test_all_files_written(tiny):
    d, _, scene, pre, truth_out = tiny
    for p in list(scene.values()) + list(pre.values()) + list(truth_out.values()):
        assert (d / p).is_file(), p
    summary = json.loads(open(truth_out["summary"]).read())["scene"]
    assert np.isfinite(summary["correlation"]) and summary["mutual_information_bits"] > 0
    assert 0.2 < summary["both_visible_fraction"] <= 1.0


def test_delivered_rpc_minus_bias_is_the_pushbroom_model(tiny):
    from saropt.io.raster import read_raster
    from saropt.sensors.pushbroom import PushbroomModel

    _, area, scene, _, _ = tiny
    truth = json.loads(open(scene["truth"]).read())
    pb = PushbroomModel.from_dict(truth["optical"]["pushbroom"])
    _, meta = read_raster(scene["optical"])
    b = truth["optical_rpc_bias_raw_px"]
    rng = np.random.default_rng(0)
    rows, cols = pb.shape
    r, c = rng.uniform(0, rows - 1, 500), rng.uniform(0, cols - 1, 500)
    h = rng.uniform(*truth["height_range_m"], 500)
    lon, lat = pb.localize(r, c, h)
    rr, cc = meta["rpc"].project(lon, lat, h)
    assert np.max(np.hypot(rr + b["row"] - r, cc + b["col"] - c)) < RPC_TOL_PX
    assert truth["optical_rpc_bias_px"] == area["optical"]["rpc_bias_px"]


def test_points_match_the_preprocessed_models_with_the_bias_convention(tiny):
    from saropt.io.points import read_points
    from saropt.io.raster import read_raster
    from saropt.io.terrasarx import read_tsx_annotation

    _, _, scene, pre, _ = tiny
    truth = json.loads(open(scene["truth"]).read())
    sar, _ = read_tsx_annotation(pre["sar_annotation"])
    _, meta = read_raster(pre["optical"])
    b = truth["optical_rpc_bias_px"]
    for name in ("tie_points", "check_points"):
        t = read_points(pre[name])
        lon, lat, h = t.extra["lon"], t.extra["lat"], t.extra["height_m"]
        sr, sc = sar.project(lon, lat, h)
        assert np.max(np.abs(sr - t.extra["truth_sar_row"])) < POINT_TOL_PX
        assert np.max(np.abs(sc - t.extra["truth_sar_col"])) < POINT_TOL_PX
        orr, oc = meta["rpc"].project(lon, lat, h)
        # row_true = row_rpc + bias.row (the n0 / m0 the adjustment must find)
        assert np.max(np.abs(orr + b["row"] - t.extra["truth_opt_row"])) < POINT_TOL_PX
        assert np.max(np.abs(oc + b["col"] - t.extra["truth_opt_col"])) < POINT_TOL_PX
        assert 0 < np.std(t.sar_row - t.extra["truth_sar_row"]) < 1.0  # sub-pixel noise
    assert len(read_points(pre["tie_points"])) == 6


def test_reference_data(tiny):
    from saropt.io.dem import read_dem, sample_dem
    from saropt.io.las import read_points
    from saropt.io.raster import read_raster

    _, area, scene, _, _ = tiny
    truth = json.loads(open(scene["truth"]).read())
    xyz, crs, _ = read_points(scene["lidar"])
    assert crs.to_epsg() == truth["utm_epsg"]
    st, ref = area["study"], area["reference"]
    box = (st["cols"] + 2 * ref["lidar_margin_m"]) * (st["rows"] + 2 * ref["lidar_margin_m"])
    assert len(xyz) / box == pytest.approx(ref["lidar_density_per_m2"], rel=1e-3)
    dem = read_dem(scene["srtm"])  # EGM96 in the file, ellipsoidal once read
    dsm, _ = read_raster(scene["truth_dsm"])
    h = sample_dem(dem, truth["centre"]["lon"], truth["centre"]["lat"])
    assert abs(float(h) - float(np.mean(dsm))) < SRTM_MEAN_TOL_M + 3 * float(np.std(dsm)) ** 0.5
    raw, _ = read_raster(scene["srtm"])
    assert np.all(raw == np.round(raw))  # whole metres, as SRTM


#: a truth height lies on the truth DSM at its SAR localization within this [m] (the
#: crossing refinement is exact; the DSM is bilinear on 0.5 m posts, so roof edges blur)
TRUTH_ON_DSM_TOL_M = 0.3


def test_truth_heights_lie_on_the_dsm_and_layover_is_counted(tiny):
    """Band 3 is the highest crossing of each SAR pixel's locus that the SAR sees, band 4
    the number of crossings: the point localized at its height lies on the DSM, layover
    (> 1 crossing) occurs in a city and radar-shadowed top crossings give way to lower ones."""
    from saropt.io.dem import read_dem, sample_dem
    from saropt.io.terrasarx import read_tsx_annotation

    _, _, scene, pre, truth_out = tiny
    import rasterio

    with rasterio.open(truth_out["coregistered"]) as ds:
        assert ds.count == 4
        height, crossings = ds.read(3), ds.read(4)
    seen = np.isfinite(height)
    assert np.all(crossings[seen] >= 1)
    assert 0.0 < np.mean(crossings > 1) < 0.9          # layover, but not everywhere
    sar, _ = read_tsx_annotation(pre["sar_annotation"])
    dsm = read_dem(scene["truth_dsm"])
    rr, cc = np.nonzero(seen)
    pick = np.random.default_rng(1).choice(rr.size, 400, replace=False)
    r, c = rr[pick].astype(float), cc[pick].astype(float)
    h = height[rr[pick], cc[pick]].astype(float)
    lon, lat = sar.localize(r, c, h)
    d = np.abs(sample_dem(dsm, lon, lat) - h)
    assert np.median(d) < 0.05 and np.mean(d < TRUTH_ON_DSM_TOL_M) > 0.95
    summary = json.loads(open(truth_out["summary"]).read())["scene"]
    assert summary["layover_fraction"] == pytest.approx(np.mean(crossings > 1))
