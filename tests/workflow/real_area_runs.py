"""Shared helpers of the round-trip area tests (issue 18 item 2): a synthetic area's SAR
(the tiny area's; Munich's in the slow SICD test) written as a real product (SICD,
Sentinel-1, ICEYE), a ``kind: real`` area naming it and the synthetic scene's optical,
SRTM, LiDAR, tie and check points, the two runs and the figures that compare them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.conftest import REPO_ROOT
from tests.workflow.conftest import E2E_TIMEOUT_S, snakemake

#: the two runs' median height difference over pixels matched in both [m] (the issue's figure)
HEIGHT_MEDIAN_TOL_M = 0.01
#: Table 2's largest check-point residual of the SAR RPC fit [px] (resources/paper_tables.yaml)
TABLE2_CHECK_MAX_PX = 1.2e-3
#: the targets compared: every cost's height map and the SAR RPC fit
COSTS = ("mi", "census", "mi_census")


def targets(area: str) -> list[str]:
    return ([f"results/{area}/matching/{c}/height.tif" for c in COSTS]
            + [f"results/{area}/sar_rpc/summary_part.json",
               f"results/{area}/preprocess/summary_part.json"])


def run_area(workdir: Path, area: str, area_dir: Path, *, timeout_s: float = E2E_TIMEOUT_S) -> None:
    """Run the compared targets of ``area`` (its file in ``area_dir``) in ``workdir`` on 2
    cores, failing the test after ``timeout_s`` [s]."""
    res = snakemake(workdir, "--cores", "2", *targets(area), "--config", f"areas=[{area}]",
                    f"area_dir={area_dir}", timeout=timeout_s)
    if res.returncode != 0:
        logs = "\n".join(p.read_text()[-3000:] for p in (workdir / "logs").rglob("*.log"))
        pytest.fail(f"{area} run failed:\n{res.stderr[-6000:]}\n{logs[-6000:]}")


def new_workdir(tmp_path_factory, name: str) -> Path:
    """A fresh working directory that sees the repository's resources."""
    d = tmp_path_factory.mktemp(name)
    (d / "resources").symlink_to(REPO_ROOT / "resources")
    return d


def tiny_scene(tiny_dir: Path):
    """(model, meta, amplitude, scene folder) of the tiny run's SAR."""
    return synthetic_scene(tiny_dir, "tiny")


def synthetic_scene(run_dir: Path, area: str):
    """(model, meta, amplitude, scene folder) of the SAR of synthetic ``area`` run in
    ``run_dir`` (its TerraSAR-X-like annotation and amplitude GeoTIFF)."""
    from saropt.io.raster import read_raster
    from saropt.io.terrasarx import read_tsx_annotation

    scene = run_dir / "results" / area / "scene"
    model, meta = read_tsx_annotation(scene / "sar.xml")
    amplitude, _ = read_raster(scene / "sar.tif")
    return model, meta, amplitude, scene


def write_real_area(tiny_dir: Path, out_dir: Path, name: str, sar: dict, description: str, *,
                    source: str = "tiny") -> Path:
    """A ``kind: real`` area file ``out_dir/<name>.yaml`` with the SAR product keys ``sar``
    (sar_annotation, sar_format, maybe sar) and the other products of the synthetic area
    ``source`` (config/areas/<source>.yaml) run in ``tiny_dir``; returns ``out_dir``."""
    scene = tiny_dir / "results" / source / "scene"
    tiny = yaml.safe_load((REPO_ROOT / "config" / "areas" / f"{source}.yaml").read_text())
    area = {"kind": "real", "description": description,
            **{k: tiny[k] for k in ("centre", "mean_height_m", "utm_epsg")},
            "study": {k: tiny["study"][k] for k in ("rows", "cols")},
            "products": {**sar, **{k: str(scene / f) for k, f in (
                ("optical", "optical.tif"), ("lidar", "lidar.laz"), ("srtm", "srtm.tif"),
                ("tie_points", "tie_points.csv"), ("check_points", "check_points.csv"))}}}
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"{name}.yaml").write_text(yaml.safe_dump(area, sort_keys=False))
    return out_dir


def compare_runs(tiny_dir: Path, other_dir: Path, area: str, *, source: str = "tiny") -> dict:
    """Height and SAR RPC figures of the synthetic ``source`` run (in ``tiny_dir``) and
    ``area``'s (in ``other_dir``): the numbers tests bound."""
    from saropt.io.raster import read_raster

    out: dict = {}
    for cost in COSTS:
        a, _ = read_raster(tiny_dir / f"results/{source}/matching/{cost}/height.tif")
        b, _ = read_raster(other_dir / f"results/{area}/matching/{cost}/height.tif")
        both = np.isfinite(a) & np.isfinite(b)
        d = np.abs(a[both] - b[both])
        out[cost] = {"pixels_both": int(both.sum()),
                     "only_one": int((np.isfinite(a) ^ np.isfinite(b)).sum()),
                     "median_abs_dz_m": float(np.median(d)),
                     "p99_abs_dz_m": float(np.percentile(d, 99)),
                     "identical_fraction": float(np.mean(d == 0))}
    for name, root in ((source, tiny_dir), (area, other_dir)):
        rpc = json.loads((root / f"results/{name}/sar_rpc/summary_part.json").read_text())["sar_rpc"]
        out[f"sar_rpc_{name}"] = {k: rpc[k] for k in ("check_max_px", "check_row_std_px",
                                                      "check_col_std_px")}
    out["preprocess"] = json.loads(
        (other_dir / f"results/{area}/preprocess/summary_part.json").read_text())["preprocess"]
    return out


def model_difference_px(model, other, heights_m=(520.0, 570.0, 640.0), n: int = 9) -> dict:
    """Largest |row|, |col| difference [px] of ``other``'s projection of ``model``'s
    localized grid (n x n pixels over the image, at each height)."""
    rr, cc = np.meshgrid(np.linspace(0, model.shape[0] - 1, n),
                         np.linspace(0, model.shape[1] - 1, n), indexing="ij")
    drow = dcol = 0.0
    for h in heights_m:
        hh = np.full(rr.shape, h)
        lon, lat = model.localize(rr, cc, hh)
        row, col = other.project(lon, lat, hh)
        drow = max(drow, float(np.abs(row - rr).max()))
        dcol = max(dcol, float(np.abs(col - cc).max()))
    return {"row_px": drow, "col_px": dcol}


def sicd_area(run_dir: Path, out_dir: Path, *, source: str = "tiny",
              name: str = "tinysicd") -> tuple[Path, dict]:
    """Write the SAR of synthetic area ``source`` (run in ``run_dir``) as a SICD NITF and a
    real area file ``name``.yaml naming it; returns (the area folder, the read-back model's
    largest row / col difference from the scene's [px]: ``model_difference_px``)."""
    from saropt.io.sar_products import read_sar_product
    from tools.sicd_writer import write_sicd

    model, meta, amplitude, _ = synthetic_scene(run_dir, source)
    out_dir.mkdir(parents=True, exist_ok=True)
    nitf = out_dir / f"{source}_sar.nitf"
    write_sicd(nitf, model, amplitude, scp_height_m=float(meta["scene_average_height_m"]), seed=7)
    diff = model_difference_px(model, read_sar_product(nitf)[0])
    area = write_real_area(run_dir, out_dir, name,
                           {"sar_annotation": str(nitf), "sar_format": "sicd"},
                           f"the {source} scene with its SAR as a SICD NITF", source=source)
    return area, diff
