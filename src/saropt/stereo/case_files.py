"""RPC stereo on s2p's real Pleiades cases from files (target ``validation``): the entry
points of rules validate_s2p_case and s2p_case_absent.

A *case* is any scene with a peer's product, laid out as s2p's test data (read in place,
never copied into the project: AGPL repository)::

    {data_dir}/input_{case}/config.json        s2p's config: "images" (the first is the
                                               reference) and "roi" in it
    {data_dir}/input_{case}/<images>           the images, RPCs in their GeoTIFF tags
    {data_dir}/expected_output/{case}/dsm.tif  s2p's DSM (UTM, its grid is ours)

s2p's test data holds ``pair`` (Reunion, 2 images) and ``triplet`` (Marseille, 3).
:func:`compare_case` crops s2p's ROI of the reference (RPC shifted exactly), matches it
against every secondary (:func:`saropt.stereo.validation.dsm_of_pair`), intersects all rays
at once when there are several secondaries (:mod:`saropt.stereo.multiview`), grids every
height map onto s2p's grid and compares; beside it the check that needs no dense matcher
(:mod:`saropt.stereo.tracks`). :func:`validate_s2p_case_files` writes the comparison JSON,
our DSM (GeoTIFF on s2p's grid, ellipsoidal heights declared), each pair's DSM and a
difference figure; :func:`write_case_absent` writes ``"status": "data_absent"``.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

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

#: the case's files, relative to data_dir ({case} its name)
CONFIG = "input_{case}/config.json"
IMAGE_DIR = "input_{case}"
PEER_DSM = "expected_output/{case}/dsm.tif"


def case_present(data_dir, case: str) -> bool:
    """Whether ``data_dir`` holds the case's s2p config and s2p's DSM."""
    d = Path(data_dir)
    return (d / CONFIG.format(case=case)).is_file() and (d / PEER_DSM.format(case=case)).is_file()


def discover_cases(data_dir) -> list[str]:
    """Names of the cases ``data_dir`` holds (an ``input_{case}`` with its DSM), sorted."""
    d = Path(data_dir)
    if not d.is_dir():
        return []
    names = (p.parent.name[len("input_"):] for p in d.glob("input_*/config.json"))
    return sorted(n for n in names if case_present(d, n))


def case_files(data_dir, case: str) -> dict:
    """Paths of a case's files; InputError naming the first one missing or a bad config.

    Returns
    -------
    dict
        ``config``, ``dsm``: Paths; ``images``: list of Paths, the reference first (the
        order of s2p's config); ``names``: their stems.
    """
    d = Path(data_dir)
    cfg_path, dsm_path = d / CONFIG.format(case=case), d / PEER_DSM.format(case=case)
    for p in (cfg_path, dsm_path):
        if not p.is_file():
            raise InputError(f"s2p case {case!r}: file not found", path=p)
    cfg = json.loads(cfg_path.read_text())
    images = cfg.get("images")
    if not isinstance(images, list) or len(images) < 2 or not all(
            isinstance(i, dict) and isinstance(i.get("img"), str) for i in images):
        raise InputError(f"expected 'images': a list of at least 2 {{'img': name}}, got "
                         f"{images!r}", path=cfg_path, field="images")
    paths = [d / IMAGE_DIR.format(case=case) / i["img"] for i in images]
    for p in paths:
        if not p.is_file():
            raise InputError(f"s2p case {case!r}: image not found", path=p)
    return {"config": cfg_path, "dsm": dsm_path, "images": paths,
            "names": [p.stem for p in paths], "s2p_config": cfg}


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


@dataclass
class CaseResult:
    """What :func:`compare_case` returns: ``report`` (the JSON), ``dsm`` (ours: the pair's,
    or the multi-view one), ``pair_dsms`` (secondary name -> DSM), ``grid`` (``transform``,
    ``shape``, ``epsg``) and s2p's ``peer`` DSM; DSMs (rows, cols) float64 [m above the
    ellipsoid], NaN empty."""

    report: dict
    dsm: np.ndarray
    pair_dsms: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)
    peer: np.ndarray | None = None


def compare_case(data_dir, case: str, matching_cfg: dict, validation_cfg: dict) -> CaseResult:
    """Match, triangulate and compare one case (module docstring); InputError on bad files.

    Parameters
    ----------
    data_dir, case : the s2p test-data folder and the case's name (:func:`case_files`).
    matching_cfg : the validated ``matching`` config.
    validation_cfg : the validated ``validation`` config; its ``s2p_pair_matching``
        overrides the matching of every pair (``method``, ``correct_pointing``).

    Returns
    -------
    :class:`CaseResult`; its ``report`` has ``status`` ``"compared"``, the images, the ROI
    window, the grid, ``comparison`` (our DSM against s2p's, with the issue's target),
    ``pairs`` (per secondary: comparison, pipeline report; for a pair also at the top
    level as ``pipeline``, ``two_ray_check``, ``point_binning_comparison``),
    ``multiview`` (several secondaries), ``sparse_check`` and ``runtime_s`` [s].
    """
    from saropt.stereo.multiview import multiview_height_map
    from saropt.stereo.grid import height_map_to_dsm
    from saropt.stereo.tracks import sparse_height_check, tracks

    t0 = time.perf_counter()
    files = case_files(data_dir, case)
    names = files["names"]
    _, full = read_raster(files["images"][0])
    # s2p's own config.json, not ours: its roi is optional there
    window = roi_window(files["s2p_config"].get("roi", {}), full["shape"])
    ref_img, ref_meta = read_raster(files["images"][0], window=window)
    secs = [read_raster(p) for p in files["images"][1:]]
    peer, dsm_meta = read_raster(files["dsm"])
    peer = np.asarray(peer, dtype=np.float64)
    if dsm_meta.get("nodata") is not None and np.isfinite(dsm_meta["nodata"]):
        peer = np.where(peer == dsm_meta["nodata"], np.nan, peer)
    epsg = dsm_meta["crs"].to_epsg() if dsm_meta["crs"] is not None else None
    if epsg is None or not (32601 <= epsg <= 32660 or 32701 <= epsg <= 32760):
        raise InputError(f"expected a WGS84 / UTM DSM, got CRS {dsm_meta['crs']}",
                         path=files["dsm"], field="crs")
    pair_cfg = dict(validation_cfg["s2p_pair_matching"])
    method = pair_cfg.pop("method")
    correct = bool(pair_cfg.pop("correct_pointing"))
    params = matching_params(matching_cfg, pair_cfg)
    grid = {"transform": dsm_meta["transform"], "shape": peer.shape, "epsg": epsg}
    ref = ref_meta["rpc"]
    report: dict = {"status": "compared", "case": case, "data_dir": str(data_dir),
                    "images": names, "reference": names[0],
                    "roi_window_rows_cols": list(window),
                    "grid": {"epsg": epsg, "shape": list(peer.shape),
                             "transform_gdal": list(dsm_meta["transform"].to_gdal())},
                    "pairs": {}, "matching_overrides": pair_cfg}
    pair_dsms, secondaries, heights = {}, [], []
    for name, (sec_img, sec_meta) in zip(names[1:], secs):
        pair = dsm_of_pair(ref_img, sec_img, ref, sec_meta["rpc"], **grid, params=params,
                           method=method, correct_pointing=correct)
        metrics = compare_with_target(pair.dsm, peer)
        entry = {"comparison": metrics, "pipeline": pair.report}
        if len(secs) == 1:
            binned, two_ray = point_cloud_check(ref, pair.secondary, pair.height, **grid)
            report.update(pipeline=pair.report, two_ray_check=two_ray,
                          point_binning_comparison=compare_with_target(binned, peer))
        report["pairs"][name] = entry
        pair_dsms[name] = pair.dsm
        secondaries.append(pair.secondary)
        heights.append(pair.height)
        log.info("%s: %s+%s vs s2p: median dz %.3f m, median |dz| %.3f m, %d cells (s2p %d)",
                 case, names[0], name, metrics["median_diff_m"], metrics["median_abs_diff_m"],
                 metrics["cells_valid"], metrics["cells_valid_reference"])
    if len(secs) == 1:
        dsm = pair_dsms[names[1]]
    else:
        height, info = multiview_height_map(ref, secondaries, heights)
        dsm = height_map_to_dsm(ref, height, **grid)
        report["multiview"] = info
    report["comparison"] = compare_with_target(dsm, peer)
    track_rc = tracks(ref_img, [s[0] for s in secs])
    report["sparse_check"] = sparse_height_check([ref] + [s[1]["rpc"] for s in secs], track_rc,
                                                 names, peer, dsm_meta["transform"], epsg)
    c = report["comparison"]
    log.info("%s: our DSM vs s2p: median |dz| %.3f m, NMAD %.3f m, %d cells valid (s2p %d), "
             "target %s", case, c["median_abs_diff_m"], c["nmad_m"], c["cells_valid"],
             c["cells_valid_reference"], "met" if c["target"]["met"] else "NOT met")
    report["runtime_s"] = time.perf_counter() - t0
    return CaseResult(report, dsm, pair_dsms, grid, peer)


def write_case_dsm(path, dsm: np.ndarray, grid: dict):
    """Our DSM as a float32 GeoTIFF on s2p's grid, ellipsoidal heights declared
    (:func:`saropt.io.dem.write_dem`, tag VERTICAL_DATUM=WGS84_ELLIPSOID, nodata -32768)."""
    from saropt.io.dem import ELLIPSOID, write_dem

    return write_dem(path, dsm, grid["transform"], vertical_datum=ELLIPSOID, crs=grid["epsg"])


def validate_s2p_case_files(data_dir, case: str, outputs: dict, *, matching_cfg: dict,
                            validation_cfg: dict) -> dict:
    """Compare one case with s2p's DSM and write every output; returns the JSON written.

    Parameters
    ----------
    data_dir, case : the s2p test-data folder and the case (:func:`case_files`).
    outputs : paths ``comparison`` (JSON), ``dsm`` (our DSM), ``pairs`` (a folder: one
        ``dsm_{secondary}.tif`` per pair), ``figure`` (PNG: ours, s2p's, the differences).
    matching_cfg, validation_cfg : the ``matching`` and ``validation`` configs.

    Raises
    ------
    InputError
        A case file is missing or malformed, or the DSM is not WGS84 / UTM.
    """
    from saropt.stereo.figure import plot_dsm_differences

    res = compare_case(Path(data_dir), case, dict(matching_cfg), dict(validation_cfg))
    pairs_dir = Path(outputs["pairs"])
    pairs_dir.mkdir(parents=True, exist_ok=True)
    for name, d in res.pair_dsms.items():
        write_case_dsm(pairs_dir / f"dsm_{name}.tif", d, res.grid)
    write_case_dsm(outputs["dsm"], res.dsm, res.grid)
    ref = res.report["reference"]
    panels = {f"{ref}+{n}": d for n, d in res.pair_dsms.items()}
    if len(res.pair_dsms) > 1:
        panels["+".join(res.report["images"])] = res.dsm
    assert res.peer is not None
    plot_dsm_differences(outputs["figure"], res.dsm, res.peer, panels,
                         title=f"s2p {case}: ours minus s2p [m]")
    write_json(outputs["comparison"], res.report)
    return res.report


def write_case_absent(data_dir, case: str, comparison_path) -> dict:
    """Write ``{"status": "data_absent", "message": ...}`` (naming what is missing) and log it."""
    d = Path(data_dir)
    missing = [str((d / p.format(case=case)).resolve()) for p in (CONFIG, PEER_DSM)
               if not (d / p.format(case=case)).is_file()]
    message = (f"s2p case {case!r} not found: {', '.join(missing) or d.resolve()} absent "
               "(config validation.s2p_pair_dir / s2p_cases); nothing was compared")
    log.warning(message)
    out = {"status": "data_absent", "case": case, "message": message}
    write_json(comparison_path, out)
    return out
