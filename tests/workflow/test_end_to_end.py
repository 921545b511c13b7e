"""Workflow layer: the job graph, config errors at start-up, and a real end-to-end run on
the tiny synthetic area (CI executes it), plus incremental reruns."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import REPO_ROOT
from tests.workflow.conftest import E2E_TIMEOUT_S, jobs_of, snakemake

pytestmark = pytest.mark.workflow

def test_dry_run_default_workflow(tmp_path):
    res = snakemake(tmp_path, "-n", "--config", f"area_dir={REPO_ROOT / 'config' / 'areas'}")
    assert res.returncode == 0, res.stdout + res.stderr
    jobs = jobs_of(res.stdout)
    assert jobs.get("generate_scene") == 2
    assert jobs.get("match") or jobs.get("match_tile")


def test_unknown_config_key_stops_the_run(tmp_path):
    override = tmp_path / "override.yaml"
    override.write_text("matching:\n  pathz: 8\n")
    res = snakemake(
        tmp_path, "-n", "--configfile", str(REPO_ROOT / "config" / "config.yaml"), str(override),
        "--config", f"area_dir={REPO_ROOT / 'config' / 'areas'}",
    )
    assert res.returncode != 0
    assert "matching.pathz" in res.stdout + res.stderr


# the tiny area run (fixture ``tiny_run``) is session-scoped in tests/workflow/conftest.py,
# shared with the SICD round trip (tests/workflow/test_sicd_area.py)


def test_tiny_end_to_end_summary(tiny_run):
    summary = json.loads((tiny_run / "results" / "tiny" / "summary.json").read_text())
    for key in ("sar_rpc", "adjustment", "epipolar", "matching", "accuracy"):
        assert key in summary, f"summary.json lacks {key!r}"
    # the SAR RPC reproduces the rigorous model far below a pixel (Table 2 order of magnitude)
    assert summary["sar_rpc"]["check_max_px"] < 0.01
    for cost, acc in summary["accuracy"].items():
        assert acc["points"] > 0, cost
    # metres; a sanity bound on the default cost (the paper's areas are ~2 m). MI alone on
    # this 200 x 300 px scene is at chance (median error ~10 m, as a random height in +-20 m;
    # docs/studies/matching-error-budget.md), so it is not bounded here.
    assert summary["accuracy"]["mi_census"]["original"]["q50"] < 5.0
    assert (tiny_run / "results" / "tables.md").is_file()


def test_confidence_threshold_removes_what_it_says(tiny_run):
    """Issue 26: valid.tif is every consistent height (finite in height.tif) whose confidence
    reaches matching.confidence_min, no more and no less; the summary's shares agree."""
    from saropt.io.raster import read_raster

    summary = json.loads((tiny_run / "results" / "tiny" / "summary.json").read_text())
    for cost, m in summary["matching"].items():
        d = tiny_run / "results" / "tiny" / "matching" / cost
        h, _ = read_raster(d / "height.tif")
        v, _ = read_raster(d / "valid.tif")
        c, _ = read_raster(d / "confidence.tif")
        cmin = m["confidence_min"]
        assert 0 < cmin < 1, cost
        with np.errstate(invalid="ignore"):
            expected = np.isfinite(h) & (c >= cmin)
        assert np.array_equal(v != 0, expected), cost
        assert 0 < expected.sum() < np.isfinite(h).sum(), cost   # it removes some, keeps some
        assert m["consistent_fraction"] == pytest.approx(np.isfinite(h).mean(), abs=1e-9), cost


def test_matching_parameter_reruns_only_matching_and_after(tiny_run, tmp_path):
    override = tmp_path / "override.yaml"
    override.write_text("matching:\n  p2: 2.9\n")
    res = snakemake(
        tiny_run, "-n", "--configfile", str(REPO_ROOT / "config" / "config.yaml"), str(override),
        "--config", "areas=[tiny]", f"area_dir={REPO_ROOT / 'config' / 'areas'}",
    )
    assert res.returncode == 0, res.stdout + res.stderr
    jobs = jobs_of(res.stdout)
    upstream = {"generate_scene", "preprocess", "fit_sar_rpc", "adjust_optical_rpc", "analyse_epipolar", "scene_truth"}
    assert not upstream & set(jobs), f"a matching parameter reran upstream rules: {jobs}"
    assert jobs.get("match") or jobs.get("match_tile"), jobs


