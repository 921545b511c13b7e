"""The hostile-input catalogue (issue 16): one row per bad input, the error it must raise and
the words its message must hold.

Each :class:`Case` builds its bad input in a temporary folder and calls the library entry
point a rule calls (config validation, area files, RPC and annotation readers, preprocess,
DEM reading...). ``test_catalogue.py`` runs every row; :func:`table` counts them by family
for docs/reliability.md (a test checks it shows exactly that table).
A case is added here when a new failure is found, so the catalogue only grows.
"""

from __future__ import annotations

import copy
import functools
import re
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from saropt.errors import (ConfigError, InputError, OutputError, OutsideValidityError,
                           ProductFormatError, RPCFormatError)

REPO_ROOT = Path(__file__).resolve().parents[2]
CONFIG = REPO_ROOT / "config" / "config.yaml"
CONFIG_SCHEMA = REPO_ROOT / "workflow" / "schemas" / "config.schema.yaml"
AREA_SCHEMA = REPO_ROOT / "workflow" / "schemas" / "area.schema.yaml"
AREA_DIR = REPO_ROOT / "config" / "areas"
TSX = REPO_ROOT / "tests" / "data" / "tsx_level1product_small.xml"

#: the families, in the table's order, with the words the table uses
FAMILIES = {
    "config": "workflow config and --config overrides",
    "area": "study-area files",
    "rpc": "RPC files",
    "annotation": "TerraSAR-X annotations",
    "image": "image content",
    "dem": "DEM coverage and content",
    "model": "sensor-model calls",
    "files": "point clouds and point files",
}


@dataclass(frozen=True)
class Case:
    """One hostile input: ``run(tmp_path)`` must raise ``error`` with every one of
    ``words`` in its message (case-insensitive)."""

    id: str
    family: str
    change: str
    run: Callable[[Path], object]
    error: type[BaseException]
    words: tuple[str, ...]


CASES: list[Case] = []


def case(family: str, change: str, error: type[BaseException], *words: str):
    """Decorator: register ``run(tmp_path)`` as a case of ``family``."""
    def register(run):
        CASES.append(Case(run.__name__, family, change, run, error, tuple(words)))
        return run
    return register


# ----------------------------------------------------------------------------- config
@functools.lru_cache(maxsize=1)
def _base_config() -> dict:
    return yaml.safe_load(CONFIG.read_text())


def _validate(overrides: dict | None = None, edit: Callable[[dict], None] | None = None,
              **kw):
    from saropt.config import validate_config

    cfg = copy.deepcopy(_base_config())
    if edit is not None:
        edit(cfg)
    if overrides:
        for key, value in overrides.items():
            if isinstance(value, dict):
                cfg.setdefault(key, {}).update(value)
            else:
                cfg[key] = value
    return validate_config(cfg, CONFIG_SCHEMA, overrides=overrides, **kw)


def _set(section: str, key: str, value):
    def edit(cfg):
        cfg[section][key] = value
    return edit


@case("config", "unknown key matching.pathz", ConfigError, "config/config.yaml", "matching.pathz",
      "unknown key")
def config_unknown_key(tmp):
    _validate(edit=_set("matching", "pathz", 8))


@case("config", "matching.paths: 12", ConfigError, "matching.paths", "8, 16")
def config_bad_enum(tmp):
    _validate(edit=_set("matching", "paths", 12))


@case("config", "matching.levels: 9 (out of range)", ConfigError, "matching.levels", "maximum")
def config_out_of_range(tmp):
    _validate(edit=_set("matching", "levels", 9))


@case("config", "matching.p2 as a word", ConfigError, "matching.p2", "number")
def config_wrong_type(tmp):
    _validate(edit=_set("matching", "p2", "high"))


@case("config", "sar_rpc height range inverted", ConfigError, "sar_rpc.height_min_m", "below")
def config_inverted_rpc_heights(tmp):
    def edit(cfg):
        cfg["sar_rpc"]["height_min_m"], cfg["sar_rpc"]["height_max_m"] = 1300.0, -200.0
    _validate(edit=edit)


@case("config", "epipolar height range inverted", ConfigError, "epipolar.height_min_m", "below")
def config_inverted_epipolar_heights(tmp):
    def edit(cfg):
        cfg["epipolar"]["height_min_m"], cfg["epipolar"]["height_max_m"] = 1200.0, 0.0
    _validate(edit=edit)


