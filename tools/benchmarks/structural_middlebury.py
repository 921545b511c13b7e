"""Middlebury 2003 Cones bad-pixel rates of the structural costs (issue 15).

    python tools/benchmarks/structural_middlebury.py [--data ../shared/data]
        [--sigma 2] [--alpha 2] [--dog 1] [--costs census structural structural_census]

The settings of tests/test_40_middlebury.py (8 paths, one level, census 5 x 5, p1 0.35,
p2 1.4, 64 disparities; non-occluded pixels with known truth, invalid counted as bad) with
the structural descriptor's scales given (defaults: the library's StructuralParams()).
Prints > 1 px, > 2 px and the density per cost. Exits 0 with a message when the data
folder is absent.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import cv2
import numpy as np

from saropt.matching import match_rectified
from saropt.matching.structural import StructuralParams

DEFAULT_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
#: tests/conftest.py SMALL_SGM (the Middlebury test's settings)
SMALL_SGM = dict(paths=8, levels=1, census_window=(5, 5), p1=0.35, p2=1.4, seed=0)
DMIN, NDISP = 0, 64


def load(folder: Path):
    import rasterio

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        left = rasterio.open(folder / "Cones_LEFT.tif").read(1)
        right = rasterio.open(folder / "Cones_RIGHT.tif").read(1)
        gt = rasterio.open(folder / "Cones_LEFT_GT.tif").read(1)
    occ = cv2.imread(str(folder / "Occlusion_LEFT.png"), cv2.IMREAD_GRAYSCALE)
    return left, right, gt, (gt > 0) & (occ > 0)


def rates(disp, gt, sel) -> dict:
    err = np.where(np.isfinite(disp), np.abs(disp - gt), np.inf)[sel]
    return {"bad1": float((err > 1).mean()), "bad2": float((err > 2).mean()),
            "density": float(np.isfinite(err).mean())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    d = StructuralParams()
    ap.add_argument("--sigma", type=float, default=d.spatial_sigma_px)
    ap.add_argument("--alpha", type=float, default=d.roewa_alpha_px)
    ap.add_argument("--dog", type=float, default=d.dog_sigma_px)
    ap.add_argument("--costs", nargs="+", default=["census", "structural", "structural_census"])
    a = ap.parse_args(argv)
    folder = a.data / "middlebury" / "cones"
    if not folder.is_dir():
        print(f"skipped: {folder} not found")
        return 0
    left, right, gt, sel = load(folder)
    sp = StructuralParams(spatial_sigma_px=a.sigma, roewa_alpha_px=a.alpha, dog_sigma_px=a.dog)
    print(f"structural: sigma {a.sigma} px, ROEWA alpha {a.alpha} px, DoG sigma {a.dog} px")
    print(f"{'cost':<20}{'> 1 px':>8}{'> 2 px':>8}{'density':>9}")
    for cost in a.costs:
        disp = match_rectified(left, right, DMIN, DMIN + NDISP - 1,
                               **{**SMALL_SGM, "cost": cost, "structural": sp})
        r = rates(disp, gt, sel)
        print(f"{cost:<20}{100 * r['bad1']:7.2f}%{100 * r['bad2']:7.2f}%{100 * r['density']:8.1f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