def test_tiny_scene_is_as_hard_as_real_pairs(tiny_run):
    """Issue 13: the tiny area's pair in band (correlation, MI, census / MI window
    matchability: saropt.scene.realism.TARGETS), with what changed between the dates."""
    scene = json.loads((tiny_run / "results" / "tiny" / "summary.json").read_text())["scene"]
    realism = scene["realism"]
    assert realism["all_in_band"], realism
    assert scene["matchability_windows"] >= 30
    change = scene["change"]
    assert change["reference_epoch"] == "sar" and change["dsm_changed_fraction"] > 0
    assert change["objects"]["sar"]["cars"] > 0 and change["objects"]["optical"]["cars"] > 0


def test_library_change_reruns_the_rules_that_import_it(tiny_run, tmp_path):
    """Issue 17 item 6: a rule's ``params: code=`` is the digest of the saropt modules its
    script imports (saropt.code_digest), so the finished tiny run, planned against a copy of
    the library, plans nothing when the copy is the same and reruns ``evaluate`` (and what
    follows it, not what precedes it) when a module only ``evaluate`` imports changed."""
    import os

    import saropt

    copy = tmp_path / "src"
    shutil.copytree(Path(saropt.__file__).parent, copy / "saropt",
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = {**os.environ, "PYTHONPATH": str(copy)}
    cmd = [sys.executable, "-m", "snakemake", "-n", "--snakefile", str(REPO_ROOT / "Snakefile"),
           "--directory", str(tiny_run), "--configfile", str(REPO_ROOT / "config" / "config.yaml"),
           "--config", "areas=[tiny]", f"area_dir={REPO_ROOT / 'config' / 'areas'}"]
    same = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert same.returncode == 0, same.stdout + same.stderr
    assert "Nothing to be done" in same.stdout + same.stderr, jobs_of(same.stdout)
    module = copy / "saropt" / "evaluation" / "files.py"
    module.write_text(module.read_text() + "\n# a change to the library code\n")
    changed = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert changed.returncode == 0, changed.stdout + changed.stderr
    jobs = jobs_of(changed.stdout)
    assert jobs.get("evaluate"), jobs
    assert "params" in (changed.stdout + changed.stderr).lower()
    upstream = {"generate_scene", "preprocess", "fit_sar_rpc", "adjust_optical_rpc",
                "analyse_epipolar", "scene_truth", "match", "reconstruct", "filter_srtm"}
    assert not upstream & set(jobs), f"a change to evaluate's code reran upstream rules: {jobs}"


@pytest.mark.slow
@pytest.mark.parametrize("area", ["munich", "berlin"])
def test_shipped_areas_are_as_hard_as_real_pairs(area, tmp_path):
    """Issue 13: every shipped area's scene, generated and resampled by the workflow, has
    its four realism figures in the band of real urban pairs (one set of renderer laws)."""
    target = f"results/{area}/scene/summary_part.json"
    res = snakemake(tmp_path, "--cores", "2", target,
                    "--config", f"area_dir={REPO_ROOT / 'config' / 'areas'}",
                    timeout=E2E_TIMEOUT_S)
    assert res.returncode == 0, res.stderr[-4000:]
    scene = json.loads((tmp_path / target).read_text())["scene"]
    assert scene["realism"]["all_in_band"], scene["realism"]


def test_a_copied_finished_run_plans_nothing(tiny_run, tmp_path):
    """Issue 16 item 6: no rule param holds a machine path, so a finished project moved or
    copied elsewhere (cp -a) is up to date there."""
    import shutil

    moved = tmp_path / "moved"
    shutil.copytree(tiny_run, moved, symlinks=True)
    res = snakemake(moved, "-n", "--config", "areas=[tiny]", f"area_dir={REPO_ROOT / 'config' / 'areas'}")
    assert res.returncode == 0, res.stdout + res.stderr
    assert "Nothing to be done" in res.stdout + res.stderr, jobs_of(res.stdout)


def test_summary_holds_results_only_and_runtime_the_measurements(tiny_run):
    """Issue 16 item 8: summary.json is the same bytes for the same config (no seconds or
    peak memory in it); those are in runtime.json."""
    from saropt.summary import split_runtime

    summary = json.loads((tiny_run / "results" / "tiny" / "summary.json").read_text())
    runtime = json.loads((tiny_run / "results" / "tiny" / "runtime.json").read_text())
    assert split_runtime(summary)[1] == {}
    assert runtime["preprocess"]["seconds"] > 0 and runtime["scene"]["generation_seconds"] > 0


# ----------------------------------------------------------------------------- the report
#: wall-clock limit of `snakemake --report` on the finished tiny run [s]
REPORT_TIMEOUT_S = 600
#: wall-clock limit of one headless Chromium page dump [s]
CHROMIUM_TIMEOUT_S = 120
#: headless Chromium (Debian package chromium), if installed
CHROMIUM = next(filter(None, (shutil.which(n) for n in ("chromium", "chromium-browser",
                                                         "google-chrome"))), None)
#: the landing page's heading (workflow/report/workflow.rst)
LANDING_HEADING = "saropt: SAR-optical stereogrammetry over urban areas"


@pytest.fixture(scope="module")
def tiny_report(tiny_run) -> Path:
    path = tiny_run / "report.html"
    res = snakemake(tiny_run, "--config", "areas=[tiny]",
                    f"area_dir={REPO_ROOT / 'config' / 'areas'}", "--report", str(path),
                    timeout=REPORT_TIMEOUT_S)
    assert res.returncode == 0 and path.is_file(), res.stdout[-3000:] + res.stderr[-3000:]
    return path


def report_var(page: str, name: str):
    """The JSON object the report's scripts hold as ``var <name> = {...}``."""
    m = re.search(rf"var {name} = (?=\{{)", page)
    assert m, f"report has no 'var {name}'"
    return json.JSONDecoder().raw_decode(page, m.end())[0]


def expected_tables(tiny_run):
    import yaml

    from saropt.summary import build_tables

    layout = yaml.safe_load((REPO_ROOT / "resources" / "paper_tables.yaml").read_text())
    summary = json.loads((tiny_run / "results" / "tiny" / "summary.json").read_text())
    return summary, build_tables({"tiny": summary}, layout["tables"], layout["paper"],
                                 layout.get("previous"))


def data_uri_text(uri: str) -> str:
    import base64

    head, _, data = uri.partition(",")
    assert head.endswith(";base64"), head
    return base64.b64decode(data).decode("utf-8")


def test_report_shows_every_table_in_the_page_and_every_result_has_its_caption(
        tiny_report, tiny_run):
    """Issue 17 item 5: each table is an HTML page in the report (text/html: Snakemake's
    viewer shows it inline), holding every cell; each result has a caption of its own;
    the landing page describes the workflow."""
    from tests.conftest import HtmlCells

    page = tiny_report.read_text()
    results = report_var(page, "results")
    summary, tables = expected_tables(tiny_run)
    for table in tables:
        entry = results[f"results/tables/{table.id}.html"]
        assert entry["mime_type"] == "text/html"
        cells = HtmlCells()
        cells.feed(data_uri_text(entry["data_uri"]))
        assert cells.rows == [table.header, *table.rows], table.id
    # a value checked by hand: Table 6's census median is summary.json's, to 3 decimals
    (t6,) = [t for t in tables if t.id == "table6"]
    q50 = {r[0]: r[1] for r in t6.rows}["census: original q50"]
    assert q50 == f"{summary['accuracy']['census']['original']['q50']:.3f}"
    captions = {path: entry["caption"] for path, entry in results.items()}
    assert all(captions.values()), [p for p, c in captions.items() if not c]
    assert len(set(captions.values())) == len(captions), "results sharing a caption"
    assert LANDING_HEADING in page


def chromium_dom(url: str) -> str:
    res = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                          "--dump-dom", url], capture_output=True, text=True,
                         timeout=CHROMIUM_TIMEOUT_S)
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium not installed "
                    "(Debian: apt-get install chromium)")
