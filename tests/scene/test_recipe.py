"""Study-area files: the shipped ones validate; bad ones stop with a clear message."""

from __future__ import annotations

import pytest
import yaml

from saropt.config import load_area
from saropt.errors import ConfigError
from saropt.scene.recipe import check_area

from tests.conftest import REPO_ROOT

SCHEMA = REPO_ROOT / "workflow" / "schemas" / "area.schema.yaml"
AREAS = REPO_ROOT / "config" / "areas"


def _write(tmp_path, data, name="bad"):
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def _munich():
    return yaml.safe_load((AREAS / "munich.yaml").read_text())


@pytest.mark.parametrize("name", ["munich", "berlin", "tiny"])
def test_shipped_areas_validate_with_table1_geometry(name):
    area = load_area(AREAS / f"{name}.yaml", SCHEMA)
    check_area(area)
    assert area["kind"] == "synthetic" and area["name"] == name
    if name == "berlin":
        assert area["sar"]["off_nadir_deg"] == 36.11 and area["optical"]["off_nadir_deg"] == 29.1
    if name == "munich":
        assert area["sar"]["off_nadir_deg"] == 22.99 and area["optical"]["off_nadir_deg"] == 5.2
        assert (area["study"]["rows"], area["study"]["cols"]) == (1000, 1500)
    assert area["sar"]["frequency_hz"] == 9.65e9  # default filled in


def test_unknown_key_is_named(tmp_path):
    data = _munich()
    data["city"]["bulding_height_m"] = [5, 10]
    with pytest.raises(ConfigError, match="unknown key.*bulding_height_m") as exc:
        load_area(_write(tmp_path, data), SCHEMA)
    assert "bad.yaml" in str(exc.value)


def test_off_nadir_beyond_60_deg(tmp_path):
    data = _munich()
    data["sar"]["off_nadir_deg"] = 61.0
    with pytest.raises(ConfigError, match=r"sar\.off_nadir_deg.*61.*maximum of 60"):
        load_area(_write(tmp_path, data), SCHEMA)


def test_sensors_not_seeing_the_same_scene(tmp_path):
    data = _munich()
    data["optical"]["aim_offset_m"] = [3000.0, 0.0]
    area = load_area(_write(tmp_path, data), SCHEMA)
    with pytest.raises(ConfigError, match=r"optical\.aim_offset_m.*would not both see"):
        check_area(area)


def test_real_area_with_a_missing_product(tmp_path):
    from tests.real_area_files import write_products

    # the SAR annotation's format is detected at start-up (a real, small TerraSAR-X one), the
    # point files, the LiDAR header and the DEM's datum read
    products = write_products(tmp_path / "products")
    data = {"kind": "real", "centre": {"lon": 11.5, "lat": 48.1}, "mean_height_m": 570.0,
            "products": dict(products)}
    area = load_area(_write(tmp_path, data, "real"), SCHEMA)
    assert area["study"]["rows"] == 1000
    data["products"]["optical"] = str(tmp_path / "missing.tif")
    with pytest.raises(ConfigError, match=r"products\.optical.*not found.*missing\.tif"):
        load_area(_write(tmp_path, data, "real"), SCHEMA)


def test_real_area_needs_products_and_synthetic_no_products(tmp_path):
    with pytest.raises(ConfigError, match="products"):
        load_area(_write(tmp_path, {"kind": "real", "centre": {"lon": 1, "lat": 45},
                                    "mean_height_m": 0.0}), SCHEMA)
    data = _munich()
    data["products"] = {}
    with pytest.raises(ConfigError):
        load_area(_write(tmp_path, data), SCHEMA)


def test_inverted_range_is_refused(tmp_path):
    data = _munich()
    data["city"]["building_height_m"] = [60.0, 6.0]
    with pytest.raises(ConfigError, match=r"city\.building_height_m.*minimum exceeds maximum"):
        check_area(load_area(_write(tmp_path, data), SCHEMA))


def test_no_per_area_radiometry(tmp_path):
    """Issue 13: one set of renderer laws for every area. An area file that still says how
    alike its images should be (the old ``radiometry:`` keys) stops, naming the key."""
    area = _munich()
    area["radiometry"] = {"flat_roof_sigma0": 0.02}
    with pytest.raises(ConfigError, match="radiometry"):
        load_area(_write(tmp_path, area), SCHEMA)
    for name in ("munich", "berlin", "tiny"):
        assert "radiometry" not in load_area(AREAS / f"{name}.yaml", SCHEMA)
