"""Issue 18 item 2: a SICD in a real area, proven by round trip. A synthetic area's SAR is
written as a SICD NITF with sarpy's writer (tools/sicd_writer.py, the scene's rigorous
geometry); a ``kind: real`` area names it and the synthetic scene's optical, SRTM, LiDAR,
tie and check points; its heights equal the synthetic path's (TerraSAR-X annotation) and
its SAR RPC fits as Table 2 asks.

The tiny area's round trip is in the fast suite (CI): it reuses the session's tiny run
(fixture ``tiny_run``, tests/workflow/conftest.py), so it adds only the SICD area's own run.
Munich's (config/areas/munich.yaml, 1000 x 1500 px) is the slow test: the synthetic Munich
run of the compared targets only, then the SICD area made from its scene.

Measured (Dec 20 2026, shared 2-core machine), median |dz| over pixels matched in both runs
(share of those pixels with identical heights), SAR RPC check-point max:

- tiny: MI 0.0031 m (4.5 %), census 0 m (99.4 %), MI + census 0.0042 m (3.9 %); RPC 4.1e-8 px;
  the SICD area's run adds 40 s to the fast suite;
- Munich: MI 0.00073 m (14.8 %), census 0 m (99.5 %), MI + census 0.00037 m (9.3 %); RPC
  4.2e-7 px; 7 min 23 s wall for both runs (4 min 23 s the synthetic one).

The SICD is float complex with the scene's exact times: the read-back model is the scene's
to 6e-7 px (the ARPPoly fit, tools/sicd_writer.py), and the amplitude differs only by the
float32 rounding of |re + i im| (complex64 pixels), which flips a few census bits (0.5-0.6 %
of pixels move) and shifts MI's histograms a little (half the pixels move by less than 3 mm,
1 % by more than 0.11 m tiny / 0.32 m Munich), well inside the issue's 0.01 m median, unlike
the Sentinel-1 int16 samples (tests/workflow/test_product_areas.py)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from saropt.io.sicd import SICD_NITF
from tests.conftest import REPO_ROOT
from tests.workflow.real_area_runs import (
    COSTS,
    HEIGHT_MEDIAN_TOL_M,
    TABLE2_CHECK_MAX_PX,
    new_workdir,
    run_area,
    sicd_area,
)
from tests.workflow.real_area_runs import compare_runs as _compare
from tests.workflow.conftest import E2E_TIMEOUT_S

pytestmark = pytest.mark.workflow

#: sarpy's own SICD projection against saropt's model of the same SICD [px] (preprocess's
#: ``sicd_sarpy_check``: image-to-ground and ground-to-image)
SARPY_CHECK_TOL_PX = 0.01
#: the SICD's model read back by saropt against the scene's [px] (measured 5.7e-7 rows tiny,
#: 1.4e-7 Munich: the degree-5 ARPPoly fit to the orbit; the times are written exactly)
SICD_MODEL_TOL_PX = 1e-5
#: wall-clock limit of each Munich run (the synthetic compared targets, then the SICD area's)
#: on 2 cores [s]; measured 4 min 23 s and 3 min on the shared 2-core machine
MUNICH_RUN_TIMEOUT_S = 3600


def run_sicd_round_trip(synthetic_dir: Path, work: Path, *, source: str, name: str,
                        timeout_s: float = E2E_TIMEOUT_S) -> dict:
    """The SICD area ``name`` made from ``source``'s scene (run in ``synthetic_dir``), run in
    ``work``; returns the figures the tests bound (:func:`check_round_trip`)."""
    area_dir, diff = sicd_area(synthetic_dir, work / "areas", source=source, name=name)
    run_area(work, name, area_dir, timeout_s=timeout_s)
    out = _compare(synthetic_dir, work, name, source=source)
    preprocess = out.pop("preprocess")
    out["sar_format"] = preprocess["sar_format"]
    out["sicd_sarpy_check"] = preprocess.get("sicd_sarpy_check")
    out["model_difference_px"] = diff
    print(json.dumps({name: out}, indent=1))
    return out


def check_round_trip(figures: dict, name: str) -> None:
    """The issue's criterion: every cost's median |dz| over the pixels matched in both runs
    within HEIGHT_MEDIAN_TOL_M, the SAR RPC fit within Table 2, sarpy agreeing with saropt,
    the SICD's model the scene's."""
    assert figures["sar_format"] == SICD_NITF, figures
    assert max(figures["model_difference_px"].values()) < SICD_MODEL_TOL_PX, figures
    for cost in COSTS:
        assert figures[cost]["pixels_both"] > 0, figures
        assert figures[cost]["median_abs_dz_m"] <= HEIGHT_MEDIAN_TOL_M, (cost, figures)
    assert figures[f"sar_rpc_{name}"]["check_max_px"] < TABLE2_CHECK_MAX_PX, figures
    assert max(figures["sicd_sarpy_check"]["image_to_ground_px"],
               figures["sicd_sarpy_check"]["ground_to_image_px"]) < SARPY_CHECK_TOL_PX, figures


def test_sicd_area_heights_equal_the_synthetic_path(tiny_run, tmp_path_factory):
    """The tiny area (CI): the session's tiny run against its SICD area's."""
    work = new_workdir(tmp_path_factory, "tinysicd")
    figures = run_sicd_round_trip(tiny_run, work, source="tiny", name="tinysicd")
    check_round_trip(figures, "tinysicd")
    shutil.rmtree(work, ignore_errors=True)


@pytest.mark.slow
def test_munich_sicd_area_heights_equal_the_synthetic_path(tmp_path_factory):
    """Munich: the synthetic run's compared targets, then the SICD area made from its scene."""
    munich = new_workdir(tmp_path_factory, "munich")
    run_area(munich, "munich", REPO_ROOT / "config" / "areas", timeout_s=MUNICH_RUN_TIMEOUT_S)
    work = new_workdir(tmp_path_factory, "munichsicd")
    figures = run_sicd_round_trip(munich, work, source="munich", name="munichsicd",
                                  timeout_s=MUNICH_RUN_TIMEOUT_S)
    check_round_trip(figures, "munichsicd")
    shutil.rmtree(munich, ignore_errors=True)
    shutil.rmtree(work, ignore_errors=True)
