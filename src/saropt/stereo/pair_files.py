"""RPC stereo on s2p's real Pleiades pair from files (target ``validation``): the entry point
of rule validate_s2p_pair.

Reads, in place (the files are never copied into the project: AGPL repository),
``{data_dir}/input_pair/{img_01.tif, img_02.tif, config.json}`` and
``{data_dir}/expected_output/pair/dsm.tif``; crops s2p's ROI of img_01 (RPC shifted
exactly), matches it against img_02 along epipolar curves, grids the height map onto s2p's
DSM grid (same transform, CRS, shape) and writes the comparison
(:mod:`saropt.stereo.validation`) to ``comparison.json``; beside it, for information, the
same heights through the reconstruction path (points localized at their heights, binned by
cell mean as s2p does) and the two-ray check. When the data folder is absent the JSON says
so (``"status": "data_absent"``) and nothing is compared.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

from saropt.errors import InputError
from saropt.io.atomic import write_json
from saropt.io.raster import read_raster
from saropt.matching.epipolar_volume import params_from_config
from saropt.stereo.validation import (
    compare_with_target,
    dsm_of_pair,
    point_cloud_check,
    roi_window,
)

log = logging.getLogger(__name__)

#: the files of the pair, relative to data_dir
PAIR_FILES = {"reference": "input_pair/img_01.tif", "secondary": "input_pair/img_02.tif",
              "config": "input_pair/config.json", "dsm": "expected_output/pair/dsm.tif"}


def pair_files(data_dir) -> dict:
    """Paths of the pair's files; InputError naming the first one missing.

    Parameters
    ----------
    data_dir : the s2p test-data folder (holding ``input_pair`` and ``expected_output``).

    Returns
    -------
    dict
        ``reference``, ``secondary``, ``config``, ``dsm``: Paths (:data:`PAIR_FILES`).
    """
    paths = {k: Path(data_dir) / v for k, v in PAIR_FILES.items()}
    for p in paths.values():
        if not p.is_file():
            raise InputError("s2p pair file not found", path=p)
    return paths


def matching_params(matching_cfg: dict, pair_cfg: dict):
    """SGM parameters: the workflow's ``matching`` section with the pair's overrides.

    Parameters
    ----------
    matching_cfg : the validated ``matching`` config.
    pair_cfg : the validated ``validation.s2p_pair_matching`` less ``method`` /
        ``correct_pointing``; its keys win (``cost`` is always among them).
    """
    cfg = {**matching_cfg, **pair_cfg}
    return params_from_config(cfg, cfg["cost"])


def compare_s2p_pair(data_dir, matching_cfg: dict, validation_cfg: dict) -> dict:
    """The comparison dict (see module docstring); InputError when a file is missing.

    Parameters
    ----------
    data_dir : the s2p test-data folder (:func:`pair_files`).
    matching_cfg : the validated ``matching`` config.
    validation_cfg : the validated ``validation`` config; its ``s2p_pair_matching``
        overrides the matching (``method``: ``epipolar`` or ``rectified``;
        ``correct_pointing``).

    Returns
    -------
    dict
        ``status`` ``"compared"``, the ROI window, the DSM grid, ``comparison`` (against
        s2p's DSM, with the issue's target), ``point_binning_comparison``,
        ``two_ray_check``, the pipeline report, the overrides and ``runtime_s`` [s].
    """
    t0 = time.perf_counter()
    paths = pair_files(data_dir)
    s2p_cfg = json.loads(paths["config"].read_text())
    _, full = read_raster(paths["reference"])
    # s2p's own config.json, not ours: its roi is optional there
    window = roi_window(s2p_cfg.get("roi", {}), full["shape"])
    ref_img, ref_meta = read_raster(paths["reference"], window=window)
    sec_img, sec_meta = read_raster(paths["secondary"])
    dsm_ref, dsm_meta = read_raster(paths["dsm"])
    epsg = dsm_meta["crs"].to_epsg() if dsm_meta["crs"] is not None else None
    if epsg is None or not (32601 <= epsg <= 32660 or 32701 <= epsg <= 32760):
        raise InputError(f"expected a WGS84 / UTM DSM, got CRS {dsm_meta['crs']}",
                         path=paths["dsm"], field="crs")
    pair_cfg = dict(validation_cfg["s2p_pair_matching"])
    method = pair_cfg.pop("method")
    correct = bool(pair_cfg.pop("correct_pointing"))
    grid = {"transform": dsm_meta["transform"], "shape": dsm_ref.shape, "epsg": epsg}
    pair = dsm_of_pair(ref_img, sec_img, ref_meta["rpc"], sec_meta["rpc"], **grid,
                       params=matching_params(matching_cfg, pair_cfg), method=method,
                       correct_pointing=correct)
    metrics = compare_with_target(pair.dsm, dsm_ref)
    binned, two_ray = point_cloud_check(ref_meta["rpc"], pair.secondary, pair.height, **grid)
    log.info("ours vs s2p: median |dz| %.3f m, NMAD %.3f m, %d cells valid (s2p %d), target %s",
             metrics["median_abs_diff_m"], metrics["nmad_m"], metrics["cells_valid"],
             metrics["cells_valid_reference"], "met" if metrics["target"]["met"] else "NOT met")
    return {
        "status": "compared",
        "data_dir": str(data_dir),
        "roi_window_rows_cols": list(window),
        "grid": {"epsg": epsg, "shape": list(dsm_ref.shape),
                 "transform_gdal": list(dsm_meta["transform"].to_gdal())},
        "comparison": metrics,
        "point_binning_comparison": compare_with_target(binned, dsm_ref),
        "two_ray_check": two_ray,
        "pipeline": pair.report,
        "matching_overrides": pair_cfg,
        "runtime_s": time.perf_counter() - t0,
    }


def validate_s2p_pair_files(data_dir, outputs: dict, *, matching_cfg: dict,
                            validation_cfg: dict) -> dict:
    """Compare with s2p's DSM from files and write ``comparison``; returns what is written.

    Parameters
    ----------
    data_dir : the s2p test-data folder (``validation.s2p_pair_dir``); when it is not a
        folder, ``{"status": "data_absent", "message": ...}`` is written (and a warning
        logged) instead of a comparison.
    outputs : path ``comparison`` (JSON).
    matching_cfg, validation_cfg : the ``matching`` and ``validation`` configs
        (:func:`compare_s2p_pair`).

    Returns
    -------
    dict
        The written JSON: :func:`compare_s2p_pair`'s dict, or the data-absent status.

    Raises
    ------
    InputError
        The folder exists but a pair file is missing, or the DSM is not WGS84 / UTM.
    """
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        message = (f"s2p pair data not found at {data_dir.resolve()} (config "
                   "validation.s2p_pair_dir); nothing was compared")
        log.warning(message)
        out = {"status": "data_absent", "message": message}
    else:
        out = compare_s2p_pair(data_dir, dict(matching_cfg), dict(validation_cfg))
    write_json(outputs["comparison"], out)
    return out