@case("config", "epipolar range beyond the SAR RPC's fitted range", ConfigError,
      "epipolar.height_max_m", "fitted")
def config_epipolar_beyond_rpc(tmp):
    _validate(edit=_set("epipolar", "height_max_m", 2000.0))


@case("config", "census_window [7, 8] (even columns)", ConfigError, "matching.census_window",
      "7 rows x 8 columns", "odd")
def config_even_census_window(tmp):
    _validate(edit=_set("matching", "census_window", [7, 8]))


@case("config", "p2 3.0 with 16 paths (16-bit overflow)", ConfigError, "matching.p2",
      "overflows", "16 paths")
def config_p2_overflow(tmp):
    _validate(edit=_set("matching", "p2", 3.0))


@case("config", "p1 above p2", ConfigError, "matching.p1", "must not exceed")
def config_p1_above_p2(tmp):
    _validate(edit=_set("matching", "p1", 3.5))


@case("config", "validation pair: 16 paths with p2 3.0", ConfigError,
      "validation.s2p_pair_matching.p2", "overflows")
def config_validation_p2_overflow(tmp):
    def edit(cfg):
        cfg["validation"]["s2p_pair_matching"]["paths"] = 16
    _validate(edit=edit)


@case("config", "even nlmeans_patch_px", ConfigError, "preprocess.nlmeans_patch_px", "odd")
def config_even_nlmeans_patch(tmp):
    _validate(edit=_set("preprocess", "nlmeans_patch_px", 6))


@case("config", "even nlmeans_search_px", ConfigError, "preprocess.nlmeans_search_px", "odd")
def config_even_nlmeans_search(tmp):
    _validate(edit=_set("preprocess", "nlmeans_search_px", 16))


@case("config", "--config 'matching={levels: 9}' (nested override, out of range)", ConfigError,
      "command line", "matching.levels", "maximum")
def config_override_blamed_on_command_line(tmp):
    _validate(overrides={"matching": {"levels": "9"}})


@case("config", "--config 'matching={levels: two}' (nested override, not a number)",
      ConfigError, "command line", "matching.levels")
def config_override_not_a_number(tmp):
    _validate(overrides={"matching": {"levels": "two"}})


@case("config", "--configfile setting matching.paths: 12", ConfigError, "extra.yaml",
      "matching.paths")
def config_configfile_blamed(tmp):
    extra = tmp / "extra.yaml"
    extra.write_text("matching:\n  paths: 12\n")
    _validate(edit=_set("matching", "paths", 12), override_files=[extra])


@case("config", "YAML syntax error", ConfigError, "bad.yaml", "line 3")
def config_yaml_syntax(tmp):
    from saropt.config import load_yaml

    bad = tmp / "bad.yaml"
    bad.write_text("matching:\n  p2: 2.0\n  paths: [16\n")
    load_yaml(bad)


@case("config", "results a dangling link", ConfigError, "results", "does not exist", "link")
def config_results_dangling_link(tmp):
    from saropt.config import write_resolved_config

    (tmp / "results").symlink_to(tmp / "gone")
    write_resolved_config({}, tmp / "results" / "config.resolved.yaml")


@case("config", "config file that is a list", ConfigError, "list.yaml", "mapping")
def config_not_a_mapping(tmp):
    from saropt.config import load_yaml

    bad = tmp / "list.yaml"
    bad.write_text("- a\n- b\n")
    load_yaml(bad)


# ----------------------------------------------------------------------------- area files
def _area(tmp: Path, edit: Callable[[dict], None], name: str = "munich") -> dict:
    from saropt.config import load_area
    from saropt.scene.recipe import check_area

    data = yaml.safe_load((AREA_DIR / f"{name}.yaml").read_text())
    edit(data)
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    area = load_area(path, AREA_SCHEMA)
    check_area(area, source=path)
    return area


def _real_area(tmp: Path, **products) -> dict:
    files = {}
    for key in ("sar", "sar_annotation", "optical", "lidar", "srtm", "tie_points", "check_points"):
        f = tmp / f"{key}.dat"
        f.write_text("x")
        files[key] = str(f)
    files.update(products)

    def edit(d):
        for key in list(d):
            if key not in ("description", "centre", "mean_height_m", "utm_epsg", "study"):
                del d[key]
        d["kind"] = "real"
        d["study"] = {"rows": 1000, "cols": 1500}
        d["products"] = files
    return _area(tmp, edit)