def test_chromium_renders_the_landing_page_and_every_tables_cells(tiny_report, tiny_run):
    """The report in a browser: the landing page's description and each table's section
    in the rendered DOM (scripts removed), and each table's page, loaded from the data URI
    the report's viewer puts in its frame, with every cell in its DOM."""
    from tests.conftest import HtmlCells

    dom = chromium_dom(tiny_report.resolve().as_uri())
    rendered = re.sub(r"<(script|style)\b.*?</\1>", "", dom, flags=re.S)
    assert LANDING_HEADING in rendered
    results = report_var(tiny_report.read_text(), "results")
    _, tables = expected_tables(tiny_run)
    for category in ("3.1 Study areas", "3.2 SAR RPCs", "3.3 Epipolar curves",
                     "3.4 Block adjustment", "3.5 Accuracy"):
        assert f"<span>{category}</span>" in rendered, category
    for table in tables:
        cells = HtmlCells()
        cells.feed(chromium_dom(results[f"results/tables/{table.id}.html"]["data_uri"]))
        assert cells.rows == [table.header, *table.rows], table.id
#: the orthoimages overlay: each one's shift against its twin rendered through the true
#: sensor models, and the SAR-optical difference of those shifts (issue 17 item 1) [m]
ORTHO_OFFSET_TOL_M = 0.2
#: CloudCompare's C2C median on the PLY against accuracy.json's (float32 after one explicit
#: shift, 6 exported decimals; measured 0.25 mm on tiny) [m]
C2C_MEDIAN_TOL_M = 1e-3


