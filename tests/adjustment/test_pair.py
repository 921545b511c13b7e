"""The adjust_optical_rpc and analyse_epipolar scripts on a small written scene: every output,
the injected bias found (manual and automatic tie points), nothing written on failure."""

from __future__ import annotations

import json

import numpy as np
import pytest

from saropt.adjustment.pair import adjust_pair
from saropt.epipolar_files import analyse_epipolar_files
from saropt.errors import ConvergenceError, InputError
from saropt.io.rpc_writers import write_rpc_json
from saropt.sensors.bias import BiasCorrectedModel, ImageBias
from saropt.io.rpc_readers import read_rpc
from saropt.sensors.rpc import RPCModel
from tests.adjustment.conftest import AUTO_TARGET_PX, CFG, H0, LAT0, LON0, TRUE_SHIFT, adjust_outputs

#: issue targets [px]: manual shift (the automatic one: AUTO_TARGET_PX, conftest)
SHIFT_TARGET_PX = 0.1
EPI_CFG = {"height_min_m": -50.0, "height_max_m": 150.0, "height_step_m": 10.0}


def test_adjust_script_finds_the_bias(scene):
    d, inputs = scene
    out = adjust_outputs(d)
    s = adjust_pair(inputs, out, CFG, {"mean_height_m": H0})
    assert all(p.exists() for p in out.values())
    written = json.loads(out["summary"].read_text())["adjustment"]
    # manual alone, and manual + reliable automatic tie points in one weighted adjustment
    assert written["manual"]["tie_points_used"] == 8
    assert abs(written["manual"]["bias_row_px"] - TRUE_SHIFT[0]) < SHIFT_TARGET_PX
    assert abs(written["manual"]["bias_col_px"] - TRUE_SHIFT[1]) < SHIFT_TARGET_PX
    assert written["estimate"] == "manual + automatic tie points"
    comb = written["combined"]
    assert written["tie_points_used"] == comb["manual_used"] + comb["auto_used"]
    assert comb["manual_used"] == 8 and comb["auto_used"] == s["auto_tie_points_used"]
    # the noisier group weighs less per point: the joint STD is below both groups' STDs
    assert written["bias_col_std_px"] < min(written["manual"]["bias_col_std_px"],
                                            s["auto_bias_col_std_px"])
    assert abs(written["bias_row_px"] - TRUE_SHIFT[0]) < SHIFT_TARGET_PX
    assert abs(written["bias_col_px"] - TRUE_SHIFT[1]) < SHIFT_TARGET_PX
    assert written["bias_row_std_px"] > 0 and written["bias_col_std_px"] > 0
    assert written["check_rmse_after_m"] <= 0.5 * written["check_rmse_before_m"]
    assert abs(s["bias_error_col_px"]) < SHIFT_TARGET_PX
    assert s["auto_status"] == "ok" and s["auto_tie_points_used"] >= 10
    assert abs(s["auto_bias_row_px"] - TRUE_SHIFT[0]) < AUTO_TARGET_PX
    assert abs(s["auto_bias_col_px"] - TRUE_SHIFT[1]) < AUTO_TARGET_PX
    # the written RPC is the adjusted one, readable, and shifted by the estimate
    adj = read_rpc(out["rpc_json"])
    opt = read_rpc(inputs["optical"])
    r0, c0 = opt.project(LON0, LAT0, H0)
    r1, c1 = adj.project(LON0, LAT0, H0)
    assert abs((r1 - r0) - written["bias_row_px"]) < 1e-9
    assert abs((c1 - c0) - written["bias_col_px"]) < 1e-9
    assert read_rpc(out["rpb"]).project(LON0, LAT0, H0)[1] == pytest.approx(c1)
    t3 = out["table3"].read_text().splitlines()
    assert t3[0] == "sensor,item,row_px,col_px" and any("STD shift" in x for x in t3)
    t4 = out["table4"].read_text().splitlines()
    assert t4[0].startswith("adjustment,count,mean_m,max_m,rmse_m") and len(t4) == 3

    # the epipolar analysis on the same scene and the adjusted RPC
    fig_dir = d / "figures"
    e_out = {"table": d / "epi.csv", "summary": d / "epi_summary.json", "figures": fig_dir}
    e_in = {"sar_rpc": inputs["sar_rpc"], "optical": inputs["optical"],
            "optical_adjusted_rpc": out["rpc_json"], "sar": inputs["sar"]}
    es = analyse_epipolar_files(e_in, e_out, cfg=EPI_CFG, area={"mean_height_m": H0})
    for key in ("linear_max_abs_px", "quadratic_max_abs_px", "conjugacy_max_px",
                "slope_diff_max", "eq32_residual_max_px"):
        assert np.isfinite(es[key])
    # these analytic RPCs are linear in height: the curves are straight lines
    assert es["linear_max_abs_px"] < 1e-4 and es["quadratic_max_abs_px"] < 1e-4
    names = sorted(p.name for p in fig_dir.glob("*.png"))
    assert [n[:5] for n in names] == ["fig09", "fig10", "fig11", "fig12", "fig13", "fig14",
                                      "fig16"]
    # a SAR RPC whose image shape is unknown (no IMAGE_SHAPE, and LINE_OFF does not give it:
    # a window's RPC) and no SAR image: a clear error, nothing written
    bare = d / "sar_noshape.rpc.json"
    gdal = dict(read_rpc(inputs["sar_rpc"]).to_gdal(), LINE_OFF=-3.0)
    write_rpc_json(bare, RPCModel(gdal))
    with pytest.raises(InputError, match="IMAGE_SHAPE"):
        analyse_epipolar_files(dict(e_in, sar_rpc=bare, sar=None),
                               dict(e_out, table=d / "epi2.csv"), cfg=EPI_CFG,
                               area={"mean_height_m": H0})
    assert not (d / "epi2.csv").exists()


