"""Issue 18 items 3-5, end to end: a minimal real area (SAR + optical + DEM only: no
LiDAR, no tie points, no check points) runs to a DSM, a LAZ and the HTML tables. The tiny
synthetic area's SAR is written as a SICD NITF (tools/sicd_writer.py, as in
test_sicd_area.py); the area names it, the tiny scene's optical image and its SRTM.

The automatic tie points fail on the tiny scene (one match of 36 candidates), as they do
on Munich and Berlin (4 of 200, none kept by the outlier rejection): without a fallback the adjustment stops naming the numbers
found and needed; with ``adjustment.vendor_rpc_fallback`` the vendor RPC is kept and every
table the area cannot measure says so."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from tests.conftest import REPO_ROOT
from tests.workflow.conftest import E2E_TIMEOUT_S, snakemake
from tests.workflow.real_area_runs import sicd_area

pytestmark = [pytest.mark.workflow, pytest.mark.slow]

AREA = "tinymin"
#: one cost keeps the run short; the others take the same path
COST = "census"


def _minimal_area(tiny_dir: Path, out_dir: Path) -> Path:
    """The SICD area of test_sicd_area.py less its LiDAR, tie and check points."""
    area_dir, _ = sicd_area(tiny_dir, out_dir)
    area = yaml.safe_load((area_dir / "tinysicd.yaml").read_text())
    for key in ("lidar", "tie_points", "check_points"):
        del area["products"][key]
    area["description"] = "the tiny scene as a SICD NITF with optical and SRTM only"
    (area_dir / f"{AREA}.yaml").write_text(yaml.safe_dump(area, sort_keys=False))
    return area_dir


def _override(workdir: Path, **adjustment) -> Path:
    path = workdir / "override.yaml"
    path.write_text(yaml.safe_dump({"matching": {"costs": [COST]}, "adjustment": adjustment}))
    return path


def _logs(workdir: Path) -> str:
    return "\n".join(p.read_text()[-3000:] for p in (workdir / "logs").rglob("*.log"))


@pytest.fixture(scope="module")
def minimal_run(tmp_path_factory):
    tiny = tmp_path_factory.mktemp("tiny_scene")
    (tiny / "resources").symlink_to(REPO_ROOT / "resources")
    scene = [f"results/tiny/scene/{f}" for f in ("sar.tif", "sar.xml", "optical.tif", "srtm.tif")]
    res = snakemake(tiny, "--cores", "2", *scene, "--config", "areas=[tiny]",
                    f"area_dir={REPO_ROOT / 'config' / 'areas'}", timeout=E2E_TIMEOUT_S)
    assert res.returncode == 0, res.stderr[-6000:]
    work = tmp_path_factory.mktemp("tinymin")
    (work / "resources").symlink_to(REPO_ROOT / "resources")
    area_dir = _minimal_area(tiny, work / "areas")
    args = ("--config", f"areas=[{AREA}]", f"area_dir={area_dir}")
    config = str(REPO_ROOT / "config" / "config.yaml")
    # no fallback: the adjustment stops, naming the numbers
    strict = snakemake(work, "--cores", "2", f"results/{AREA}/adjustment/summary_part.json",
                       "--configfile", config, str(_override(work)), *args,
                       timeout=E2E_TIMEOUT_S)
    log = work / "logs" / AREA / "adjustment" / "adjust_optical_rpc.log"
    strict_log = log.read_text() if log.is_file() else ""  # the next run writes it anew
    # with it: everything
    done = snakemake(work, "--cores", "2", "--configfile", config,
                     str(_override(work, vendor_rpc_fallback=True)), *args,
                     timeout=E2E_TIMEOUT_S)
    if done.returncode != 0:
        pytest.fail(f"{AREA} run failed:\n{done.stderr[-6000:]}\n{_logs(work)[-6000:]}")
    return work, (strict.returncode, strict_log)


def test_too_few_automatic_tie_points_stop_naming_the_numbers(minimal_run):
    _, (returncode, log) = minimal_run
    assert returncode != 0
    assert "TiePointError" in log and "6 needed" in log and "products.tie_points" in log, log


def test_minimal_area_gives_a_dsm_a_laz_and_the_tables(minimal_run):
    from saropt.io.las import read_points
    from saropt.io.raster import read_raster

    work, _ = minimal_run
    rec = work / "results" / AREA / "reconstruction" / COST
    dsm, _ = read_raster(rec / "dsm_filled.tif")
    assert dsm.size > 0
    xyz, _, _ = read_points(rec / "points.laz")
    assert len(xyz) > 0
    assert not (work / "results" / AREA / "evaluation").exists()
    summary = json.loads((work / "results" / AREA / "summary.json").read_text())
    assert summary["inputs"] == {"lidar": False, "tie_points": False, "check_points": False}
    assert set(summary["not_measured"]) == {"table3", "table4", "table5", "table6"}
    assert "accuracy" not in summary
    assert summary["adjustment"]["height_source"] == "srtm"
    for table, words in (("table4", "no check points"), ("table5", "no LiDAR"),
                         ("table6", "no LiDAR")):
        page = (work / "results" / "tables" / f"{table}.html").read_text()
        assert f"not measured ({words})" in page, page
    assert "not measured (no LiDAR)" in (work / "results" / "tables.md").read_text()
