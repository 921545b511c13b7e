"""SICD products (saropt.io.sicd, saropt.sensors.sicd_geometry): a saropt model written as a
SICD with sarpy's writer (tools/sicd_writer.py) reads back as the same model, agrees with
sarpy's own projection, and the products saropt cannot model are refused by name."""

from __future__ import annotations

import copy
import re

import numpy as np
import pytest

from saropt.errors import ConfigError, ProductFormatError
from saropt.geodesy import SPEED_OF_LIGHT
from saropt.io.sar_products import open_sar_rows, read_sar_product, sar_image_shape
from saropt.io.sicd import MODEL_TOLERANCE_PX, SICD_NITF, SICD_XML, detect_sar_format, read_sicd
from saropt.io.terrasarx import write_tsx_annotation
from saropt.sensors.sar_synthetic import synthetic_model
from tests.io.conftest import TYPED_LEAVES
from saropt.sensors.sicd_geometry import (
    REQUIRED_ELEMENTS,
    sicd_model_disagreement_px,
    sicd_range_doppler_model,
)
from tools.sicd_writer import sicd_structure, write_sicd

pytest.importorskip("sarpy")

#: the SICD model and the model it was written from agree to this [px]: the ARP polynomial
#: fit leaves 2e-8 m, CollectStart is rounded to 1 us and shifted back exactly
SAME_MODEL_PX = 1e-4
#: |s| of the pixels read and the amplitude written agree to float32 rounding [-]
AMPLITUDE_RTOL = 1e-6
HEIGHT_M = 520.0
SHAPE = (240, 180)  # saropt rows (azimuth) x cols (range)


def _model(look_side="right", ascending=True):
    return synthetic_model(11.57, 48.14, HEIGHT_M, off_nadir_deg=30.0, rows=SHAPE[0], cols=SHAPE[1],
                           line_interval=1.5e-4, range_pixel_spacing_m=0.6, look_side=look_side,
                           ascending=ascending, wavelength_m=SPEED_OF_LIGHT / 9.65e9)


def _amplitude():
    return np.random.default_rng(3).gamma(2.0, 50.0, SHAPE).astype(np.float32)


def _max_model_difference_px(a, b):
    r = np.linspace(0, a.rows - 1, 9)
    c = np.linspace(0, a.cols - 1, 9)
    rr, cc = np.meshgrid(r, c, indexing="ij")
    worst = 0.0
    for h in (HEIGHT_M - 200.0, HEIGHT_M, HEIGHT_M + 1300.0):
        lon, lat = a.localize(rr, cc, h)
        pr, pc = b.project(lon, lat, h)
        worst = max(worst, float(np.max(np.hypot(pr - rr, pc - cc))))
    return worst


@pytest.mark.parametrize("look_side, ascending, reverse", [
    ("right", True, False), ("left", False, True)])
def test_sicd_nitf_reads_back_as_the_model_it_was_written_from(tmp_path, look_side, ascending,
                                                                reverse):
    model, amp = _model(look_side, ascending), _amplitude()
    path = tmp_path / "sar.nitf"
    write_sicd(path, model, amp, scp_height_m=HEIGHT_M, seed=1, reverse_columns=reverse)
    assert detect_sar_format(path) == SICD_NITF
    back, meta = read_sicd(path)
    assert back.shape == model.shape and back.look_side == look_side
    assert meta["flipped"] is reverse
    assert meta["orbit_direction"] == ("ASCENDING" if ascending else "DESCENDING")
    assert _max_model_difference_px(model, back) < SAME_MODEL_PX
    check = meta["sarpy_check"]
    assert max(check["image_to_ground_px"], check["ground_to_image_px"]) < MODEL_TOLERANCE_PX
    assert sar_image_shape(path, meta) == model.shape
    with open_sar_rows(path, meta) as rows:
        got = rows(5, 37)
    assert got.dtype == np.complex64 and got.shape == (32, SHAPE[1])
    np.testing.assert_allclose(np.abs(got), amp[5:37], rtol=AMPLITUDE_RTOL)


def test_sicd_xml_with_complex_geotiff_beside(tmp_path):
    model, amp = _model(), _amplitude()
    path = tmp_path / "sar.xml"
    write_sicd(path, model, amp, scp_height_m=HEIGHT_M, xml=True)
    back, meta = read_sar_product(path)
    assert meta["format"] == SICD_XML
    assert _max_model_difference_px(model, back) < SAME_MODEL_PX
    image = path.with_suffix(".tif")
    with open_sar_rows(image, meta) as rows:
        np.testing.assert_allclose(np.abs(rows(0, SHAPE[0])), amp, rtol=AMPLITUDE_RTOL)


@pytest.fixture(scope="module")
def sicd():
    return sicd_structure(_model(), scp_height_m=HEIGHT_M)


def test_polar_format_is_refused_naming_what_was_found(sicd):
    pfa = copy.deepcopy(sicd)
    pfa.ImageFormation.ImageFormAlgo = "PFA"
    pfa.Grid.Type = "RGAZIM"
    with pytest.raises(ProductFormatError, match=r"PFA.*RGAZIM.*polar format") as err:
        sicd_range_doppler_model(pfa)
    assert err.value.field == "ImageFormation.ImageFormAlgo"