def test_adjust_script_writes_nothing_on_failure(scene, tmp_path):
    _, inputs = scene
    out = adjust_outputs(tmp_path)
    one = tmp_path / "one.csv"
    one.write_text("id,sar_row,sar_col,opt_row,opt_col\nt0,100,100,98,97\n")
    with pytest.raises(InputError, match="1 tie point"):
        adjust_pair(dict(inputs, tie_points=one), out, CFG,
                                          {"mean_height_m": H0})
    with pytest.raises(ConvergenceError, match="did not converge"):
        adjust_pair(inputs, out, dict(CFG, max_iterations=1),
                                          {"mean_height_m": H0})
    assert not any(p.exists() for p in out.values())
    # without combination the written estimate is the manual one
    m_out = adjust_outputs(tmp_path / "manual")
    (tmp_path / "manual").mkdir()
    m = adjust_pair(inputs, m_out, dict(CFG, auto_combine=False),
                                          {"mean_height_m": H0})
    assert m["estimate"] == "manual tie points" and m["combined"] is None
    assert m["bias_row_px"] == m["manual"]["bias_row_px"] and m["tie_points_used"] == 8
    bad = tmp_path / "bad.csv"
    bad.write_text("id,sar_row,sar_col,opt_row,opt_col\nt0,100,100,98,9999\n")
    with pytest.raises(InputError, match="outside the optical image"):
        adjust_pair(dict(inputs, tie_points=bad), out, CFG,
                                          {"mean_height_m": H0})


#: an affine correction exports as a refitted RPC (saropt.sensors.bias); measured there to
#: stay within 1e-3 px of the corrected model
AFFINE_EXPORT_TOL_PX = 1e-3


def test_adjust_script_affine_export(scene, tmp_path):
    _, inputs = scene
    out = adjust_outputs(tmp_path)
    s = adjust_pair(inputs, out, dict(CFG, model="affine",
                                                             auto_tie_points=False),
                                          {"mean_height_m": H0})
    assert s["model"] == "affine" and set(s["parameters"]) == {"m0", "m1", "m2", "n0", "n1", "n2"}
    assert abs(s["bias_col_px"] - TRUE_SHIFT[1]) < 0.5  # 8 points for 6 unknowns: loose

    p = s["parameters"]
    bias = ImageBias.affine(*(p[k]["value"] for k in ("m0", "m1", "m2", "n0", "n1", "n2")))
    opt = read_rpc(inputs["optical"])
    want = BiasCorrectedModel(opt, bias)
    got = read_rpc(out["rpc_json"])
    lon = LON0 + np.linspace(-0.001, 0.001, 7)
    r0, c0 = want.project(lon, LAT0, H0)
    r1, c1 = got.project(lon, LAT0, H0)
    assert np.max(np.hypot(r1 - r0, c1 - c0)) < AFFINE_EXPORT_TOL_PX
    assert "coefficient of col" in out["table3"].read_text()
