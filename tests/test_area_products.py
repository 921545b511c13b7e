"""saropt.area_products: a real area's optional products, the DEM alias and datum, the
start-up checks of the files and the fallbacks (issue 18 items 3-5)."""

from __future__ import annotations

import logging

import pytest
import yaml

from saropt.area_products import (
    check_tie_point_sources,
    dem_vertical_datum,
    has_product,
    inputs_summary,
    resolve_height_source,
    resolve_products,
)
from saropt.config import load_area
from saropt.errors import ConfigError
from tests.conftest import REPO_ROOT
from tests.real_area_files import real_area, write_products

SCHEMA = REPO_ROOT / "workflow" / "schemas" / "area.schema.yaml"


def _load(tmp_path, products, name="area"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(real_area(products)))
    return load_area(path, SCHEMA)


def test_minimal_area_sar_optical_dem_only(tmp_path):
    products = write_products(tmp_path / "p", lidar=False, tie_points=False, check_points=False)
    area = _load(tmp_path, products)
    assert not any(has_product(area, k) for k in ("lidar", "tie_points", "check_points"))
    assert area["products"]["dem_vertical_datum"] == "egm96"  # what the file declares
    assert inputs_summary(area) == {
        "inputs": {"lidar": False, "tie_points": False, "check_points": False},
        "not_measured": {"table4": "not measured (no check points)",
                         "table5": "not measured (no LiDAR)",
                         "table6": "not measured (no LiDAR)"}}


def test_full_area_and_synthetic_areas_have_every_product(tmp_path):
    area = _load(tmp_path, write_products(tmp_path / "p"))
    assert inputs_summary(area)["not_measured"] == {}
    assert has_product({"kind": "synthetic"}, "lidar")


def test_dem_alias_becomes_srtm(tmp_path):
    products = write_products(tmp_path / "p", dem_key="dem")
    area = _load(tmp_path, products)
    assert area["products"]["srtm"] == products["dem"] and "dem" not in area["products"]


def test_both_dem_keys_or_none_are_refused(tmp_path):
    products = write_products(tmp_path / "p")
    with pytest.raises(ConfigError, match=r"products\.dem.*both"):
        resolve_products({"kind": "real", "products": {**products, "dem": products["srtm"]}})
    del products["srtm"]
    with pytest.raises(ConfigError, match="srtm|dem"):
        _load(tmp_path, products)


def test_dem_datum_key_file_or_egm96(tmp_path, caplog):
    declared = write_products(tmp_path / "a", dem_declares="ellipsoid")
    assert _load(tmp_path, declared, "a")["products"]["dem_vertical_datum"] == "ellipsoid"
    overridden = write_products(tmp_path / "b", dem_declares="ellipsoid", vertical_datum="egm96")
    assert _load(tmp_path, overridden, "b")["products"]["dem_vertical_datum"] == "egm96"
    plain = write_products(tmp_path / "c", dem_declares=None)
    with caplog.at_level(logging.WARNING, logger="saropt.area_products"):
        assert dem_vertical_datum({"products": plain}) == "egm96"
    assert "declares no vertical datum" in caplog.text


def test_an_unknown_datum_is_refused_by_the_schema(tmp_path):
    products = write_products(tmp_path / "p", vertical_datum="navd88")
    with pytest.raises(ConfigError, match="dem_vertical_datum"):
        _load(tmp_path, products)


def test_egm2008_without_a_grid_is_refused_naming_the_key(tmp_path):
    from saropt.geoid_proj import find_proj_grid

    if find_proj_grid("egm2008") is not None:
        pytest.skip("PROJ's EGM2008 grid is installed here")
    products = write_products(tmp_path / "p", vertical_datum="egm2008")
    with pytest.raises(ConfigError, match=r"products\.dem_vertical_datum.*us_nga_egm08_25\.tif"):
        _load(tmp_path, products)


@pytest.mark.parametrize("key", ["tie_points", "check_points"])
def test_an_unreadable_point_file_names_the_key_and_file(tmp_path, key):
    products = write_products(tmp_path / "p")
    with open(products[key], "w") as f:
        f.write("id,sar_row\n")
    with pytest.raises(ConfigError, match=rf"products\.{key}.*{key}\.csv"):
        _load(tmp_path, products)
    with open(products[key], "w") as f:
        f.write("id,sar_row,sar_col,opt_row,opt_col\n")
    with pytest.raises(ConfigError, match=rf"products\.{key}.*holds no point"):
        _load(tmp_path, products)


def test_an_unreadable_lidar_names_the_key(tmp_path):
    products = write_products(tmp_path / "p")
    with open(products["lidar"], "w") as f:
        f.write("not a LAS file")
    with pytest.raises(ConfigError, match=r"products\.lidar.*lidar\.laz"):
        _load(tmp_path, products)


def test_an_undeclared_missing_dem_names_the_key(tmp_path):
    products = write_products(tmp_path / "p")
    with open(products["srtm"], "w") as f:
        f.write("not a GeoTIFF")
    with pytest.raises(ConfigError, match=r"products\.srtm.*dem\.tif"):
        _load(tmp_path, products)


def test_no_tie_points_of_any_kind(tmp_path):
    area = _load(tmp_path, write_products(tmp_path / "p", tie_points=False))
    check_tie_point_sources(area, {"auto_tie_points": True})
    with pytest.raises(ConfigError, match=r"products\.tie_points.*auto_tie_points"):
        check_tie_point_sources(area, {"auto_tie_points": False})


def test_height_source_lidar_falls_back_to_the_dem(caplog):
    with caplog.at_level(logging.INFO, logger="saropt.area_products"):
        assert resolve_height_source("lidar", {"srtm": None}, area_name="x") == "srtm"
    assert "no LiDAR" in caplog.text
    assert resolve_height_source("lidar", {}) == "mean"
    assert resolve_height_source("lidar", {"lidar": None, "srtm": None}) == "lidar"
    assert resolve_height_source("column", {"srtm": None}) == "column"
