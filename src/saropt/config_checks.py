"""Start-up checks that relate keys: what a schema cannot say.

The schema (``workflow/schemas/*.schema.yaml``) checks each value alone; these functions
check values against each other and against the world (a height range whose ends are in
the wrong order, a census window with an even side, a jump penalty that overflows the
16-bit aggregation, a UTM zone that does not contain the area, a product path that names a
folder). Each raises a :class:`~saropt.errors.ConfigError` naming the file and the key, so
a run stops before its first job instead of minutes later with a cryptic message.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from saropt.errors import ConfigError
from saropt.matching.scale import COST_SCALE, UINT16_MAX, aggregation_overflows

#: UTM zone width [deg of longitude]
UTM_ZONE_WIDTH_DEG = 6.0
#: farthest an area centre may lie from its UTM zone's central meridian [deg]: the zone's
#: half width plus one zone's width (a neighbouring zone is common near a zone border;
#: beyond, the scale error passes 1e-3)
UTM_MAX_MERIDIAN_OFFSET_DEG = 9.0
#: latitudes this close to the equator may use either hemisphere's UTM [deg]
UTM_EQUATOR_TOLERANCE_DEG = 1.0
#: EPSG codes of WGS 84 / UTM north (326zz) and south (327zz)
UTM_NORTH_BASE, UTM_SOUTH_BASE = 32600, 32700


def _range(cfg: dict, section: str, lo: str, hi: str, source) -> None:
    a, b = cfg[section][lo], cfg[section][hi]
    if not a < b:
        raise ConfigError(f"{section}.{lo} ({a}) must be below {section}.{hi} ({b})",
                          path=source, field=f"{section}.{lo}")


def _odd_window(window, field: str, source) -> None:
    rows, cols = (int(v) for v in window)
    if rows % 2 == 0 or cols % 2 == 0:
        raise ConfigError(f"census window {rows} rows x {cols} columns: both sides must be odd "
                          f"(expected [rows, cols], e.g. [7, 9])", path=source, field=field)


def _penalties(m: dict, prefix: str, source) -> None:
    p1, p2, paths = float(m["p1"]), float(m["p2"]), int(m["paths"])
    if p1 > p2:
        raise ConfigError(f"p1 ({p1}) must not exceed p2 ({p2})", path=source, field=f"{prefix}.p1")
    if aggregation_overflows(paths, p2):
        worst = paths * (COST_SCALE + int(round(p2 * COST_SCALE)))
        limit = (UINT16_MAX // paths - COST_SCALE) / COST_SCALE
        raise ConfigError(
            f"{paths} paths x (worst cost {COST_SCALE} + P2 {p2} x {COST_SCALE}) = {worst} "
            f"overflows the 16-bit aggregation ({UINT16_MAX}); expected p2 <= {limit:.3f} "
            f"with {paths} paths (or paths: 8)", path=source, field=f"{prefix}.p2")


def check_config(cfg: dict[str, Any], *, source: str | os.PathLike = "config") -> None:
    """Raise :class:`ConfigError` when keys of a validated config contradict each other."""
    _range(cfg, "sar_rpc", "height_min_m", "height_max_m", source)
    _range(cfg, "epipolar", "height_min_m", "height_max_m", source)
    ep, fit = cfg["epipolar"], cfg["sar_rpc"]
    if ep["height_step_m"] > ep["height_max_m"] - ep["height_min_m"]:
        raise ConfigError(f"epipolar.height_step_m ({ep['height_step_m']}) exceeds the traced "
                          f"range {ep['height_min_m']}..{ep['height_max_m']} m",
                          path=source, field="epipolar.height_step_m")
    if ep["height_min_m"] < fit["height_min_m"] or ep["height_max_m"] > fit["height_max_m"]:
        raise ConfigError(
            f"the epipolar curves are traced over {ep['height_min_m']}..{ep['height_max_m']} m "
            f"but the SAR RPC is fitted over {fit['height_min_m']}..{fit['height_max_m']} m "
            f"(both relative to the area mean); expected the traced range inside the fitted one",
            path=source, field="epipolar.height_max_m")
    half = float(cfg["matching"]["height_halfrange_m"])
    if -half < fit["height_min_m"] or half > fit["height_max_m"]:
        raise ConfigError(f"matching searches +-{half} m about the area mean, beyond the SAR RPC's "
                          f"fitted range {fit['height_min_m']}..{fit['height_max_m']} m",
                          path=source, field="matching.height_halfrange_m")
    pre = cfg["preprocess"]
    for key in ("nlmeans_patch_px", "nlmeans_search_px"):
        if int(pre[key]) % 2 == 0:
            raise ConfigError(f"{pre[key]} px: expected an odd size", path=source,
                              field=f"preprocess.{key}")
    if pre["nlmeans_patch_px"] > pre["nlmeans_search_px"]:
        raise ConfigError(f"the patch ({pre['nlmeans_patch_px']} px) is larger than the search "
                          f"window ({pre['nlmeans_search_px']} px)", path=source,
                          field="preprocess.nlmeans_patch_px")
    _odd_window(cfg["matching"]["census_window"], "matching.census_window", source)
    _penalties(cfg["matching"], "matching", source)
    pair = (cfg.get("validation") or {}).get("s2p_pair_matching")
    if pair:
        prefix = "validation.s2p_pair_matching"
        if "census_window" in pair:
            _odd_window(pair["census_window"], f"{prefix}.census_window", source)
        _penalties({**cfg["matching"], **pair}, prefix, source)


def check_utm_zone(area: dict[str, Any], *, source: str | os.PathLike = "area") -> None:
    """Raise when the area's ``utm_epsg`` is not a UTM zone that holds its ``centre``."""
    epsg = area.get("utm_epsg")
    if epsg is None:
        return
    lon, lat = float(area["centre"]["lon"]), float(area["centre"]["lat"])
    north = UTM_NORTH_BASE < epsg <= UTM_NORTH_BASE + 60
    south = UTM_SOUTH_BASE < epsg <= UTM_SOUTH_BASE + 60
    if not (north or south):
        raise ConfigError(f"EPSG:{epsg} is not a WGS 84 / UTM zone (expected 32601-32660 north, "
                          f"32701-32760 south)", path=source, field="utm_epsg")
    zone = epsg - (UTM_NORTH_BASE if north else UTM_SOUTH_BASE)
    meridian = -180.0 + (zone - 0.5) * UTM_ZONE_WIDTH_DEG
    offset = abs((lon - meridian + 180.0) % 360.0 - 180.0)
    if offset > UTM_MAX_MERIDIAN_OFFSET_DEG:
        raise ConfigError(
            f"EPSG:{epsg} (UTM zone {zone}, central meridian {meridian:.0f} deg) is {offset:.1f} deg "
            f"of longitude from the area centre (lon {lon}); expected the zone holding it "
            f"(zone {int((lon + 180.0) // UTM_ZONE_WIDTH_DEG) % 60 + 1}) or a neighbour",
            path=source, field="utm_epsg")
    if abs(lat) > UTM_EQUATOR_TOLERANCE_DEG and (lat > 0) != north:
        raise ConfigError(
            f"EPSG:{epsg} is a {'northern' if north else 'southern'}-hemisphere UTM zone but the "
            f"area centre is at lat {lat}", path=source, field="utm_epsg")