@case("area", "unknown key in an area file", ConfigError, "munich.yaml", "unknown key")
def area_unknown_key(tmp):
    _area(tmp, lambda d: d.update(colour="red"))


@case("area", "the removed radiometry: key", ConfigError, "munich.yaml", "radiometry")
def area_removed_key(tmp):
    _area(tmp, lambda d: d.update(radiometry={"shared_texture": 0.5}))


@case("area", "latitude 95", ConfigError, "munich.yaml", "centre.lat")
def area_latitude_out_of_range(tmp):
    _area(tmp, lambda d: d["centre"].update(lat=95.0))


@case("area", "utm_epsg 32601 for Munich (wrong zone)", ConfigError, "munich.yaml", "utm_epsg",
      "zone 1", "zone 32")
def area_wrong_utm_zone(tmp):
    _area(tmp, lambda d: d.update(utm_epsg=32601))


@case("area", "utm_epsg 32732 for Munich (southern hemisphere)", ConfigError, "utm_epsg",
      "southern", "lat 48.14")
def area_wrong_hemisphere(tmp):
    _area(tmp, lambda d: d.update(utm_epsg=32732))


@case("area", "utm_epsg 32661 (UPS, not a UTM zone)", ConfigError, "utm_epsg", "not a WGS 84 / UTM")
def area_not_utm(tmp):
    _area(tmp, lambda d: d.update(utm_epsg=32661))


@case("area", "building heights inverted", ConfigError, "city.building_height_m", "minimum exceeds")
def area_inverted_building_heights(tmp):
    _area(tmp, lambda d: d["city"].update(building_height_m=[60.0, 6.0]))


@case("area", "SAR aimed beyond the image margin", ConfigError, "sar.aim_offset_m", "would not")
def area_sensors_miss(tmp):
    _area(tmp, lambda d: d["sar"].update(aim_offset_m=[500.0, 0.0]))


@case("area", "check_points: 0", ConfigError, "check_points", "minimum")
def area_no_check_points(tmp):
    _area(tmp, lambda d: d.setdefault("reference", {}).update(check_points=0))


@case("area", "a synthetic area with a products: key", ConfigError, "munich.yaml",
      "products: only for kind: real", "kind: synthetic")
def area_synthetic_with_products(tmp):
    _area(tmp, lambda d: d.update(products={"srtm": "dem.tif"}))


@case("area", "real area: a product file missing", ConfigError, "products.optical", "not found")
def area_missing_product(tmp):
    _real_area(tmp, optical=str(tmp / "nowhere.tif"))


@case("area", "real area: lidar: \"\"", ConfigError, "products.lidar", "empty path")
def area_empty_product_path(tmp):
    _real_area(tmp, lidar="")


@case("area", "real area: a product path that is a folder", ConfigError, "products.srtm", "folder")
def area_product_is_a_folder(tmp):
    _real_area(tmp, srtm=str(tmp))


@case("area", "real area without products:", ConfigError, "products")
def area_real_without_products(tmp):
    def edit(d):
        d["kind"] = "real"
    _area(tmp, edit)


# ----------------------------------------------------------------------------- RPC files
def _rpc_text(edit: Callable[[list[str]], list[str]] | None = None) -> str:
    """A valid ``KEY: value`` RPC (IKONOS / _RPC.TXT style) of a synthetic camera."""
    from saropt.sensors.rpc import RPCModel

    num_l = np.zeros(20)
    num_l[2] = -1.0   # row grows southward (P)
    num_s = np.zeros(20)
    num_s[1] = 1.0    # column grows eastward (L)
    den = np.zeros(20)
    den[0] = 1.0
    rpc = RPCModel.from_gdal({
        "LINE_OFF": 500, "SAMP_OFF": 500, "LAT_OFF": 48.14, "LONG_OFF": 11.56,
        "HEIGHT_OFF": 570, "LINE_SCALE": 500, "SAMP_SCALE": 500, "LAT_SCALE": 0.01,
        "LONG_SCALE": 0.01, "HEIGHT_SCALE": 500, "LINE_NUM_COEFF": num_l,
        "LINE_DEN_COEFF": den, "SAMP_NUM_COEFF": num_s, "SAMP_DEN_COEFF": den})
    lines = []
    for key, value in rpc.to_gdal().items():
        if isinstance(value, list):
            lines += [f"{key}_{i + 1}: {v:+.15e}" for i, v in enumerate(value)]
        else:
            lines.append(f"{key}: {value}")
    lines = edit(lines) if edit is not None else lines
    return "\n".join(lines) + "\n"