def test_other_grids_are_refused(sicd):
    other = copy.deepcopy(sicd)
    other.Grid.Type = "XRGYCR"
    with pytest.raises(ProductFormatError, match="Grid.Type 'XRGYCR'") as err:
        sicd_range_doppler_model(other)
    assert err.value.field == "Grid.Type"
    other = copy.deepcopy(sicd)
    other.RMA.INCA = None  # an RMA image on no INCA grid (RMAT / RMCR)
    with pytest.raises(ProductFormatError, match="RMA.ImageType absent") as err:
        sicd_range_doppler_model(other)
    assert err.value.field == "RMA.ImageType"


def test_curved_time_ca_is_refused(sicd):
    curved = copy.deepcopy(sicd)
    c = list(curved.RMA.INCA.TimeCAPoly.Coefs) + [1e-9]  # 1e-9 s/m^2 over +-100 m: 1e-5 s
    curved.RMA.INCA.TimeCAPoly = c
    with pytest.raises(ProductFormatError, match="departs from a linear time"):
        sicd_range_doppler_model(curved)


def test_sarpy_agrees_with_the_model_of_the_structure(sicd):
    model, flipped = sicd_range_doppler_model(sicd)
    check = sicd_model_disagreement_px(sicd, model, flipped, grid=3)
    assert check["points"] == 9 * 4
    assert check["image_to_ground_px"] < MODEL_TOLERANCE_PX
    assert check["ground_to_image_px"] < MODEL_TOLERANCE_PX


# ----------------------------------------------------------------------------- format / config
@pytest.fixture(scope="module")
def nitf(tmp_path_factory):
    path = tmp_path_factory.mktemp("sicd") / "sar.ntf"
    write_sicd(path, _model(), _amplitude(), scp_height_m=HEIGHT_M)
    return path


def test_extension_and_content_must_agree(nitf, tmp_path):
    as_xml = tmp_path / "sar.xml"
    as_xml.write_bytes(nitf.read_bytes())
    with pytest.raises(ProductFormatError, match="format detected: sicd-nitf"):
        detect_sar_format(as_xml)
    tsx = tmp_path / "tsx.ntf"
    write_tsx_annotation(tsx, _model())
    with pytest.raises(ProductFormatError, match="format detected: terrasarx"):
        detect_sar_format(tsx)


@pytest.mark.parametrize("content, match", [
    (b"\x00\x01binary", "neither XML, NITF, HDF5 nor TIFF"),
    (b"<?xml version='1.0'?><SIDD/>", "root <SIDD>"),
    (b"NITF02.10" + b"0" * 400, "NITF"),
])
def test_unknown_content_is_named(tmp_path, content, match):
    path = tmp_path / "product.bin"
    path.write_bytes(content)
    with pytest.raises(ProductFormatError, match=match):
        detect_sar_format(path)


def _area(tmp_path, **products):
    from saropt.config_checks import check_sar_product

    area = {"kind": "real", "products": products}
    check_sar_product(area, source=tmp_path / "area.yaml")
    return area


def test_a_sicd_nitf_fills_products_sar(nitf, tmp_path):
    area = _area(tmp_path, sar_annotation=str(nitf))
    assert area["products"]["sar"] == str(nitf)
    _area(tmp_path, sar_annotation=str(nitf), sar=str(nitf), sar_format="sicd")


def test_declared_format_that_differs_names_the_detected_one(nitf, tmp_path):
    with pytest.raises(ConfigError, match="format detected: sicd-nitf") as err:
        _area(tmp_path, sar_annotation=str(nitf), sar_format="terrasarx")
    assert err.value.field == "products.sar_format"


def test_unreadable_sicd_stops_naming_file_and_key(nitf, tmp_path):
    broken = tmp_path / "broken.ntf"
    broken.write_bytes(nitf.read_bytes()[:2000])
    with pytest.raises(ConfigError, match="broken.ntf") as err:
        _area(tmp_path, sar_annotation=str(broken))
    assert err.value.field == "products.sar_annotation"


def test_a_sicd_nitf_with_another_image_is_refused(nitf, tmp_path):
    other = tmp_path / "other.tif"
    other.write_bytes(b"x")
    with pytest.raises(ConfigError, match="holds the pixels") as err:
        _area(tmp_path, sar_annotation=str(nitf), sar=str(other))
    assert err.value.field == "products.sar"


@pytest.mark.parametrize("path", [p for p in REQUIRED_ELEMENTS if p not in TYPED_LEAVES])
def test_a_missing_element_is_named(sicd, path):
    broken = copy.deepcopy(sicd)
    *parents, leaf = path.split(".")
    node = broken
    for part in parents:
        node = getattr(node, part)
    setattr(node, leaf, None)
    with pytest.raises(ProductFormatError, match=re.escape(f"{path} absent")) as err:
        sicd_range_doppler_model(broken, source="x.xml")
    assert err.value.field == path and err.value.path == "x.xml"
