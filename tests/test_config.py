"""Config and study-area validation: defaults filled, unknown keys and bad values named."""

from __future__ import annotations

import copy
import inspect

import numpy as np
import pytest
import yaml

from saropt.config import load_area, validate_config
from saropt.errors import ConfigError
from tests.conftest import REPO_ROOT

SCHEMA = REPO_ROOT / "workflow" / "schemas" / "config.schema.yaml"
CONFIG = REPO_ROOT / "config" / "config.yaml"


@pytest.fixture()
def config():
    return yaml.safe_load(CONFIG.read_text())


def test_shipped_config_validates(config):
    out = validate_config(config, SCHEMA)
    assert out["matching"]["paths"] in (8, 16)
    assert out["evaluation"]["knn"] == 6


def test_defaults_are_filled():
    out = validate_config({"areas": ["x"]}, SCHEMA)
    assert out["area_dir"] == "config/areas"
    assert out["matching"]["height_halfrange_m"] == 20.0
    assert out["evaluation"]["srtm_threshold_m"] == 5.0


def test_unknown_key_is_named(config):
    bad = copy.deepcopy(config)
    bad["matching"]["pathz"] = 8
    with pytest.raises(ConfigError, match=r"matching\.pathz.*unknown key"):
        validate_config(bad, SCHEMA)


def test_unknown_top_level_key_is_named(config):
    bad = copy.deepcopy(config)
    bad["matchng"] = {}
    with pytest.raises(ConfigError, match="matchng"):
        validate_config(bad, SCHEMA)


@pytest.mark.parametrize(
    "section,key,value",
    [
        ("matching", "alpha", 1.5),
        ("matching", "paths", 12),
        ("matching", "levels", 5),
        ("evaluation", "knn", 1),
        ("adjustment", "model", "projective"),
    ],
)
def test_out_of_range_is_named(config, section, key, value):
    bad = copy.deepcopy(config)
    bad[section][key] = value
    with pytest.raises(ConfigError, match=rf"{section}\.{key}"):
        validate_config(bad, SCHEMA)


def test_every_config_key_is_commented():
    """Each key line of config.yaml is preceded by a comment line (meaning, unit)."""
    lines = CONFIG.read_text().splitlines()
    for i, line in enumerate(lines):
        stripped = line.strip()
        if not stripped or stripped.startswith("#") or ":" not in stripped:
            continue
        key = stripped.split(":", 1)[0]
        value = stripped.split(":", 1)[1].strip()
        if value == "" and not line.startswith(" "):
            continue  # a section header; its comment banner is above
        prev = lines[i - 1].strip()
        assert prev.startswith("#"), f"config.yaml line {i + 1}: key {key!r} has no comment above it"


