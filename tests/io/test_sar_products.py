"""The SAR-product dispatch (saropt.io.sar_products): a real area's SAR annotation may be a
TerraSAR-X L1B annotation, a SICD (tests/io/test_sicd.py) or a Sentinel-1 StripMap SLC
annotation; the other Sentinel-1 products are refused by name."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.config_checks import check_sar_product
from saropt.errors import ConfigError, ProductFormatError
from saropt.io.sar_products import read_sar_product
from saropt.io.sicd import SENTINEL1, TERRASARX, detect_sar_format
from saropt.io.terrasarx import write_tsx_annotation
from saropt.sensors.sar_synthetic import synthetic_model
from tests.conftest import shared_file

S1 = ("sar", "sentinel1")
S1_S3 = (*S1, "S1A_S3_SLC__1SDV_20210401T152855_20210401T152914_037258_04638E_6001.SAFE",
         "annotation", "s1a-s3-slc-vh-20210401t152855-20210401t152914-037258-04638e-001.xml")
S1_IW = (*S1, "S1A_IW_SLC__1SDV_20220104T170557_20220104T170624_041314_04E951_F1F1.SAFE",
         "annotation", "s1a-iw1-slc-vv-20220104t170558-20220104t170623-041314-04e951-004.xml")
#: the geolocation grid of the S3 annotation reprojected through the model [px]: the
#: annotation's own grid is given to about a hundredth of a pixel (tests/sensors)
S1_GRID_TOL_PX = 0.1


def test_terrasarx_is_detected_and_read(tmp_path):
    model = synthetic_model(11.57, 48.14, 520.0, off_nadir_deg=30.0, rows=50, cols=40,
                            line_interval=1.5e-4, range_pixel_spacing_m=0.6, wavelength_m=0.031)
    path = tmp_path / "sar.xml"
    write_tsx_annotation(path, model)
    back, meta = read_sar_product(path)
    assert meta["format"] == TERRASARX and back.shape == model.shape


@pytest.mark.realdata
def test_sentinel1_stripmap_slc_is_a_sar_annotation():
    path = shared_file(*S1_S3)
    assert detect_sar_format(path) == SENTINEL1
    model, meta = read_sar_product(path)
    assert meta["format"] == SENTINEL1 and meta["imaging_mode"] == "S3"
    assert meta["orbit_direction"] in ("ASCENDING", "DESCENDING")
    from saropt.io.sentinel1 import grid_image_coordinates, read_s1_geolocation_grid

    grid = read_s1_geolocation_grid(path)
    row, col = model.project(grid["longitude"], grid["latitude"], grid["height"])
    grow, gcol = grid_image_coordinates(model, grid)
    assert np.max(np.hypot(row - grow, col - gcol)) < S1_GRID_TOL_PX


@pytest.mark.realdata
def test_sentinel1_tops_slc_is_refused_naming_stripmap(tmp_path):
    path = shared_file(*S1_IW)
    with pytest.raises(ProductFormatError, match="only StripMap SLC"):
        read_sar_product(path)
    image = tmp_path / "sar.tif"
    image.write_bytes(b"x")
    with pytest.raises(ConfigError, match="only StripMap SLC") as err:
        check_sar_product({"products": {"sar_annotation": str(path), "sar": str(image)}},
                          source=tmp_path / "area.yaml")
    assert err.value.field == "products.sar_annotation"


@pytest.mark.realdata
def test_sentinel1_grd_is_refused():
    path = shared_file(*S1, "S1B_IW_GRDH_1SDV_20211223T051122_20211223T051147_030148_039993_5371.SAFE",
                       "annotation", "s1b-iw-grd-vv-20211223t051122-20211223t051147-030148-039993-001.xml")
    with pytest.raises(ProductFormatError, match="mode IW GRD; only StripMap SLC"):
        read_sar_product(path)