#: keys of ``products`` that are options, not paths
PRODUCT_OPTIONS = ("sar_format", "dem_vertical_datum")


def check_product_paths(area: dict[str, Any], *, source: str | os.PathLike = "area") -> None:
    """Raise when a real area's product path is empty, missing or a folder."""
    for key, product in (area.get("products") or {}).items():
        if product is None or key in PRODUCT_OPTIONS:
            continue
        if not str(product).strip():
            raise ConfigError("empty path; expected a file", path=source, field=f"products.{key}")
        p = Path(product)
        if not p.exists():
            raise ConfigError(f"product file not found: {product}", path=source, field=f"products.{key}")
        if p.is_dir():
            raise ConfigError(f"{product} is a folder; expected a file", path=source,
                              field=f"products.{key}")


def check_sar_product(area: dict[str, Any], *, source: str | os.PathLike = "area") -> None:
    """Detect the format of a real area's ``products.sar_annotation`` and check it.

    Raises :class:`ConfigError` naming the key when the file is of no known format, is a
    SICD that sarpy cannot read or that is no zero-Doppler image, differs from a declared
    ``products.sar_format`` (naming the format detected), or when ``products.sar`` is
    missing (TerraSAR-X, SICD XML, Sentinel-1) or names another file than a SICD NITF or
    an ICEYE SLC HDF5 (an ICEYE GRD is refused, naming why). Fills ``products.sar`` with
    the product when a SICD NITF or an ICEYE SLC holds the pixels and ``sar`` is omitted.
    """
    products = area.get("products")
    if not products or "sar_annotation" not in products:
        return
    from saropt.errors import ProductFormatError
    from saropt.io.sar_products import FORMAT_FAMILY
    from saropt.io.sar_products import read_iceye, read_s1_stripmap
    from saropt.io.sicd import (
        ICEYE_GRD,
        ICEYE_SLC,
        SENTINEL1,
        SICD_NITF,
        SICD_XML,
        detect_sar_format,
        read_sicd,
    )

    annotation = products["sar_annotation"]
    try:
        fmt = detect_sar_format(annotation)
        if fmt in (SICD_NITF, SICD_XML):
            read_sicd(annotation, check=False)  # grid, algorithm, timing: no projection yet
        elif fmt == SENTINEL1:
            read_s1_stripmap(annotation)  # StripMap SLC only
        elif fmt in (ICEYE_SLC, ICEYE_GRD):
            read_iceye(annotation, fmt)  # SLC only
    except ProductFormatError as exc:
        raise ConfigError(str(exc), path=source, field="products.sar_annotation") from None
    declared = products.get("sar_format")
    if declared is not None and declared != FORMAT_FAMILY[fmt]:
        raise ConfigError(f"products.sar_format is {declared} but {annotation} is a "
                          f"{FORMAT_FAMILY[fmt]} product (format detected: {fmt})",
                          path=source, field="products.sar_format")
    sar = products.get("sar")
    if fmt in (SICD_NITF, ICEYE_SLC):
        what = "SICD NITF" if fmt == SICD_NITF else "ICEYE SLC HDF5"
        if sar is None:
            products["sar"] = annotation
        elif not os.path.samefile(sar, annotation):
            raise ConfigError(f"{sar} is not the {what} {annotation}, which holds the pixels; "
                              "expected the same file (or omit products.sar)", path=source,
                              field="products.sar")
    elif sar is None:
        raise ConfigError(f"missing; a {fmt} annotation needs its image (a GeoTIFF)",
                          path=source, field="products.sar")
