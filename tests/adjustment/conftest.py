"""Builders shared by the adjustment tests: a small rendered SAR-optical pair whose optical
RPC carries a known bias (:func:`pair`, :func:`make_census_pair`), the validated adjustment
config of its tie-point search (:data:`CFG`), noisy manual tie / check points
(:func:`noisy_points`) and the outputs of the adjust_optical_rpc rule (:func:`adjust_outputs`)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from saropt.geodesy import lonlat_to_utm, utm_epsg
from saropt.io.las import write_points as write_las
from saropt.io.points import PointTable, write_points
from saropt.io.raster import write_raster
from saropt.io.rpc_writers import write_rpc_json
from saropt.sensors.bias import BiasCorrectedModel, ImageBias
from saropt.sensors.rpc import RPCModel
from tests.conftest import config_section

#: the issue's target for automatic tie points: bias recovered within this [px]
AUTO_TARGET_PX = 0.2
#: the optical RPC's injected bias (row, col) [px]
TRUE_SHIFT = (-0.5, -2.5)
#: rows and cols of both images of the pair [px]
N_PX = 240
#: height of the flat ground [m]
H0 = 570.0
M_PER_DEG_LAT = 111_200.0
#: centre of the scene [deg]
LAT0, LON0 = 48.14, 11.57
SEED = 36
#: measurement noise of the written tie / check points [px]; with 8 tie points the mean's
#: STD is 0.018 px, so the 0.1 px target tests the plumbing, not the luck of the draw
NOISE_PX = 0.05
#: the validated adjustment section (the shipped values) with this small scene's tie-point search
CFG = config_section("adjustment", auto_method="corners", auto_candidates=60, auto_template_px=15, auto_search_px=8,
                     auto_similarity="mi", auto_min_score=0.3)


def _rpc(line, samp):
    names = ["1", "L", "P", "H"]
    den = [1.0] + [0.0] * 19
    return RPCModel.from_gdal({
        "LAT_OFF": LAT0, "LONG_OFF": LON0, "HEIGHT_OFF": H0, "HEIGHT_SCALE": 100.0,
        "LAT_SCALE": 120.0 / M_PER_DEG_LAT,
        "LONG_SCALE": 120.0 / (M_PER_DEG_LAT * np.cos(np.radians(LAT0))),
        "LINE_OFF": 119.5, "SAMP_OFF": 119.5, "LINE_SCALE": 120.0, "SAMP_SCALE": 120.0,
        "LINE_NUM_COEFF": [line.get(t, 0.0) for t in names] + [0.0] * 16,
        "SAMP_NUM_COEFF": [samp.get(t, 0.0) for t in names] + [0.0] * 16,
        "LINE_DEN_COEFF": den, "SAMP_DEN_COEFF": den})


def pair_models():
    """The (SAR, optical) RPCs of the pair, the optical one without its bias."""
    # SAR: 1 m pixels, 1 m of height moves 2.36 px in range (23 deg incidence); optical:
    # 1 m pixels, slightly rotated, 0.09 px per metre of height (5 deg off-nadir)
    sar = _rpc({"P": -1.0}, {"L": 1.0, "H": -2.36 * 100 / 120})
    opt = _rpc({"P": -0.995, "L": 0.1}, {"L": 0.995, "P": 0.1, "H": 0.09 * 100 / 120})
    return sar, opt


def city_texture(rng):
    """A 'city' of blocks on a 0.25 m grid over 360 m x 360 m (values 0-1)."""
    n = 1440
    t = np.full((n, n), 0.3, np.float32)
    for _ in range(260):
        r, c = rng.integers(0, n, 2)
        hr, hc = rng.integers(16, 100, 2)
        t[r:r + hr, c:c + hc] = rng.uniform(0.0, 1.0)
    return cv2.GaussianBlur(t, (0, 0), 1.5)


def render(model, texture, rows, cols):
    """``texture`` (a :func:`city_texture`) seen by ``model`` at height :data:`H0`."""
    g = np.meshgrid(np.arange(rows, dtype=float), np.arange(cols, dtype=float), indexing="ij")
    lon, lat = model.localize(g[0], g[1], H0)
    # texture pixel of (lon, lat): 0.25 m posts, centred on (LON0, LAT0)
    y = (LAT0 - lat) * M_PER_DEG_LAT / 0.25 + 720
    x = (lon - LON0) * M_PER_DEG_LAT * np.cos(np.radians(LAT0)) / 0.25 + 720
    return cv2.remap(texture, x.astype(np.float32), y.astype(np.float32), cv2.INTER_LINEAR)


@pytest.fixture(scope="module")
def pair():
    """(sar, opt, sar_img, opt_img): the optical image rendered with :data:`TRUE_SHIFT`."""
    rng = np.random.default_rng(SEED)
    sar, opt = pair_models()
    truth = BiasCorrectedModel(opt, ImageBias.shift(*TRUE_SHIFT))
    tex = city_texture(rng)
    # SAR: reversed contrast, non-linear, multiplicative speckle after multi-looking (L=6)
    sar_img = (0.05 + (1.0 - render(sar, tex, N_PX, N_PX)) ** 2)
    sar_img = sar_img * rng.gamma(6.0, 1 / 6.0, sar_img.shape)
    opt_img = render(truth, tex, N_PX, N_PX) * 2047 + rng.normal(0, 20, (N_PX, N_PX))
    return sar, opt, sar_img.astype(np.float32), opt_img.astype(np.float32)


def make_census_pair():
    """:func:`pair` with the SAR in the optical's sense of contrast (census, like
    the matcher's census cost, compares orders: a reversed contrast flips every bit) and a
    fine texture on the blocks (census sees local order, not flat blocks)."""
    rng = np.random.default_rng(SEED)
    sar, opt = pair_models()
    truth = BiasCorrectedModel(opt, ImageBias.shift(*TRUE_SHIFT))
    tex = city_texture(rng)
    fine = cv2.GaussianBlur(rng.random(tex.shape).astype(np.float32), (0, 0), 6.0)
    tex = np.clip(tex + 0.08 * (fine - fine.mean()) / fine.std(), 0.0, 1.0)
    sar_img = (0.05 + render(sar, tex, N_PX, N_PX) ** 2) * rng.gamma(6.0, 1 / 6.0, (N_PX, N_PX))
    opt_img = render(truth, tex, N_PX, N_PX) * 2047 + rng.normal(0, 20, (N_PX, N_PX))
    return sar, opt, sar_img.astype(np.float32), opt_img.astype(np.float32)


def noisy_points(sar, truth, n, rng, prefix):
    """``n`` tie / check points near the centre, their optical positions with
    :data:`NOISE_PX` of noise."""
    lon = LON0 + rng.uniform(-0.0011, 0.0011, n)
    lat = LAT0 + rng.uniform(-0.0007, 0.0007, n)
    sr, sc = sar.project(lon, lat, H0)
    orow, ocol = truth.project(lon, lat, H0)
    e = rng.normal(0, NOISE_PX, (2, n))
    return PointTable(np.array([f"{prefix}{i}" for i in range(n)]), sr, sc, orow + e[0],
                      ocol + e[1])


def adjust_outputs(d):
    """The outputs of the adjust_optical_rpc rule, in folder ``d``."""
    return {"rpc_json": d / "adj.rpc.json", "rpb": d / "adj.RPB", "table3": d / "t3.csv",
            "table4": d / "t4.csv", "summary": d / "adj_summary.json",
            "figure": d / "fig15.png"}


#: issue target of the automatic tie points' shift [px]
AUTO_TARGET_PX = 0.2


def write_scene_files(d, pair, *, seed: int, lidar_step_m: float) -> None:
    """The pair's SAR RPC, both images, 8 tie and 20 check points (noise from ``seed``) and
    a flat LiDAR every ``lidar_step_m`` over 400 x 400 m, written to folder ``d``."""
    sar, opt, sar_img, opt_img = pair
    rng = np.random.default_rng(seed)
    truth = BiasCorrectedModel(opt, ImageBias.shift(*TRUE_SHIFT))
    write_rpc_json(d / "sar.rpc.json", sar)
    write_raster(d / "sar.tif", sar_img)
    write_raster(d / "optical.tif", opt_img, rpc=opt)
    write_points(d / "tie.csv", noisy_points(sar, truth, 8, rng, "t"))
    write_points(d / "check.csv", noisy_points(sar, truth, 20, rng, "c"))
    epsg = utm_epsg(LON0, LAT0)
    x0, y0 = lonlat_to_utm(LON0, LAT0, epsg)
    g = np.arange(-200.0, 200.0, lidar_step_m)
    xx, yy = np.meshgrid(x0 + g, y0 + g)
    write_las(d / "lidar.laz", np.column_stack([xx.ravel(), yy.ravel(),
                                                np.full(xx.size, H0)]), epsg=epsg)


@pytest.fixture(scope="module")
def scene(pair, tmp_path_factory):
    """A small written scene of the pair (SAR RPC, both images, 8 tie and 20 check points,
    a flat LiDAR, the injected bias): ``(folder, adjust_pair's inputs)``."""
    d = tmp_path_factory.mktemp("scene")
    write_scene_files(d, pair, seed=7, lidar_step_m=0.7)
    (d / "truth.json").write_text(json.dumps(
        {"optical_rpc_bias_px": {"row": TRUE_SHIFT[0], "col": TRUE_SHIFT[1]}}))
    inputs = {"sar_rpc": d / "sar.rpc.json", "sar": d / "sar.tif", "optical": d / "optical.tif",
              "tie_points": d / "tie.csv", "check_points": d / "check.csv",
              "lidar": d / "lidar.laz", "srtm": None, "truth": d / "truth.json"}
    return d, inputs