def _read_rpc_text(tmp: Path, edit):
    from saropt.io.rpc_readers import read_rpc

    path = tmp / "image_RPC.TXT"
    path.write_text(_rpc_text(edit))
    return read_rpc(path)


def _replace(key: str, value: str):
    return lambda lines: [f"{key}: {value}" if ln.split(":")[0] == key else ln for ln in lines]


@case("rpc", "file not found", RPCFormatError, "not found")
def rpc_missing_file(tmp):
    from saropt.io.rpc_readers import read_rpc

    read_rpc(tmp / "none_RPC.TXT")


@case("rpc", "LINE_OFF missing", RPCFormatError, "image_RPC.TXT", "LINE_OFF", "missing")
def rpc_missing_offset(tmp):
    _read_rpc_text(tmp, lambda lines: [ln for ln in lines if not ln.startswith("LINE_OFF")])


@case("rpc", "LINE_NUM_COEFF_20 missing", RPCFormatError, "LINE_NUM_COEFF_20", "missing coefficient")
def rpc_missing_coefficient(tmp):
    _read_rpc_text(tmp, lambda lines: [ln for ln in lines if not ln.startswith("LINE_NUM_COEFF_20:")])


@case("rpc", "LAT_SCALE 0", RPCFormatError, "LAT_SCALE", "non-zero")
def rpc_zero_scale(tmp):
    _read_rpc_text(tmp, _replace("LAT_SCALE", "0"))


@case("rpc", "LAT_OFF not a number", RPCFormatError, "LAT_OFF")
def rpc_not_a_number(tmp):
    _read_rpc_text(tmp, _replace("LAT_OFF", "forty-eight"))


@case("rpc", "all denominator coefficients zero", RPCFormatError, "SAMP_DEN_COEFF", "all zero")
def rpc_zero_denominator(tmp):
    _read_rpc_text(tmp, lambda lines: [f"{ln.split(':')[0]}: 0" if ln.startswith("SAMP_DEN_COEFF")
                                       else ln for ln in lines])


@case("rpc", "all numerator coefficients zero", RPCFormatError, "LINE_NUM_COEFF", "numerator",
      "all zero")
def rpc_zero_numerator(tmp):
    _read_rpc_text(tmp, lambda lines: [f"{ln.split(':')[0]}: 0" if ln.startswith("LINE_NUM_COEFF")
                                       else ln for ln in lines])


@case("rpc", "a key given twice with different values", RPCFormatError, "LAT_OFF", "twice")
def rpc_duplicate_key(tmp):
    _read_rpc_text(tmp, lambda lines: lines + ["LAT_OFF: 12.5"])


@case("rpc", "a line without 'key: value'", RPCFormatError, "image_RPC.TXT", "expected 'key:")
def rpc_garbage_line(tmp):
    _read_rpc_text(tmp, lambda lines: lines[:5] + ["garbage here"] + lines[5:])


@case("rpc", "binary bytes in a text RPC", RPCFormatError, "not a text RPC")
def rpc_binary(tmp):
    from saropt.io.rpc_readers import read_rpc

    path = tmp / "image_RPC.TXT"
    path.write_bytes(_rpc_text().encode()[:200] + b"\xff\xfe\x00\x81" + b"\n")
    read_rpc(path)


@case("rpc", "a truncated RPC (first 40 % of the file)", RPCFormatError, "missing")
def rpc_truncated(tmp):
    from saropt.io.rpc_readers import read_rpc

    text = _rpc_text()
    path = tmp / "image_RPC.TXT"
    path.write_text(text[: int(0.4 * len(text))].rsplit("\n", 1)[0] + "\n")
    read_rpc(path)


# ----------------------------------------------------------------------------- sensor models
def _rpc(tmp: Path):
    return _read_rpc_text(tmp, None)


@case("model", "project(inf, lat, h)", OutsideValidityError, "infinite")
def model_project_inf(tmp):
    rpc = _rpc(tmp)
    rpc.project(np.inf, 48.14, 570.0, check_validity=False)


