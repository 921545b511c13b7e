"""Issue 18 item 2: a SICD in a real area, proven by round trip. The tiny synthetic area's
SAR is written as a SICD NITF with sarpy's writer (tools/sicd_writer.py, the scene's
rigorous geometry); a ``kind: real`` area names it and the tiny scene's optical, SRTM,
LiDAR, tie and check points; its heights equal the synthetic path's (TerraSAR-X
annotation) and its SAR RPC fits as Table 2 asks."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tests.conftest import REPO_ROOT
from tests.workflow.real_area_runs import (
    COSTS,
    HEIGHT_MEDIAN_TOL_M,
    TABLE2_CHECK_MAX_PX,
    new_workdir,
    run_area,
    tiny_scene,
    write_real_area,
)
from tests.workflow.real_area_runs import compare_runs as _compare

pytestmark = [pytest.mark.workflow, pytest.mark.slow]


def sicd_area(tiny_dir: Path, out_dir: Path) -> Path:
    """Write the tiny scene's SAR as a SICD NITF and a real area file naming it; returns the
    area folder (holding ``tinysicd.yaml``)."""
    from tools.sicd_writer import write_sicd

    model, meta, amplitude, _ = tiny_scene(tiny_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    nitf = out_dir / "tiny_sar.nitf"
    write_sicd(nitf, model, amplitude, scp_height_m=float(meta["scene_average_height_m"]), seed=7)
    return write_real_area(tiny_dir, out_dir, "tinysicd",
                           {"sar_annotation": str(nitf), "sar_format": "sicd"},
                           "the tiny scene with its SAR as a SICD NITF")


def compare_runs(tiny_dir: Path, sicd_dir: Path) -> dict:
    """Height and SAR RPC figures of the two runs (the numbers the test bounds)."""
    out = _compare(tiny_dir, sicd_dir, "tinysicd")
    out["sicd_sarpy_check"] = out.pop("preprocess").get("sicd_sarpy_check")
    return out


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    tiny = new_workdir(tmp_path_factory, "tiny")
    run_area(tiny, "tiny", REPO_ROOT / "config" / "areas")
    sicd = new_workdir(tmp_path_factory, "tinysicd")
    area_dir = sicd_area(tiny, sicd / "areas")
    run_area(sicd, "tinysicd", area_dir)
    yield tiny, sicd
    shutil.rmtree(tiny, ignore_errors=True)


def test_sicd_area_heights_equal_the_synthetic_path(two_runs):
    figures = compare_runs(*two_runs)
    for cost in COSTS:
        assert figures[cost]["pixels_both"] > 0, figures
        assert figures[cost]["median_abs_dz_m"] <= HEIGHT_MEDIAN_TOL_M, figures
    assert figures["sar_rpc_tinysicd"]["check_max_px"] < TABLE2_CHECK_MAX_PX, figures
    assert max(figures["sicd_sarpy_check"]["image_to_ground_px"],
               figures["sicd_sarpy_check"]["ground_to_image_px"]) < 0.01, figures
