"""workflow/scripts/match.py on small files: two affine cameras written as exact
(linear) RPCs, images as GeoTIFFs, a flat truth DSM; the script is called with a
stand-in for the `snakemake` object."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from affine import Affine

from tests.conftest import SCRIPTS, config_section
from tests.matching.conftest import DEG_PER_M, TiltedCamera, texture

SCRIPT = SCRIPTS / "match.py"
#: the scene's flat ground [m above the ellipsoid]
GROUND_M = 30.0
#: matched height accuracy on this noise-free pair [m]
HEIGHT_TOL_M = 0.3


def linear_rpc(cam: TiltedCamera, lon_range, lat_range, h_range):
    """RPC00B dict (GDAL keys) of an affine camera: rows and cols are linear in
    (lon, lat, h), so a first-order numerator over a constant denominator is exact."""
    from saropt.sensors.rpc import RPCModel

    off = [0.5 * (a + b) for a, b in (lon_range, lat_range, h_range)]
    sc = [0.5 * (b - a) for a, b in (lon_range, lat_range, h_range)]
    g = np.stack(np.meshgrid(*[np.linspace(-1, 1, 3)] * 3, indexing="ij"), -1).reshape(-1, 3)
    row, col = cam.project(off[0] + sc[0] * g[:, 0], off[1] + sc[1] * g[:, 1],
                           off[2] + sc[2] * g[:, 2])
    design = np.c_[np.ones(len(g)), g]                 # RPC00B terms 1, L, P, H
    d = {"LONG_OFF": off[0], "LAT_OFF": off[1], "HEIGHT_OFF": off[2],
         "LONG_SCALE": sc[0], "LAT_SCALE": sc[1], "HEIGHT_SCALE": sc[2]}
    for key, v in (("LINE", row), ("SAMP", col)):
        o, s = 0.5 * (v.max() + v.min()), 0.5 * (v.max() - v.min())
        coef = np.linalg.lstsq(design, (v - o) / s, rcond=None)[0]
        d[f"{key}_OFF"], d[f"{key}_SCALE"] = o, s
        d[f"{key}_NUM_COEFF"] = list(coef) + [0.0] * 16
        d[f"{key}_DEN_COEFF"] = [1.0] + [0.0] * 19
    return RPCModel(d, shape=cam.shape, height_range=h_range)


def _load_script():
    spec = importlib.util.spec_from_file_location("match_script", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from saropt.io.dem import write_dem
    from saropt.io.raster import write_raster
    from saropt.io.rpc_writers import write_rpc_json
    from saropt.matching.epipolar_volume import _level_coef, warp_slice
    from saropt.matching.projection_grid import fit_projection_grid

    tmp = tmp_path_factory.mktemp("match")
    ref = TiltedCamera(1.0, 0.0, 0.0, shape=(50, 70))
    other = TiltedCamera(0.5, -1.0, 0.3, shape=(160, 260), x0=-10.0, y0=10.0)
    box = ((-5 * DEG_PER_M, 80 * DEG_PER_M), (-60 * DEG_PER_M, 5 * DEG_PER_M), (0.0, 60.0))
    ref_rpc, other_rpc = linear_rpc(ref, *box), linear_rpc(other, *box)
    other_img = texture(other.shape, 3)
    grid = fit_projection_grid(ref, other, ref.shape, 0.0, 60.0)
    sar = np.empty(ref.shape, np.float32)
    ok = np.empty(ref.shape, bool)
    warp_slice(_level_coef(grid, ref.shape, 1), np.full(ref.shape, GROUND_M), 0.0, 1.0,
               grid.h_mid, grid.h_half, other_img.astype(np.float32),
               np.ones(other.shape, bool), sar, ok)
    assert ok.all()
    paths = {k: tmp / f"{k}.tif" for k in ("sar", "optical", "truth_dsm")}
    write_raster(paths["sar"], sar)
    write_raster(paths["optical"], other_img)
    write_rpc_json(tmp / "sar.rpc.json", ref_rpc)
    write_rpc_json(tmp / "optical.rpc.json", other_rpc)
    step = 1.0 * DEG_PER_M
    write_dem(paths["truth_dsm"], np.full((120, 120), GROUND_M, np.float32),
              Affine(step, 0, -20 * DEG_PER_M, 0, -step, 20 * DEG_PER_M),
              vertical_datum="ellipsoid", crs=4326)
    inputs = {k: str(v) for k, v in paths.items()}
    inputs.update(sar_rpc=str(tmp / "sar.rpc.json"), optical_rpc=str(tmp / "optical.rpc.json"))
    return tmp, inputs


def test_match_script_writes_contract_outputs(files):
    from saropt.io.raster import read_raster

    tmp, inputs = files
    out = {k: str(tmp / "census" / f"{k}.tif") for k in ("height", "disparity", "valid")}
    out["summary"] = str(tmp / "census" / "summary_part.json")
    out["figure"] = str(tmp / "census" / "fig.png")
    (tmp / "census").mkdir(exist_ok=True)
    cfg = config_section("matching", height_halfrange_m=6.0, census_window=[5, 5], paths=8,
                         levels=1, p1=0.35, p2=1.4, seed=1)
    snake = SimpleNamespace(input=inputs, output=out, log=[str(tmp / "match.log")],
                            params=SimpleNamespace(cfg=cfg, area={"mean_height_m": 32.0,
                                                                   "name": "unit"}),
                            wildcards=SimpleNamespace(cost="census", area="unit"), threads=2)
    _load_script().main(snake)
    height, meta = read_raster(out["height"])
    valid, _ = read_raster(out["valid"])
    disp, _ = read_raster(out["disparity"])
    assert height.shape == (50, 70) and meta["rpc"] is not None
    ok = valid != 0
    assert ok.mean() > 0.8 and np.isnan(height[~ok]).all()
    assert np.median(np.abs(height[ok] - GROUND_M)) < HEIGHT_TOL_M
    assert np.isfinite(disp[ok]).all()
    s = json.loads(Path(out["summary"]).read_text())["matching"]["census"]
    assert s["height_source"] == "mean"              # no srtm input: the area's mean
    assert s["valid_fraction"] == pytest.approx(ok.mean())
    assert s["median_abs_height_error_m"] < HEIGHT_TOL_M
    assert s["grid_max_error_px"] < 0.05
    assert Path(out["figure"]).stat().st_size > 0