def test_missing_area_file_is_named(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_area(tmp_path / "nowhere.yaml", REPO_ROOT / "workflow" / "schemas" / "area.schema.yaml")


# ----------------------------------------------------------------- one source of defaults
def _schema_properties(schema, path=()):
    """(key path, property schema) of every property of a schema, depth first."""
    for key, sub in (schema.get("properties") or {}).items():
        yield path + (key,), sub
        yield from _schema_properties(sub, path + (key,))


def _same(a, b) -> bool:
    """Equal values of equal types (20 and 20.0 are not the same config value)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


def test_schema_defaults_are_the_shipped_config(config):
    """Every `default:` of the schema equals config.yaml's value (sections' ``{}`` defaults
    only say "fill my keys"; their keys are checked one by one)."""
    schema = yaml.safe_load(SCHEMA.read_text())
    problems = []
    for path, sub in _schema_properties(schema):
        if "default" not in sub or sub["default"] == {}:
            continue
        name, node = ".".join(path), config
        for key in path:
            node = node.get(key, KeyError) if isinstance(node, dict) else KeyError
        if node is KeyError:
            problems.append(f"{name}: schema default {sub['default']!r}, not in config.yaml")
        elif not _same(sub["default"], node):
            problems.append(f"{name}: schema default {sub['default']!r} != config.yaml {node!r}")
    assert not problems, "\n".join(problems)


def test_every_config_key_has_a_schema_default_and_description(config):
    """Each key of config.yaml has a schema entry with a description and a default (the one
    required key, ``areas``, excepted: it has no default, a run must name its areas)."""
    schema = yaml.safe_load(SCHEMA.read_text())
    required = set(schema.get("required", []))
    problems = []

    def walk(node, sub, path):
        for key, value in node.items():
            name = ".".join(path + (key,))
            entry = (sub.get("properties") or {}).get(key)
            if entry is None:
                problems.append(f"{name}: no schema entry")
                continue
            if not entry.get("description"):
                problems.append(f"{name}: no description")
            if "default" not in entry and not (not path and key in required):
                problems.append(f"{name}: no default")
            if isinstance(value, dict):
                walk(value, entry, path + (key,))

    walk(config, schema, ())
    # and no schema key without a description
    problems += [f"{'.'.join(p)}: no description in the schema"
                 for p, sub in _schema_properties(schema) if not sub.get("description")]
    assert not problems, "\n".join(problems)


def test_schema_alone_gives_the_shipped_run(config):
    """A config naming only its areas (a user's own configfile, a library caller) resolves to
    the shipped config: the same keys, values and value types."""
    shipped = validate_config(config, SCHEMA)
    from_schema = validate_config({"areas": config["areas"]}, SCHEMA)
    assert _same(from_schema, shipped), yaml.safe_dump(from_schema)


def _defaults(fn) -> dict:
    return {k: p.default for k, p in inspect.signature(fn).parameters.items()
            if p.default is not inspect.Parameter.empty}


def test_library_defaults_are_the_shipped_config(config):
    """The library's keyword and dataclass defaults that mirror a config key are the shipped
    run's values: a library caller without a config matches, adjusts and evaluates as the
    workflow does."""
    from saropt.adjustment.estimate import combine_groups, estimate_bias
    from saropt.adjustment.tiepoints.match import match_tie_points, tie_point_candidates
    from saropt.epipolar import PAPER_HEIGHTS_M
    from saropt.evaluation.api import accuracy_report, srtm_filter_mask
    from saropt.evaluation.reference import blockwise_accuracy_report
    from saropt.evaluation.stream import streamed_accuracy_report
    from saropt.matching.epipolar_volume import match_epipolar, params_from_config
    from saropt.matching.hierarchy import SGMParams
    from saropt.matching.rectified import match_rectified
    from saropt.reconstruction.points import two_ray_check, two_ray_check_points
    from saropt.rpcfit import fit_rpc
    from saropt.scene.generate import generate_area
    from saropt.tiling.layout import overlap_px

    c = validate_config(config, SCHEMA)
    m, a = c["matching"], c["adjustment"]
    # matching: SGMParams() is what params_from_config makes of the shipped section
    assert SGMParams() == params_from_config(m, SGMParams.cost)
    assert SGMParams.cost in m["costs"]
    assert _defaults(match_epipolar)["halfrange_m"] == m["height_halfrange_m"]
    assert _defaults(match_epipolar)["params"] == SGMParams()
    rect = _defaults(match_rectified)
    assert {k: rect[k] for k in ("cost", "paths", "levels", "alpha", "lr_check", "subpixel")} == \
        {k: getattr(SGMParams(), k) for k in ("cost", "paths", "levels", "alpha", "lr_check", "subpixel")}
    ov = _defaults(overlap_px)
    assert list(ov["window"]) == m["census_window"] and ov["levels"] == m["levels"]
    assert ov["sgm_context_px"] == c["tiling"]["sgm_context_px"]
    # adjustment: the estimate and the automatic tie points
    for fn in (estimate_bias, combine_groups):
        d = _defaults(fn)
        assert (d["model"], d["threshold_px"], d["max_iter"], d["tol_px"]) == (
            a["model"], a["outlier_threshold_px"], a["max_iterations"], a["tolerance_px"])
    d = _defaults(match_tie_points)
    assert (d["similarity"], d["template_px"], d["search_px"], d["min_score"],
            d["plane_tol_m"], d["sar_smoothing_px"]) == (
        a["auto_similarity"], a["auto_template_px"], a["auto_search_px"], a["auto_min_score"],
        a["auto_plane_tol_m"], a["auto_sar_smoothing_px"])
    d = _defaults(tie_point_candidates)
    assert (d["template_px"], d["search_px"], d["sar_smoothing_px"]) == (
        a["auto_template_px"], a["auto_search_px"], a["auto_sar_smoothing_px"])
    # sar_rpc, epipolar, preprocess, reconstruction, evaluation
    d = _defaults(fit_rpc)
    assert (d["grid_size"], d["layers"], d["regularization"]) == (
        c["sar_rpc"]["grid_size"], c["sar_rpc"]["layers"], c["sar_rpc"]["regularization"])
    e = c["epipolar"]
    np.testing.assert_array_equal(PAPER_HEIGHTS_M, np.arange(
        e["height_min_m"], e["height_max_m"] + 1e-9, e["height_step_m"]))
    assert _defaults(generate_area)["pixel_spacing_m"] == c["preprocess"]["pixel_spacing_m"]
    for fn in (two_ray_check, two_ray_check_points):
        assert _defaults(fn)["tolerance_m"] == c["reconstruction"]["intersection_tolerance_m"]
    ev = c["evaluation"]
    assert _defaults(srtm_filter_mask)["threshold_m"] == ev["srtm_threshold_m"]
    for fn in (accuracy_report, blockwise_accuracy_report, streamed_accuracy_report):
        d = _defaults(fn)
        assert (d["k"], d["near_threshold_m"]) == (ev["knn"], ev["near_threshold_m"])
    assert _defaults(blockwise_accuracy_report)["block_size_m"] == ev["block_size_m"]


def test_census_window_is_rows_cols(config):
    """matching.census_window is (rows, cols), the library's order: the shipped [7, 9] is the
    7-row x 9-column window the matcher has always used; the former (width, height) [9, 7]
    is refused (9 rows exceed the 7 allowed) rather than silently transposed."""
    from saropt.matching.epipolar_volume import params_from_config

    c = validate_config(config, SCHEMA)
    assert c["matching"]["census_window"] == [7, 9]
    assert params_from_config(c["matching"], "census").census_window == (7, 9)
    old = copy.deepcopy(config)
    old["matching"]["census_window"] = [9, 7]
    with pytest.raises(ConfigError, match=r"matching\.census_window"):
        validate_config(old, SCHEMA)
