"""Issue 18 items 3-5: a real area with only some of the optional products (LiDAR, tie
points, check points) and the DEM under either key and datum. One dry run plans every
combination at once; each area's jobs are read from the plan. Start-up errors (a DEM in
EGM2008 without PROJ's grid, no tie points of any kind) stop the run naming the key."""

from __future__ import annotations

import itertools
import re
from collections import Counter
from pathlib import Path

import pytest
import yaml

from tests.conftest import REPO_ROOT
from tests.real_area_files import real_area, write_products
from tests.workflow.conftest import snakemake

pytestmark = pytest.mark.workflow

#: (lidar, tie_points, check_points) of every combination, and the area named after it
COMBINATIONS = list(itertools.product((False, True), repeat=3))
#: the DEM variants: (area name, products.srtm or .dem, products.dem_vertical_datum, what
#: the file declares)
DEM_VARIANTS = [("dem_alias", "dem", None, "egm96"), ("dem_ellipsoid", "dem", "ellipsoid", None),
                ("dem_undeclared", "srtm", None, None)]
#: the rules of the evaluation stage (LiDAR only)
EVALUATION_RULES = {"bin_lidar", "filter_srtm", "evaluate", "plot_evaluation"}


def combination_name(lidar: bool, tie: bool, check: bool) -> str:
    """real_minimal (SAR + optical + DEM), real_l, real_tc, ... (l LiDAR, t tie, c check)."""
    letters = "".join(name for name, on in (("l", lidar), ("t", tie), ("c", check)) if on)
    return f"real_{letters or 'minimal'}"


def jobs_by_area(dry_run_output: str) -> dict[str, Counter]:
    """{area: Counter(rule: jobs)} from a dry run's job listing (the wildcards line)."""
    out: dict[str, Counter] = {}
    rule = None
    for line in dry_run_output.splitlines():
        m = re.match(r"^(?:local)?(?:rule|checkpoint) (\w+):", line)
        if m:
            rule = m.group(1)
            continue
        m = re.match(r"^\s+wildcards: .*?\barea=(\w+)", line)
        if m and rule:
            out.setdefault(m.group(1), Counter())[rule] += 1
    return out


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """One dry run of every combination and DEM variant: (areas, {area: jobs}, output)."""
    root = tmp_path_factory.mktemp("optional_inputs")
    areas_dir = root / "areas"
    areas_dir.mkdir()
    areas = {}
    for lidar, tie, check in COMBINATIONS:
        name = combination_name(lidar, tie, check)
        products = write_products(root / "products" / name, lidar=lidar, tie_points=tie,
                                  check_points=check)
        areas[name] = (lidar, tie, check)
        (areas_dir / f"{name}.yaml").write_text(yaml.safe_dump(real_area(products)))
    for name, key, datum, declares in DEM_VARIANTS:
        products = write_products(root / "products" / name, lidar=False, tie_points=False,
                                  check_points=False, dem_key=key, vertical_datum=datum,
                                  dem_declares=declares)
        areas[name] = (False, False, False)
        (areas_dir / f"{name}.yaml").write_text(yaml.safe_dump(real_area(products)))
    work = root / "work"
    work.mkdir()
    res = snakemake(work, "-n", "--config", f"areas=[{','.join(areas)}]",
                    f"area_dir={areas_dir}")
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-4000:]
    return areas, jobs_by_area(res.stdout), res.stdout


def test_every_combination_plans_to_a_dsm_and_a_summary(planned):
    areas, jobs, _ = planned
    assert set(jobs) == set(areas)
    for name in areas:
        got = jobs[name]
        for rule in ("prepare_dem", "preprocess", "fit_sar_rpc", "adjust_optical_rpc",
                     "analyse_epipolar", "summarize_area", "orthorectify"):
            assert got[rule] == 1, (name, got)
        assert got["match"] == got["reconstruct"] == got["fill_dsm"] == 3, (name, got)


def test_no_lidar_no_evaluation(planned):
    areas, jobs, _ = planned
    for name, (lidar, _tie, _check) in areas.items():
        evaluation = {r: n for r, n in jobs[name].items() if r in EVALUATION_RULES}
        if lidar:
            assert evaluation == {"bin_lidar": 1, "filter_srtm": 3, "evaluate": 3,
                                  "plot_evaluation": 1}, name
        else:
            assert evaluation == {}, (name, evaluation)


def _stop(tmp_path: Path, products: dict, *extra: str) -> str:
    areas_dir = tmp_path / "areas"
    areas_dir.mkdir(exist_ok=True)
    (areas_dir / "bad.yaml").write_text(yaml.safe_dump(real_area(products)))
    res = snakemake(tmp_path, "-n", "--config", "areas=[bad]", f"area_dir={areas_dir}", *extra)
    assert res.returncode != 0
    return res.stdout + res.stderr


def test_egm2008_without_the_grid_stops_at_start_up(tmp_path):
    from saropt.geoid_proj import find_proj_grid

    if find_proj_grid("egm2008") is not None:
        pytest.skip("PROJ's EGM2008 grid is installed here: egm2008 is converted, not refused")
    products = write_products(tmp_path / "p", lidar=False, tie_points=False, check_points=False,
                              vertical_datum="egm2008")
    out = _stop(tmp_path, products)
    assert "products.dem_vertical_datum" in out and "us_nga_egm08_25.tif" in out, out[-3000:]
    assert "Traceback" not in out


def test_no_tie_points_of_any_kind_stops_at_start_up(tmp_path):
    override = tmp_path / "no_auto.yaml"
    override.write_text("adjustment:\n  auto_tie_points: false\n")
    products = write_products(tmp_path / "p", tie_points=False)
    out = _stop(tmp_path, products, "--configfile", str(REPO_ROOT / "config" / "config.yaml"),
                str(override))
    assert "products.tie_points" in out and "auto_tie_points" in out, out[-3000:]