@case("model", "localize(inf, col, h)", OutsideValidityError, "infinite")
def model_localize_inf(tmp):
    rpc = _rpc(tmp)
    rpc.localize(np.inf, 500.0, 570.0, check_validity=False)


@case("model", "project a point outside the RPC validity box", OutsideValidityError,
      "validity box", "check_validity=False")
def model_project_outside(tmp):
    _rpc(tmp).project(12.5, 48.14, 570.0)


# ----------------------------------------------------------------------------- annotations
def _tsx(tmp: Path, old: str, new: str, count: int = 1):
    from saropt.io.terrasarx import read_tsx_annotation

    text = TSX.read_text()
    assert old in text, old
    path = tmp / "annotation.xml"
    path.write_text(text.replace(old, new, count))
    return read_tsx_annotation(path)


def _tsx_tag(tag: str, value: str):
    """Replace the first ``<tag ...>text</tag>`` by ``<tag ...>value</tag>``."""
    text = TSX.read_text()
    m = re.search(rf"<{tag}(\s[^>]*)?>([^<]*)</{tag}>", text)
    assert m, tag
    return m.group(0), m.group(0).replace(f">{m.group(2)}<", f">{value}<")


@case("annotation", "numberOfRows not a number", ProductFormatError, "annotation.xml",
      "numberOfRows")
def tsx_rows_not_a_number(tmp):
    _tsx(tmp, *_tsx_tag("numberOfRows", "many"))


@case("annotation", "numberOfRows -5", ProductFormatError, "numberOfRows", "positive integer")
def tsx_rows_negative(tmp):
    _tsx(tmp, *_tsx_tag("numberOfRows", "-5"))


@case("annotation", "centerFrequency 0", ProductFormatError, "centerFrequency", "positive frequency")
def tsx_zero_frequency(tmp):
    _tsx(tmp, *_tsx_tag("centerFrequency", "0"))


@case("annotation", "lookDirection UP", ProductFormatError, "lookDirection", "RIGHT or LEFT")
def tsx_bad_look(tmp):
    _tsx(tmp, *_tsx_tag("lookDirection", "UP"))


@case("annotation", "a state vector's timeUTC garbled", ProductFormatError, "timeUTC")
def tsx_bad_time(tmp):
    _tsx(tmp, *_tsx_tag("timeUTC", "yesterday"))


@case("annotation", "not XML", ProductFormatError, "annotation.xml")
def tsx_not_xml(tmp):
    from saropt.io.terrasarx import read_tsx_annotation

    path = tmp / "annotation.xml"
    path.write_text("this is not xml")
    read_tsx_annotation(path)


