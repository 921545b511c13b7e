"""Config and study-area validation: defaults filled, unknown keys and bad values named."""

from __future__ import annotations

import copy

import pytest
import yaml

from saropt.config import load_area, validate_config
from saropt.errors import ConfigError
from conftest import REPO_ROOT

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