def test_tiny_images_carry_their_rpcs(tiny_run):
    """Issue 17 item 1: the delivered images carry the RPC to use, the superseded one says
    what it is, every RPC JSON has its .RPB; GDAL's RPC transformer on the optical VRT
    reproduces the adjusted model."""
    import shutil

    import numpy as np

    from saropt.io.raster import read_raster
    from saropt.io.rpc_readers import read_rpc

    res = tiny_run / "results" / "tiny"
    _, pre = read_raster(res / "preprocess" / "optical.tif", window=(0, 1, 0, 1))
    assert pre["tags"]["RPC_ROLE"] == "vendor" and "adjustment/optical.vrt" in pre["tags"]["RPC_NOTE"]
    for vrt, rpc_json, role in (("adjustment/optical.vrt", "adjustment/optical_adjusted.rpc.json", "adjusted"),
                                ("sar_rpc/sar.vrt", "sar_rpc/sar.rpc.json", "fitted")):
        img, meta = read_raster(res / vrt)
        model = read_rpc(res / rpc_json)
        assert meta["tags"]["RPC_ROLE"] == role and img.shape == model.shape
        lon, lat, h = model.lon_off, model.lat_off, model.height_off + 10
        np.testing.assert_allclose(meta["rpc"].project(lon, lat, h), model.project(lon, lat, h), atol=1e-9)
        assert (res / rpc_json.replace(".rpc.json", ".RPB")).is_file()
    gdaltransform = shutil.which("gdaltransform")
    if gdaltransform:
        model = read_rpc(res / "adjustment" / "optical_adjusted.rpc.json")
        lon, lat, h = model.lon_off + 0.0004, model.lat_off - 0.0003, model.height_off
        out = subprocess.run([gdaltransform, "-rpc", "-i", str(res / "adjustment" / "optical.vrt")],
                             input=f"{lon:.9f} {lat:.9f} {h}", capture_output=True, text=True, check=True)
        col, row = (float(v) for v in out.stdout.split()[:2])
        r, c = model.project(lon, lat, h)
        assert abs(col - (c + 0.5)) < 0.01 and abs(row - (r + 0.5)) < 0.01  # sub-pixel: 1e-5 px


def test_tiny_orthoimages_overlay(tiny_run):
    offsets = json.loads((tiny_run / "results" / "tiny" / "ortho" / "offsets.json").read_text())
    same = offsets["truth"]["same_surface"]
    print("ortho offsets [m]:", json.dumps(offsets["truth"]), json.dumps(offsets["sar_vs_optical"]))
    assert same["sar"]["offset_m"] < ORTHO_OFFSET_TOL_M and same["optical"]["offset_m"] < ORTHO_OFFSET_TOL_M
    assert same["sar_minus_optical_m"] < ORTHO_OFFSET_TOL_M
    # the optical orthoimage hardly moves with the DSM's errors (5 deg off nadir): over the
    # truth DSM too
    assert offsets["truth"]["truth_surface"]["optical"]["offset_m"] < ORTHO_OFFSET_TOL_M


