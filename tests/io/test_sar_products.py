"""The SAR-product dispatch (saropt.io.sar_products): a real area's SAR annotation may be a
TerraSAR-X L1B annotation, a SICD (tests/io/test_sicd.py) or a Sentinel-1 StripMap SLC
annotation; the other Sentinel-1 products are refused by name."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.config_checks import check_sar_product
from saropt.errors import ConfigError, ProductFormatError
from saropt.io.sar_products import open_sar_rows, read_sar_product, sar_image_shape
from saropt.io.sicd import SENTINEL1, TERRASARX, detect_sar_format
from saropt.io.terrasarx import write_tsx_annotation
from saropt.sensors.sar_synthetic import synthetic_model
from tests.conftest import REPO_ROOT, shared_file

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


#: the real S3 grid through its model: against the annotated times (measured 0.0039 rows,
#: 4e-6 columns) and against the annotated integer lines (0.140 rows: ESA's grid times are
#: not exactly those of the lines, 70 us off at the first point) [px]
S1_GRID_TIME_TOL_PX, S1_GRID_LINE_TOL_PX = 0.01, 0.15
#: the written product's model against the model it was written from [px]: the
#: microsecond times of the annotation move the first line by up to 0.5 us (0.5e-6 / the
#: line interval below = 0.0033 rows); ranges are written to 16 digits
S1_WRITTEN_ROW_TOL_PX = 0.5e-6 / 1.5e-4 + 1e-5
S1_WRITTEN_COL_TOL_PX = 1e-6


@pytest.mark.realdata
def test_sentinel1_grid_residuals_against_lines_and_times():
    from saropt.io.sentinel1 import grid_image_coordinates, read_s1_geolocation_grid

    path = shared_file(*S1_S3)
    model, _ = read_sar_product(path)
    grid = read_s1_geolocation_grid(path)
    row, col = model.project(grid["longitude"], grid["latitude"], grid["height"])
    grow, gcol = grid_image_coordinates(model, grid)
    assert np.abs(row - grow).max() < S1_GRID_TIME_TOL_PX
    assert np.abs(col - gcol).max() < S1_GRID_TIME_TOL_PX
    assert np.abs(row - grid["line"]).max() < S1_GRID_LINE_TOL_PX
    assert np.abs(col - grid["pixel"]).max() < S1_GRID_TIME_TOL_PX


def _element_paths(root) -> dict[str, list[str]]:
    """Element path (root-relative, no indices) -> the child tags in their first order."""
    out: dict[str, list[str]] = {}

    def walk(node, path):
        kids = out.setdefault(path, [])
        for child in node:
            if child.tag not in kids:
                kids.append(child.tag)
            walk(child, f"{path}/{child.tag}")
    walk(root, root.tag)
    return out


@pytest.fixture
def s1_written(tmp_path):
    from tools.s1_writer import write_s1_product

    model = synthetic_model(11.57, 48.14, 520.0, off_nadir_deg=24.0, rows=60, cols=50,
                            line_interval=1.5e-4, range_pixel_spacing_m=0.6,
                            wavelength_m=0.031, ascending=False)
    amplitude = np.random.default_rng(5).gamma(2.0, 20.0, model.shape).astype(np.float32)
    xml, tiff = write_s1_product(tmp_path, model, amplitude, height_m=520.0, seed=2)
    return model, amplitude, xml, tiff


@pytest.mark.realdata
def test_written_sentinel1_annotation_has_the_real_structure(s1_written):
    """Every element the writer emits is at a path of the real S3 SLC annotation, children
    in the real order (a subsequence of it), and the measurement is CInt16 as ESA's."""
    import xml.etree.ElementTree as ET

    import rasterio

    _, _, xml, tiff = s1_written
    real = _element_paths(ET.parse(shared_file(*S1_S3)).getroot())
    ours = _element_paths(ET.parse(xml).getroot())
    assert not sorted(set(ours) - set(real)), "element paths the real annotation does not have"
    for path, kids in ours.items():
        order = [real[path].index(k) for k in kids]
        assert order == sorted(order), f"{path}: children {kids} not in the real order"
    assert xml.parent.name == "annotation" and tiff.parent.name == "measurement"
    assert xml.parent.parent.suffix == ".SAFE" and xml.stem == tiff.stem
    with rasterio.open(tiff) as ds:
        assert ds.dtypes[0] == "complex_int16" and len(ds.gcps[0]) > 0


def test_written_sentinel1_product_reads_back_as_its_model(s1_written, tmp_path):
    from tools.s1_writer import dn_scale

    model, amplitude, xml, tiff = s1_written
    assert detect_sar_format(xml) == SENTINEL1
    back, meta = read_sar_product(xml)
    assert meta["imaging_mode"] == "S1" and meta["orbit_direction"] == "DESCENDING"
    rr, cc = np.meshgrid(np.linspace(0, 59, 5), np.linspace(0, 49, 5), indexing="ij")
    for h in (470.0, 520.0, 600.0):
        lon, lat = model.localize(rr, cc, np.full(rr.shape, h))
        row, col = back.project(lon, lat, np.full(rr.shape, h))
        assert np.abs(row - rr).max() < S1_WRITTEN_ROW_TOL_PX
        assert np.abs(col - cc).max() < S1_WRITTEN_COL_TOL_PX
    assert sar_image_shape(tiff, meta) == model.shape
    with open_sar_rows(tiff, meta) as rows:
        dn = rows(0, model.shape[0])
    scale = dn_scale(amplitude)
    # I and Q rounded to integers: |error| <= sqrt(2) / 2 DN
    assert np.abs(np.abs(dn) - amplitude * scale).max() <= 0.5 ** 0.5 + 1e-3
    check_sar_product({"products": {"sar_annotation": str(xml), "sar": str(tiff),
                                    "sar_format": "sentinel1"}}, source=tmp_path / "a.yaml")


@pytest.mark.parametrize("tool", ["s1_writer", "iceye_writer"])
def test_product_writers_run_as_their_docstrings_say(tool, tmp_path):
    """``python3 tools/<writer>.py ...`` from any folder (issue 30: iceye_writer stopped with
    ModuleNotFoundError: No module named 'tools')."""
    import subprocess
    import sys

    res = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / f"{tool}.py"), "--help"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "usage" in res.stdout
