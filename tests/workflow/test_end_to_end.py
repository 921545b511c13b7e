"""Workflow layer: the job graph, config errors at start-up, and a real end-to-end run on
the tiny synthetic area (CI executes it), plus incremental reruns."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO_ROOT

pytestmark = pytest.mark.workflow

#: wall-clock limit of the tiny end-to-end run [s]; it takes about a minute on 2 cores
E2E_TIMEOUT_S = 900


def snakemake(workdir: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    cmd = [
        sys.executable, "-m", "snakemake",
        "--snakefile", str(REPO_ROOT / "Snakefile"),
        "--directory", str(workdir),
        "--configfile", str(REPO_ROOT / "config" / "config.yaml"),
        *args,
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def jobs_of(dry_run_output: str) -> dict[str, int]:
    """Parse snakemake's 'Job stats' table into {rule: count}."""
    jobs = {}
    for line in dry_run_output.splitlines():
        m = re.match(r"^([a-z_0-9]+)\s+(\d+)$", line.strip())
        if m and m.group(1) not in ("total",):
            jobs[m.group(1)] = int(m.group(2))
    return jobs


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


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("tiny_run")
    res = snakemake(
        workdir, "--cores", "2",
        "--config", "areas=[tiny]", f"area_dir={REPO_ROOT / 'config' / 'areas'}",
        timeout=E2E_TIMEOUT_S,
    )
    if res.returncode != 0:
        logs = "\n".join(p.read_text()[-3000:] for p in (workdir / "logs").rglob("*.log"))
        pytest.fail(f"tiny end-to-end run failed:\n{res.stderr[-6000:]}\n{logs[-6000:]}")
    return workdir


def test_tiny_end_to_end_summary(tiny_run):
    summary = json.loads((tiny_run / "results" / "tiny" / "summary.json").read_text())
    for key in ("sar_rpc", "adjustment", "epipolar", "matching", "accuracy"):
        assert key in summary, f"summary.json lacks {key!r}"
    # the SAR RPC reproduces the rigorous model far below a pixel (Table 2 order of magnitude)
    assert summary["sar_rpc"]["check_max_px"] < 0.01
    for cost, acc in summary["accuracy"].items():
        assert acc["points"] > 0, cost
        assert acc["original"]["q50"] < 10.0, cost  # metres; a sanity bound, the paper's areas are ~2 m
    assert (tiny_run / "results" / "tables.md").is_file()


def test_matching_parameter_reruns_only_matching_and_after(tiny_run, tmp_path):
    override = tmp_path / "override.yaml"
    override.write_text("matching:\n  p2: 0.55\n")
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
