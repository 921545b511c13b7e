"""Issue 18 item 2: a SICD in a real area, proven by round trip. The tiny synthetic area's
SAR is written as a SICD NITF with sarpy's writer (tools/sicd_writer.py, the scene's
rigorous geometry); a ``kind: real`` area names it and the tiny scene's optical, SRTM,
LiDAR, tie and check points; its heights equal the synthetic path's (TerraSAR-X
annotation) and its SAR RPC fits as Table 2 asks."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.conftest import REPO_ROOT
from tests.workflow.test_end_to_end import E2E_TIMEOUT_S, snakemake

pytestmark = [pytest.mark.workflow, pytest.mark.slow]

#: the two runs' median height difference over pixels matched in both [m] (the issue's figure)
HEIGHT_MEDIAN_TOL_M = 0.01
#: Table 2's largest check-point residual of the SAR RPC fit [px] (resources/paper_tables.yaml)
TABLE2_CHECK_MAX_PX = 1.2e-3
#: the targets compared: every cost's height map and the SAR RPC fit
COSTS = ("mi", "census", "mi_census")


def _targets(area: str) -> list[str]:
    return ([f"results/{area}/matching/{c}/height.tif" for c in COSTS]
            + [f"results/{area}/sar_rpc/summary_part.json",
               f"results/{area}/preprocess/summary_part.json"])


def _run(workdir: Path, area: str, area_dir: Path) -> None:
    res = snakemake(workdir, "--cores", "2", *_targets(area), "--config", f"areas=[{area}]",
                    f"area_dir={area_dir}", timeout=E2E_TIMEOUT_S)
    if res.returncode != 0:
        logs = "\n".join(p.read_text()[-3000:] for p in (workdir / "logs").rglob("*.log"))
        pytest.fail(f"{area} run failed:\n{res.stderr[-6000:]}\n{logs[-6000:]}")


def sicd_area(tiny_dir: Path, out_dir: Path) -> Path:
    """Write the tiny scene's SAR as a SICD NITF and a real area file naming it; returns the
    area folder (holding ``tinysicd.yaml``)."""
    from saropt.io.raster import read_raster
    from saropt.io.terrasarx import read_tsx_annotation
    from tools.sicd_writer import write_sicd

    scene = tiny_dir / "results" / "tiny" / "scene"
    model, meta = read_tsx_annotation(scene / "sar.xml")
    amplitude, _ = read_raster(scene / "sar.tif")
    out_dir.mkdir(parents=True, exist_ok=True)
    nitf = out_dir / "tiny_sar.nitf"
    write_sicd(nitf, model, amplitude, scp_height_m=float(meta["scene_average_height_m"]), seed=7)
    tiny = yaml.safe_load((REPO_ROOT / "config" / "areas" / "tiny.yaml").read_text())
    area = {"kind": "real", "description": "the tiny scene with its SAR as a SICD NITF",
            **{k: tiny[k] for k in ("centre", "mean_height_m", "utm_epsg")},
            "study": {k: tiny["study"][k] for k in ("rows", "cols")},
            "products": {"sar_annotation": str(nitf), "sar_format": "sicd",
                         **{k: str(scene / f) for k, f in (
                             ("optical", "optical.tif"), ("lidar", "lidar.laz"),
                             ("srtm", "srtm.tif"), ("tie_points", "tie_points.csv"),
                             ("check_points", "check_points.csv"))}}}
    (out_dir / "tinysicd.yaml").write_text(yaml.safe_dump(area, sort_keys=False))
    return out_dir


def compare_runs(tiny_dir: Path, sicd_dir: Path) -> dict:
    """Height and SAR RPC figures of the two runs (the numbers the test bounds)."""
    from saropt.io.raster import read_raster

    out: dict = {}
    for cost in COSTS:
        a, _ = read_raster(tiny_dir / f"results/tiny/matching/{cost}/height.tif")
        b, _ = read_raster(sicd_dir / f"results/tinysicd/matching/{cost}/height.tif")
        both = np.isfinite(a) & np.isfinite(b)
        d = np.abs(a[both] - b[both])
        out[cost] = {"pixels_both": int(both.sum()), "only_one": int((np.isfinite(a) ^ np.isfinite(b)).sum()),
                     "median_abs_dz_m": float(np.median(d)), "p99_abs_dz_m": float(np.percentile(d, 99)),
                     "identical_fraction": float(np.mean(d == 0))}
    for area, root in (("tiny", tiny_dir), ("tinysicd", sicd_dir)):
        rpc = json.loads((root / f"results/{area}/sar_rpc/summary_part.json").read_text())["sar_rpc"]
        out[f"sar_rpc_{area}"] = {k: rpc[k] for k in ("check_max_px", "check_row_std_px",
                                                      "check_col_std_px")}
    pre = json.loads((sicd_dir / "results/tinysicd/preprocess/summary_part.json").read_text())
    out["sicd_sarpy_check"] = pre["preprocess"].get("sicd_sarpy_check")
    return out


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    tiny = tmp_path_factory.mktemp("tiny")
    for d in (tiny,):
        (d / "resources").symlink_to(REPO_ROOT / "resources")
    _run(tiny, "tiny", REPO_ROOT / "config" / "areas")
    sicd = tmp_path_factory.mktemp("tinysicd")
    (sicd / "resources").symlink_to(REPO_ROOT / "resources")
    area_dir = sicd_area(tiny, sicd / "areas")
    _run(sicd, "tinysicd", area_dir)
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
