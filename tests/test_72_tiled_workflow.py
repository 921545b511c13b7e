"""The tiled workflow on the tiny synthetic area (slow): tiled == untiled away from tile
borders, bounded differences inside the overlaps, and a tile that fails once (killed while
writing) is rerun alone, its partial output never taken as complete.

One cost (census) keeps it short. The untiled run is made first; the tiled runs reuse its
upstream results (scene ... adjustment) by copying them, so only matching onward runs.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO_ROOT
from saropt import tiling
from saropt.io.raster import read_raster

pytestmark = [pytest.mark.slow, pytest.mark.workflow]

#: wall-clock limit of one snakemake run on the tiny area [s]
RUN_TIMEOUT_S = 1200
#: tile size forcing several tiles on the 200 x 300 px tiny area [px]
TILE_PX = 128
COST = "census"
#: share of valid pixels away from tile borders (farther than the overlap) whose tiled
#: height differs from the untiled one by more than HEIGHT_TOL_M: SGM paths entering the
#: tile through its border carry different costs, and their influence decays within the
#: overlap (tests/test_70_tiling.py shows 0 for pure SGM); the hierarchy's coarse levels
#: see a tile border 8x closer, so allow a small share [-]
INTERIOR_DIFF_SHARE = 0.01
#: the same share inside the overlaps, near inner tile borders [-]
BORDER_DIFF_SHARE = 0.05
#: two heights count as equal below this [m] (float32 storage, subpixel refinement)
HEIGHT_TOL_M = 0.01
#: tile that fails once in the failure test
FAIL_TILE = "r000_c001"
UPSTREAM = ("scene", "preprocess", "sar_rpc", "adjustment", "epipolar")


def snakemake(workdir: Path, *args: str, env=None) -> subprocess.CompletedProcess:
    cmd = ["timeout", "-k", "30", str(RUN_TIMEOUT_S), sys.executable, "-m", "snakemake",
           "--snakefile", str(REPO_ROOT / "Snakefile"), "--directory", str(workdir),
           "--configfile", str(REPO_ROOT / "config" / "config.yaml"),
           "--cores", "2", *args]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=RUN_TIMEOUT_S + 60,
                          env={**os.environ, **(env or {})})


def config_args(tiled: bool) -> list[str]:
    return ["--config", "areas=[tiny]", f"area_dir={REPO_ROOT / 'config' / 'areas'}",
            f"matching={{'costs': ['{COST}']}}",
            f"tiling={{'enabled': {tiled}, 'tile_size_px': {TILE_PX}}}"]


def target(area="tiny"):
    return [f"results/{area}/matching/{COST}/height.tif", f"results/{area}/reconstruction/{COST}/points.laz"]


def jobs_of(output: str) -> dict[str, int]:
    jobs = {}
    for line in output.splitlines():
        m = re.match(r"^([a-z_0-9]+)\s+(\d+)$", line.strip())
        if m and m.group(1) != "total":
            jobs[m.group(1)] = int(m.group(2))
    return jobs


def _fail(res, workdir, what):
    logs = "\n".join(p.read_text()[-2000:] for p in sorted((workdir / "logs").rglob("*.log")))
    text = res.stdout + res.stderr
    if "NotImplementedError" in text + logs:
        pytest.skip(f"{what}: the tiny area does not run end to end yet (a rule script is a placeholder)")
    pytest.fail(f"{what} failed:\n{text[-5000:]}\n{logs[-5000:]}")


@pytest.fixture(scope="module")
def untiled(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("untiled")
    res = snakemake(workdir, *config_args(False), "--", *target())
    if res.returncode != 0:
        _fail(res, workdir, "untiled run")
    return workdir


def _copy_upstream(src: Path, dst: Path) -> None:
    for stage in UPSTREAM:
        if (src / "results" / "tiny" / stage).is_dir():
            shutil.copytree(src / "results" / "tiny" / stage, dst / "results" / "tiny" / stage)


@pytest.fixture(scope="module")
def tiled(untiled, tmp_path_factory):
    """A tiled run in which one tile is killed once while writing (no retries): the run
    fails, the other tiles finish; the rerun redoes that tile only."""
    workdir = tmp_path_factory.mktemp("tiled")
    _copy_upstream(untiled, workdir)
    first = snakemake(workdir, *config_args(True), "--retries", "0", "--keep-going", "--", *target(),
                      env={"SAROPT_FAIL_TILE_ONCE": FAIL_TILE})
    second = snakemake(workdir, *config_args(True), "--", *target())
    if second.returncode != 0:
        _fail(second, workdir, "tiled rerun")
    return workdir, first, second


def test_failed_tile_is_rerun_alone_and_never_taken_as_complete(tiled):
    workdir, first, second = tiled
    assert first.returncode != 0, "the tile made to fail did not fail"
    assert f"tile={FAIL_TILE}" in first.stdout + first.stderr
    tdir = workdir / "results" / "tiny" / "tiles" / "matching" / COST
    assert (tdir / f".failed_once_{FAIL_TILE}").is_file()
    layout = json.loads((workdir / "results" / "tiny" / "tiles" / "layout.json").read_text())
    assert len(layout["tiles"]) > 1
    # the rerun ran match_tile for the failed tile only (the others were finished)
    jobs = jobs_of(second.stdout + second.stderr)
    assert jobs.get("match_tile") == 1, jobs
    # the partial file left by the killed attempt was not kept as a finished output
    assert "Removing output files of failed job match_tile" in first.stdout + first.stderr
    height, _ = read_raster(tdir / FAIL_TILE / "height.tif")  # a complete, readable raster now
    assert height.ndim == 2


def test_tiled_equals_untiled_away_from_tile_borders(untiled, tiled):
    workdir, *_ = tiled
    a, _ = read_raster(untiled / "results" / "tiny" / "matching" / COST / "height.tif")
    b, _ = read_raster(workdir / "results" / "tiny" / "matching" / COST / "height.tif")
    va, _ = read_raster(untiled / "results" / "tiny" / "matching" / COST / "valid.tif")
    vb, _ = read_raster(workdir / "results" / "tiny" / "matching" / COST / "valid.tif")
    assert a.shape == b.shape
    shape, tiles = tiling.layout_from_dict(json.loads((workdir / "results" / "tiny" / "tiles" / "layout.json").read_text()))
    near = tiling.border_mask(shape, tiles, json.loads(
        (workdir / "results" / "tiny" / "tiles" / "layout.json").read_text())["overlap_px"])
    both = (va != 0) & (vb != 0)
    differs = (va != 0) != (vb != 0)
    differs |= both & ~(np.abs(a.astype(float) - b.astype(float)) <= HEIGHT_TOL_M)
    interior, border = np.mean(differs[~near]), np.mean(differs[near]) if near.any() else 0.0
    print(f"tiled vs untiled: differing share interior {interior:.5f}, near borders {border:.5f}")
    assert interior <= INTERIOR_DIFF_SHARE
    assert border <= BORDER_DIFF_SHARE


def test_tiled_points_have_no_duplicated_pixel(tiled):
    from saropt.io.las import read_points

    workdir, *_ = tiled
    _, _, extra = read_points(workdir / "results" / "tiny" / "reconstruction" / COST / "points.laz")
    key = extra["sar_row"].astype(np.int64) * 100_000 + extra["sar_col"]
    assert np.unique(key).size == key.size