def test_tiny_gdalwarp_on_the_optical_vrt_gives_the_orthoimage(tiny_run, tmp_path):
    """gdalwarp -rpc -to RPC_DEM=dsm_filled.tif on adjustment/optical.vrt, onto the ortho
    grid, is ortho/optical.tif (measured: shift 0.00 m, median |diff| 0.5 DN of a 210 DN
    spread: nearest DEM cells taken at cell edges differently)."""
    import shutil

    import numpy as np

    from saropt.io.raster import read_raster
    from saropt.reconstruction.ortho_files import measured_shift

    gdalwarp = shutil.which("gdalwarp")
    if gdalwarp is None:
        pytest.skip("gdalwarp not installed (Debian package gdal-bin)")
    res = tiny_run / "results" / "tiny"
    offsets = json.loads((res / "ortho" / "offsets.json").read_text())
    x0, dx, _, y0, _, dy = offsets["grid"]["transform"]
    rows, cols = offsets["grid"]["shape"]
    cost = next(iter(json.loads((res / "summary.json").read_text())["accuracy"]))
    subprocess.run([gdalwarp, "-q", "-et", "0", "-rpc", "-to", f"RPC_DEM={res / 'reconstruction' / cost / 'dsm_filled.tif'}",
                    "-to", "RPC_DEMINTERPOLATION=near", "-t_srs", f"EPSG:{offsets['grid']['epsg']}",
                    "-te", str(x0), str(y0 + rows * dy), str(x0 + cols * dx), str(y0), "-tr", str(dx), str(-dy),
                    "-r", "bilinear", "-ot", "Float32", "-dstnodata", "-9999",
                    str(res / "adjustment" / "optical.vrt"), str(tmp_path / "gdal.tif")],
                   check=True, capture_output=True, timeout=120)
    gdal, _ = read_raster(tmp_path / "gdal.tif")
    ours, _ = read_raster(res / "ortho" / "optical.tif")
    gdal = np.where(gdal == -9999, np.nan, gdal.astype(np.float64))
    ours = np.where(ours == -9999, np.nan, ours.astype(np.float64))
    shift = measured_shift(gdal, ours, dx)
    print("gdalwarp vs ortho/optical.tif:", shift, np.nanmedian(np.abs(gdal - ours)))
    assert shift["offset_m"] < 0.05 * dx  # sub-pixel: a twentieth of a pixel
    assert np.nanmedian(np.abs(gdal - ours)) < 0.01 * np.nanstd(ours)


def test_tiny_filled_dsm_and_cloud_are_gis_ready(tiny_run):
    """Issue 17 items 2-3: the filled DSM has a height wherever SRTM has one, says where
    each came from; the cloud is LAS 1.4 (single returns, SAR amplitude as intensity)."""
    import laspy
    import numpy as np

    from saropt.io.raster import read_raster

    rec = tiny_run / "results" / "tiny" / "reconstruction"
    for cost_dir in rec.iterdir():
        bands, meta = read_raster(cost_dir / "dsm_filled.tif", band=None)
        measured, _ = read_raster(cost_dir / "dsm.tif")
        assert np.all(bands[0] != meta["nodata"])
        np.testing.assert_array_equal(bands[2] == 1, measured != -9999.0)  # source: measured
        # counts come from the LAZ's 1 mm coordinates: a point within 0.5 mm of a cell edge
        # may count in the neighbour of the cell it made (23 of 78 003 cells measured)
        assert np.mean((bands[1] > 0) != (measured != -9999.0)) < 1e-3
        np.testing.assert_array_equal(bands[0][measured != -9999.0], measured[measured != -9999.0])
        assert "ellipsoidal height" in (cost_dir / "dsm.tif.aux.xml").read_text()
        las = laspy.read(cost_dir / "points.laz")
        assert np.all(las.return_number == 1) and np.all(las.number_of_returns == 1)
        assert np.median(las.intensity) > 0


