"""Workflow layer: the job graph, config errors at start-up, and a real end-to-end run on
the tiny synthetic area (CI executes it), plus incremental reruns."""

from __future__ import annotations

import json
import re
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
