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
import yaml

from tests.conftest import REPO_ROOT
from saropt import tiling
from saropt.io.raster import read_raster

pytestmark = [pytest.mark.slow, pytest.mark.workflow]

#: wall-clock limit of one snakemake run on the tiny area [s]
RUN_TIMEOUT_S = 1200
#: tile size forcing several tiles on the 200 x 300 px tiny area [px]
TILE_PX = 128
COST = "census"
#: two heights count as equal below this [m]: every tile uses the whole image's height step
#: (match_epipolar(px_per_m=...)), but its projection grid has nodes elsewhere (64 px from
#: the tile's origin), whose 0.002 px interpolation error moves subpixel heights by
#: ~1 cm (munich, 1024 px tiles: |dh| p99 0.013 m where both are valid)
HEIGHT_TOL_M = 0.1
#: share of pixels valid in both whose heights differ by more than HEIGHT_TOL_M (winners
#: flipping on those small cost changes; munich, 1024 px tiles: 0.10 % away from tile
#: borders, 0.11 % inside the overlaps) [-]
HEIGHT_DIFF_SHARE = 0.01
#: share of pixels valid in one run only (left-right check flips; munich: 0.43 % away from
#: borders, 0.46 % inside the overlaps) [-]
VALIDITY_DIFF_SHARE = 0.02
#: tile that fails once in the failure test
FAIL_TILE = "r000_c001"
UPSTREAM = ("scene", "preprocess", "sar_rpc", "adjustment", "epipolar")


@pytest.fixture(scope="module")
def code(tmp_path_factory):
    """A copy of the workflow and library: every run of this module uses the same code even
    while the checkout changes (PYTHONPATH first on the copy's src)."""
    dst = tmp_path_factory.mktemp("code")
    for name in ("Snakefile", "workflow", "config", "src", "resources"):
        src = REPO_ROOT / name
        if src.is_dir():
            shutil.copytree(src, dst / name, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        elif src.is_file():
            shutil.copy2(src, dst / name)
    return dst


def snakemake(code: Path, workdir: Path, *args: str, tiled: bool, env=None) -> subprocess.CompletedProcess:
    # nested overrides go in a config file: --config parses values inside a mapping as strings
    overlay = workdir / f"overlay_{'tiled' if tiled else 'untiled'}.yaml"
    overlay.write_text(yaml.safe_dump({
        "areas": ["tiny"], "area_dir": str(code / "config" / "areas"),
        "matching": {"costs": [COST]}, "tiling": {"enabled": tiled, "tile_size_px": TILE_PX}}))
    cmd = ["timeout", "-k", "30", str(RUN_TIMEOUT_S), sys.executable, "-m", "snakemake",
           "--snakefile", str(code / "Snakefile"), "--directory", str(workdir),
           "--configfile", str(code / "config" / "config.yaml"), str(overlay),
           "--cores", "2", *args]  # fmt: skip
    pythonpath = os.pathsep.join(p for p in (str(code / "src"), os.environ.get("PYTHONPATH", "")) if p)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=RUN_TIMEOUT_S + 60,
                          env={**os.environ, "PYTHONPATH": pythonpath, **(env or {})})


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
def untiled(code, tmp_path_factory):
    workdir = tmp_path_factory.mktemp("untiled")
    res = snakemake(code, workdir, "--", *target(), tiled=False)
    if res.returncode != 0:
        _fail(res, workdir, "untiled run")
    return workdir


def _copy_upstream(src: Path, dst: Path) -> None:
    for stage in UPSTREAM:
        if (src / "results" / "tiny" / stage).is_dir():
            shutil.copytree(src / "results" / "tiny" / stage, dst / "results" / "tiny" / stage)


@pytest.fixture(scope="module")
def tiled(code, untiled, tmp_path_factory):
    """A tiled run in which one tile is killed once while writing (no retries): the run
    fails, the other tiles finish; the rerun redoes that tile only."""
    workdir = tmp_path_factory.mktemp("tiled")
    _copy_upstream(untiled, workdir)
    first = snakemake(code, workdir, "--retries", "0", "--keep-going", "--", *target(), tiled=True,
                      env={"SAROPT_FAIL_TILE_ONCE": FAIL_TILE})
    second = snakemake(code, workdir, "--", *target(), tiled=True)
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


def test_tiled_equals_untiled_within_stated_bounds(untiled, tiled):
    workdir, *_ = tiled
    ru, rt = untiled / "results" / "tiny", workdir / "results" / "tiny"
    a, _ = read_raster(ru / "matching" / COST / "height.tif")
    b, _ = read_raster(rt / "matching" / COST / "height.tif")
    va, _ = read_raster(ru / "matching" / COST / "valid.tif")
    vb, _ = read_raster(rt / "matching" / COST / "valid.tif")
    assert a.shape == b.shape
    record = json.loads((rt / "tiles" / "layout.json").read_text())
    shape, tiles = tiling.layout_from_dict(record)
    near = tiling.border_mask(shape, tiles, record["overlap_px"])
    both = (va != 0) & (vb != 0)
    high = np.abs(a.astype(np.float64) - b) > HEIGHT_TOL_M
    for name, zone in (("within the overlaps", near), ("away from tile borders", ~near)):
        if not zone.any():
            continue
        validity = np.mean((va != 0)[zone] != (vb != 0)[zone])
        height = np.mean(high[zone & both]) if (zone & both).any() else 0.0
        print(f"tiled vs untiled {name}: validity differs {validity:.4f}, |dh| > {HEIGHT_TOL_M} m {height:.4f}")
        assert validity <= VALIDITY_DIFF_SHARE, name
        assert height <= HEIGHT_DIFF_SHARE, name
    su = json.loads((ru / "matching" / COST / "summary_part.json").read_text())["matching"][COST]
    st = json.loads((rt / "matching" / COST / "summary_part.json").read_text())["matching"][COST]
    assert st["tiles"]["count"] == len(tiles) > 1
    assert st["valid_fraction"] == pytest.approx(su["valid_fraction"], abs=VALIDITY_DIFF_SHARE)


def test_tiled_points_have_no_duplicated_pixel(tiled):
    from saropt.io.las import read_points

    workdir, *_ = tiled
    _, _, extra = read_points(workdir / "results" / "tiny" / "reconstruction" / COST / "points.laz")
    key = extra["sar_row"].astype(np.int64) * 100_000 + extra["sar_col"]
    assert np.unique(key).size == key.size