def test_tiny_ply_opens_in_cloudcompare_with_accuracy_jsons_median(tiny_run, tmp_path):
    """Issue 17 item 3: the rule point_cloud_ply (reconstruction.ply: true) reruns nothing
    upstream; CloudCompare (skipped when absent) opens the PLY, and with the README's recipe
    (one explicit -GLOBAL_SHIFT for both clouds) its C2C median is accuracy.json's."""
    import os
    import shutil

    import numpy as np

    from saropt.io.ply import las_to_ply, read_ply_header

    res = tiny_run / "results" / "tiny"
    cost = next(iter(json.loads((res / "summary.json").read_text())["accuracy"]))
    ply = f"results/tiny/reconstruction/{cost}/points.ply"
    args = ("--config", "areas=[tiny]", f"area_dir={REPO_ROOT / 'config' / 'areas'}", "reconstruction={ply: true}")
    dry = snakemake(tiny_run, "-n", ply, *args)
    assert set(jobs_of(dry.stdout)) == {"point_cloud_ply"}, dry.stdout
    run = snakemake(tiny_run, "--cores", "1", ply, *args)
    assert run.returncode == 0, run.stdout + run.stderr
    head = read_ply_header(tiny_run / ply)
    shift = [float(v) for v in next(x for x in head if x.startswith("comment global_shift")).split()[2:5]]
    cc = shutil.which("CloudCompare")
    if cc is None:
        pytest.skip("CloudCompare not installed (Debian package cloudcompare)")
    shutil.copy(tiny_run / ply, tmp_path / "points.ply")
    las_to_ply(res / "scene" / "lidar.laz", tmp_path / "lidar.ply", shift=tuple(shift))
    gs = [f"{v:.3f}" for v in shift]
    cmd = [cc, "-SILENT", "-NO_TIMESTAMP", "-AUTO_SAVE", "OFF", "-C_EXPORT_FMT", "ASC", "-PREC", "6",
           "-O", "-GLOBAL_SHIFT", *gs, "points.ply", "-O", "-GLOBAL_SHIFT", *gs, "lidar.ply",
           "-C2C_DIST", "-MODEL", "LS", "KNN", "6", "-SAVE_CLOUDS"]
    subprocess.run(cmd, cwd=tmp_path, env=dict(os.environ, QT_QPA_PLATFORM="offscreen"), check=True,
                   capture_output=True, timeout=300)
    median = float(np.median(np.loadtxt(tmp_path / "points_C2C_DIST.asc")[:, -1]))
    acc = json.loads((res / "evaluation" / cost / "accuracy.json").read_text())
    print(f"{cost}: CloudCompare C2C median {median:.5f} m, accuracy.json {acc['original_cloudcompare']['q50']:.5f} m")
    assert median == pytest.approx(acc["original_cloudcompare"]["q50"], abs=C2C_MEDIAN_TOL_M)


#: the adjusted bias may move at most this under a 1 cm LAS quantisation of the LiDAR [px]
#: (issue 30; measured: Munich, Berlin 0.001 px, param2 0.006 px)
LAS_SCALE_STABILITY_PX = 0.02


def test_adjustment_is_stable_under_a_1cm_las_quantisation(tiny_run, tmp_path):
    import laspy

    from saropt.adjustment.pair import adjust_pair
    from tests.conftest import config_section

    res = tiny_run / "results" / "tiny"
    las = laspy.read(res / "scene" / "lidar.laz")
    biases = []
    for scale in (0.001, 0.01):
        header = laspy.LasHeader(point_format=las.header.point_format, version=las.header.version)
        header.scales, header.offsets = [scale] * 3, las.header.offsets
        header.add_crs(las.header.parse_crs())
        out = laspy.LasData(header)
        out.x, out.y, out.z = las.x, las.y, las.z
        lidar = tmp_path / f"lidar_{scale}.laz"
        out.write(lidar)
        inputs = {"sar_rpc": res / "sar_rpc" / "sar.rpc.json", "sar": res / "preprocess" / "sar.tif",
                  "optical": res / "preprocess" / "optical.tif",
                  "tie_points": res / "preprocess" / "tie_points.csv",
                  "check_points": res / "preprocess" / "check_points.csv", "lidar": lidar,
                  "srtm": res / "scene" / "srtm.tif"}
        outputs = {k: tmp_path / f"{k}_{scale}" for k in ("rpc_json", "rpb", "table3", "table4",
                                                           "summary")}
        outputs["figure"] = tmp_path / f"figure_{scale}.png"
        s = adjust_pair({k: str(v) for k, v in inputs.items()},
                        {k: str(v) for k, v in outputs.items()},
                        config_section("adjustment", auto_tie_points=False),
                        {"mean_height_m": 570.0, "name": "tiny"})
        biases.append((s["bias_row_px"], s["bias_col_px"]))
    (r1, c1), (r2, c2) = biases
    assert abs(r2 - r1) <= LAS_SCALE_STABILITY_PX and abs(c2 - c1) <= LAS_SCALE_STABILITY_PX