@case("annotation", "truncated at half its length", ProductFormatError, "annotation.xml")
def tsx_truncated(tmp):
    from saropt.io.terrasarx import read_tsx_annotation

    text = TSX.read_text()
    path = tmp / "annotation.xml"
    path.write_text(text[: len(text) // 2])
    read_tsx_annotation(path)


# ----------------------------------------------------------------------------- image content
@functools.lru_cache(maxsize=1)
def _pair_models():
    from saropt.rpcfit import fit_rpc
    from saropt.sensors.sar_synthetic import synthetic_model

    sar = synthetic_model(11.56, 48.14, 570.0, off_nadir_deg=22.99, rows=400, cols=160,
                          line_interval=1.2e-4, range_pixel_spacing_m=0.45, wavelength_m=0.031,
                          ascending=False)
    rpc, _ = fit_rpc(sar, height_range=(500.0, 700.0), grid_size=6, layers=4)
    return sar, rpc


def _preprocess(tmp: Path, sar_pixels=None, optical_pixels=None):
    """Preprocess a small written pair whose SAR / optical pixels are replaced."""
    from saropt.io.points import PointTable, write_points
    from saropt.io.raster import write_raster
    from saropt.io.terrasarx import write_tsx_annotation
    from saropt.preprocess.files import preprocess_pair

    sar, rpc = _pair_models()
    rng = np.random.default_rng(3)
    shape = (400, 160)
    sar_img = rng.gamma(1.0, 100.0, shape).astype(np.float32) if sar_pixels is None else sar_pixels
    opt_img = rng.integers(100, 2000, shape).astype(np.uint16) if optical_pixels is None else optical_pixels
    write_tsx_annotation(tmp / "sar.xml", sar, {})
    write_raster(tmp / "sar.tif", np.asarray(sar_img, dtype=np.float32))
    write_raster(tmp / "optical.tif", opt_img, rpc=rpc)
    pts = PointTable(np.array(["a", "b"]), np.array([150.0, 200.5]), np.array([60.0, 70.0]),
                     np.array([160.0, 190.0]), np.array([50.0, 80.0]))
    write_points(tmp / "tie.csv", pts)
    write_points(tmp / "check.csv", pts)
    inp = {"sar": tmp / "sar.tif", "sar_annotation": tmp / "sar.xml", "optical": tmp / "optical.tif",
           "tie_points": tmp / "tie.csv", "check_points": tmp / "check.csv"}
    out = {k: tmp / "out" / f for k, f in (("sar", "sar.tif"), ("sar_annotation", "sar.xml"),
                                           ("optical", "optical.tif"), ("tie_points", "tie.csv"),
                                           ("check_points", "check.csv"),
                                           ("summary", "summary.json"))}
    area = {"study": {"rows": 200, "cols": 100}, "centre": {"lon": 11.56, "lat": 48.14},
            "mean_height_m": 570.0}
    cfg = {"pixel_spacing_m": 1.0, "speckle_filter": "nlmeans", "nlmeans_h": 0.3,
           "nlmeans_patch_px": 5, "nlmeans_search_px": 15}
    try:
        return preprocess_pair({k: str(v) for k, v in inp.items()},
                               {k: str(v) for k, v in out.items()}, area=area, cfg=cfg)
    finally:
        left = sorted(p.name for p in (tmp / "out").glob("*")) if (tmp / "out").exists() else []
        assert not any(n in left for n in ("sar.tif", "optical.tif", "summary.json")), left


@case("image", "an all-zero SAR image", InputError, "sar.tif", "SAR amplitude", "0.0% valid",
      "at least 50%")
def image_blank_sar(tmp):
    _preprocess(tmp, sar_pixels=np.zeros((400, 160), np.float32))


@case("image", "an all-NaN SAR image", InputError, "sar.tif", "valid pixels")
def image_nan_sar(tmp):
    _preprocess(tmp, sar_pixels=np.full((400, 160), np.nan, np.float32))


@case("image", "a constant SAR image", InputError, "sar.tif", "almost constant")
def image_constant_sar(tmp):
    _preprocess(tmp, sar_pixels=np.full((400, 160), 120.0, np.float32))


@case("image", "a constant optical image", InputError, "optical.tif", "almost constant")
def image_constant_optical(tmp):
    _preprocess(tmp, optical_pixels=np.full((400, 160), 700, np.uint16))


@case("image", "a SAR image 70 % zero", InputError, "sar.tif", "valid pixels", "at least 50%")
def image_mostly_empty_sar(tmp):
    img = np.random.default_rng(4).gamma(1.0, 100.0, (400, 160)).astype(np.float32)
    img[:, : int(0.7 * 160)] = 0.0
    _preprocess(tmp, sar_pixels=img)


# ----------------------------------------------------------------------------- DEM
def _dem_search(tmp: Path, lon0: float, lat0: float, size_deg: float):
    """The matcher's search centre over the catalogue's RPC camera with a DEM of
    ``size_deg`` degrees whose corner is at (lon0, lat0)."""
    from affine import Affine

    from saropt.io.dem import read_dem, write_dem
    from saropt.matching.files import search_centre

    rpc = _rpc(tmp)
    n = 60
    path = tmp / "srtm.tif"
    write_dem(path, np.full((n, n), 520.0), Affine(size_deg / n, 0, lon0, 0, -size_deg / n,
                                                   lat0 + size_deg), vertical_datum="ellipsoid")
    return search_centre(rpc, (1000, 1000), read_dem(path), 570.0, "srtm", dem_path=path)


@case("dem", "a DEM of another place (Berlin's for Munich)", InputError, "srtm.tif",
      "covers 0%", "lon 13.", "expected at least 90%")
def dem_elsewhere(tmp):
    _dem_search(tmp, 13.3, 52.4, 0.1)


@case("dem", "a DEM covering a quarter of the scene", InputError, "srtm.tif", "covers",
      "expected at least 90%")
def dem_too_small(tmp):
    _dem_search(tmp, 11.56, 48.14, 0.1)


# ----------------------------------------------------------------------------- point files
def _cloud(n: int = 120_000) -> np.ndarray:
    return np.random.default_rng(0).uniform(0, 100, (n, 3)) + [690_000.0, 5_330_000.0, 500.0]


@case("files", "a LAZ truncated at half its size", InputError, "half.laz", "truncated or corrupt",
      "reading points from 0")
def files_truncated_laz(tmp):
    from saropt.io.las import read_point_chunks
    from saropt.io.las_write import write_points

    write_points(tmp / "whole.laz", _cloud(), epsg=32632)
    data = (tmp / "whole.laz").read_bytes()
    (tmp / "half.laz").write_bytes(data[: len(data) // 2])
    _, _, chunks = read_point_chunks(tmp / "half.laz", chunk_points=50_000)
    for _ in chunks:
        pass


@case("files", "a LAZ truncated at half its size, read whole", InputError, "half.laz",
      "truncated or corrupt")
def files_truncated_laz_whole(tmp):
    from saropt.io.las import read_points
    from saropt.io.las_write import write_points

    write_points(tmp / "whole.laz", _cloud(), epsg=32632)
    data = (tmp / "whole.laz").read_bytes()
    (tmp / "half.laz").write_bytes(data[: len(data) // 2])
    read_points(tmp / "half.laz")


@case("files", "the disk fills while a LAZ is written", OutputError, "points.laz",
      "No space left on device")
def files_full_disk(tmp):
    from unittest import mock

    import laspy

    from saropt.io.las_write import open_point_writer

    xyz = _cloud(1000)
    full = OSError(28, "No space left on device")
    try:
        with mock.patch.object(laspy.LasWriter, "write_points", side_effect=full):
            with open_point_writer(tmp / "points.laz", mins=xyz.min(0), maxs=xyz.max(0),
                                   epsg=32632) as w:
                w.write(xyz)
    finally:
        assert not (tmp / "points.laz").exists()
        assert not list(tmp.glob("*.part*")), list(tmp.iterdir())


def _crs_less_laz(tmp: Path) -> Path:
    """A LAZ whose header declares no CRS (as many municipal LiDAR deliveries)."""
    import laspy

    xyz = _cloud(5000)
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.offsets, header.scales = xyz.min(0), [0.01, 0.01, 0.01]
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    las.write(tmp / "lidar.laz")
    return tmp / "lidar.laz"


@case("files", "a LiDAR without CRS and no lidar_crs (adjustment)", InputError, "lidar.laz",
      "declares no CRS", "lidar_crs")
def files_lidar_without_crs(tmp):
    from saropt.adjustment.surfaces import load_surfaces

    load_surfaces(_crs_less_laz(tmp), None)


@case("files", "a check-point CSV with only its header", InputError, "check.csv",
      "no check point", "header only")
def files_header_only_points(tmp):
    from saropt.io.points import REQUIRED_COLUMNS

    import saropt.preprocess.files as F

    path = tmp / "check.csv"
    path.write_text(",".join(REQUIRED_COLUMNS) + "\n")
    F._some_points(path, "check")


# ----------------------------------------------------------------- product content at start-up
def _real_area_with(tmp: Path, edit: Callable[[dict, Path], None]) -> dict:
    """A real area's start-up (saropt.config.load_area) on small valid products, one of them
    changed by ``edit(products, folder)``."""
    from saropt.config import load_area
    from tests.real_area_files import real_area, write_products

    products = write_products(tmp / "products")
    edit(products, tmp / "products")
    path = tmp / "area.yaml"
    path.write_text(yaml.safe_dump(real_area(products)))
    return load_area(path, AREA_SCHEMA)


def _rewrite_dem(folder: Path, heights, units: str | None = None) -> None:
    import rasterio

    with rasterio.open(folder / "dem.tif", "r+") as dst:
        dst.write(np.asarray(heights, np.float32)[None])
        if units is not None:
            dst.units = (units,)


@case("dem", "a DEM of voids only (-32768, no nodata)", ConfigError, "products.srtm",
      "no valid height")
def dem_voids_only(tmp):
    _real_area_with(tmp, lambda p, f: _rewrite_dem(f, np.full((20, 20), -32768.0)))


@case("dem", "a DEM in feet (band unit ft)", ConfigError, "products.srtm", "'ft'", "metres")
def dem_in_feet(tmp):
    _real_area_with(tmp, lambda p, f: _rewrite_dem(f, np.full((20, 20), 1716.0), units="ft"))


@case("dem", "a DEM 2000 m above the area's mean height", ConfigError, "products.srtm",
      "mean_height_m")
def dem_heights_elsewhere(tmp):
    _real_area_with(tmp, lambda p, f: _rewrite_dem(f, np.full((20, 20), 2570.0)))


def _move_dem(folder: Path, heights, lon0: float, lat0: float, step: float) -> None:
    from affine import Affine

    from saropt.io.dem import write_dem

    write_dem(folder / "dem.tif", np.asarray(heights, float), Affine(step, 0, lon0, 0, -step, lat0))


@case("dem", "a DEM moved 2 deg east (start-up)", ConfigError, "products.srtm", "covers 0 %")
def dem_moved_east(tmp):
    _real_area_with(tmp, lambda p, f: _move_dem(f, np.full((20, 20), 523.0), 13.55, 48.143,
                                                1 / 3600))


@case("dem", "a 1 x 1 DEM (start-up)", ConfigError, "products.srtm", "covers 0 %")
def dem_one_post(tmp):
    _real_area_with(tmp, lambda p, f: _move_dem(f, np.full((1, 1), 523.0), 11.5597, 48.1403,
                                                1 / 3600))


@case("dem", "a DEM with a void block over most of the footprint", ConfigError, "products.srtm",
      "voids over", "fill the voids")
def dem_void_block(tmp):
    z = np.full((20, 20), 523.0)
    z[2:18, 2:18] = np.nan
    _real_area_with(tmp, lambda p, f: _move_dem(f, z, 11.56 - 10 / 3600, 48.14 + 10 / 3600,
                                                1 / 3600))


def _write_lidar(folder: Path, xyz) -> None:
    from saropt.io.las_write import write_points as write_las

    write_las(folder / "lidar.laz", np.asarray(xyz, float).reshape(-1, 3), epsg=32632)


@case("files", "a LiDAR with a valid header and 0 points", ConfigError, "products.lidar",
      "holds no point")
def files_lidar_empty(tmp):
    _real_area_with(tmp, lambda p, f: _write_lidar(f, np.zeros((0, 3))))


@case("files", "every LiDAR point at z = 0", ConfigError, "products.lidar", "mean_height_m",
      "0.0 .. 0.0")
def files_lidar_at_zero(tmp):
    _real_area_with(tmp, lambda p, f: _write_lidar(f, [[691000.0, 5334000.0, 0.0],
                                                       [691001.0, 5334001.0, 0.0]]))


@case("files", "a LiDAR of another place (150 km east)", ConfigError, "products.lidar",
      "km from the area's centre")
def files_lidar_elsewhere(tmp):
    _real_area_with(tmp, lambda p, f: _write_lidar(f, [[841000.0, 5334000.0, 520.0],
                                                       [841001.0, 5334001.0, 521.0]]))


@case("files", "lidar_crs contradicting the CRS the LAZ declares", ConfigError, "lidar_crs",
      "contradicts", "UTM zone 32N")
def files_lidar_crs_conflict(tmp):
    from saropt.config import load_area
    from tests.real_area_files import real_area, write_products

    data = real_area(write_products(tmp / "products"))
    data["lidar_crs"] = 25833
    (tmp / "area.yaml").write_text(yaml.safe_dump(data))
    load_area(tmp / "area.yaml", AREA_SCHEMA)


@case("files", "a check point at sar_row 99999 (start-up, from the annotation's size)",
      ConfigError, "products.check_points", "p1", "outside")
def files_check_point_outside_the_sar(tmp):
    from saropt.io.points import PointTable, write_points

    def edit(products, folder):
        write_points(folder / "check_points.csv",
                     PointTable(np.array(["p1"]), [99999.0], [20.0], [30.0], [40.0]))
    _real_area_with(tmp, edit)


def table() -> str:
    """The reliability table of docs/reliability.md: cases per family (every row a test that passes)."""
    counts = Counter(c.family for c in CASES)
    lines = ["| family | cases held |", "|---|---:|"]
    lines += [f"| {FAMILIES[f]} | {counts[f]} |" for f in FAMILIES if counts[f]]
    lines.append(f"| **all** | **{len(CASES)}** |")
    return "\n".join(lines)


if __name__ == "__main__":  # python3 -m tests.reliability.catalogue: the docs/reliability.md table
    print(table())
