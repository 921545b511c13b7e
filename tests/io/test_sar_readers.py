"""SAR product readers: ICEYE GCPs, TerraSAR-X annotation round trip, bad input."""

from __future__ import annotations

import re

import numpy as np
import pytest

from saropt.errors import ProductFormatError
from saropt.geodesy import SPEED_OF_LIGHT
from saropt.io.terrasarx import read_tsx_annotation, write_tsx_annotation
from saropt.sensors.range_doppler import COL_TOL
from saropt.sensors.sar_synthetic import synthetic_model
from tests.conftest import REPO_ROOT, shared_file

ICEYE_GRD = ("sar", "iceye", "ICEYE_GRD_54549_20210427T215124_hollow_10x10pixels_fake_0.tif")
ICEYE_SLC = ("sar", "iceye", "ICEYE_SLC_54549_20210427T215124_hollow_20x20pixels_fake_0.h5")
S1_S3 = ("sar", "sentinel1",
         "S1A_S3_SLC__1SDV_20210401T152855_20210401T152914_037258_04638E_6001.SAFE",
         "annotation", "s1a-s3-slc-vh-20210401t152855-20210401t152914-037258-04638e-001.xml")
HAND_MADE_TSX = REPO_ROOT / "tests" / "data" / "tsx_level1product_small.xml"

#: issue 3: every one of the 810 ICEYE GCPs within 0.01 line ...
ICEYE_LINE_TOL = 0.01
#: ... and within 0.1 px in the unit of the reference figure the issue quotes: PROVENANCE.md's
#: "-0.058..-0.002 GRD pixels" of an independent model is the slant-range residual divided by
#: RANGE_SPACING (0.5 m), not a ground-range pixel (measured below: the recipe gives
#: -0.0581..-0.0017 in that unit and -0.110..-0.003 in GRD px), so every GCP within 0.05 m of
#: slant range ...
ICEYE_RANGE_SPACING_M = 0.5
ICEYE_SLANT_TOL_M = 0.1 * ICEYE_RANGE_SPACING_M
#: ... which is 0.19 px of the 0.5 m ground-range grid (dR/dcol = 0.5 m x sin(incidence) =
#: 0.262-0.266 m/px). In GRD px the GCPs scatter -0.110..-0.003 (mean -0.048, STD 0.021): a
#: per-GCP ~1 cm displacement, within 2 deg of the ground-range direction, that no smooth term
#: follows (STD 0.0209 -> 0.0208 px after a cubic fit in row, col, height); 1 of the 810 GCPs
#: is beyond 0.1 GRD px (0.110), so every GCP is bounded at 0.12 GRD px
ICEYE_COL_MAX = 0.12
#: the model (Lagrange orbit) vs the independent recipe coded in the test: both solve the same
#: equations; 1e-4 line / 1e-3 GRD px leaves room only for solver tolerances (1e-6 / 1e-5)
ICEYE_RECIPE_ROW = 1e-4
ICEYE_RECIPE_COL = 1e-3
#: a model written and read back: row times are rounded to 1 ns (<= 1e-5 row at 1e-4 s)
TSX_ROUND_TRIP_ROW = 1e-4


@pytest.mark.realdata
@pytest.mark.parametrize("orbit_method", ["polyfit", "lagrange"])
def test_iceye_grd_reproduces_its_gcps(orbit_method):
    from saropt.io.iceye import read_iceye_geotiff

    model, meta = read_iceye_geotiff(shared_file(*ICEYE_GRD), orbit_method=orbit_method)
    g = meta["gcps"]
    assert g["row"].size == 810
    assert model.shape == (10779, 11748) and meta["raster_shape"] == (10, 10)
    row, col = model.project(g["lon"], g["lat"], g["height"])
    assert np.abs(row - g["row"]).max() < ICEYE_LINE_TOL
    # slant range of the ground point at its zero-Doppler time vs the GCP column's
    dslant = model.slant_range(col, row) - model.slant_range(g["col"], g["row"])
    assert np.abs(dslant).max() < ICEYE_SLANT_TOL_M
    assert np.abs(col - g["col"]).max() < ICEYE_COL_MAX


def _lagrange(times, values, t, k=8):
    """Plain k-point Lagrange interpolation of values (n, 3) at times t (m,)."""
    i0 = np.clip(np.searchsorted(times, t) - k // 2, 0, times.size - k)
    idx = i0[:, None] + np.arange(k)
    tn = times[idx]
    w = np.ones(idx.shape)
    for j in range(k):
        for m in range(k):
            if m != j:
                w[:, j] *= (t - tn[:, m]) / (tn[:, j] - tn[:, m])
    return np.einsum("mj,mjc->mc", w, values[idx])


@pytest.mark.realdata
def test_iceye_grd_equals_independent_recipe():
    """PROVENANCE.md's recipe, coded from the GeoTIFF tags alone: 8-point Lagrange of the 81
    state vectors, zero Doppler, t = ZERODOPPLER_START_UTC + line * AZIMUTH_TIME_INTERVAL,
    slant range = GRSR polynomial at col * RANGE_SPACING. The model gives the same image
    coordinates, so the GCP scatter is in the GCPs, and the recipe's own residual in its
    unit (slant range / 0.5 m) is what PROVENANCE.md calls GRD pixels."""
    import rasterio

    from saropt.geodesy import geodetic_to_ecef
    from saropt.io.iceye import read_iceye_geotiff

    path = shared_file(*ICEYE_GRD)
    with rasterio.open(path) as ds:
        tags, (gcps, _) = ds.tags(), ds.gcps

    def nums(key):
        return np.array([float(v) for v in re.findall(r"[-+]?[\d.]+(?:e[-+]?\d+)?", tags[key])])

    def secs(key):
        return np.array([np.datetime64(s, "ns") for s in
                         re.findall(r"\d{4}-\d\d-\d\dT[\d:.]+", tags[key])])

    tsv = secs("STATE_VECTOR_TIME_UTC")
    epoch = tsv[0]
    times = (tsv - epoch) / np.timedelta64(1, "ns") * 1e-9
    pos = np.stack([nums(k) for k in ("POSX", "POSY", "POSZ")], -1)
    vel = np.stack([nums(k) for k in ("VELX", "VELY", "VELZ")], -1)
    t0 = (secs("ZERODOPPLER_START_UTC")[0] - epoch) / np.timedelta64(1, "ns") * 1e-9
    dt = float(tags["AZIMUTH_TIME_INTERVAL"])
    spacing = float(tags["RANGE_SPACING"])
    assert spacing == ICEYE_RANGE_SPACING_M
    grsr = np.polynomial.Polynomial(nums("GRSR_COEFFICIENTS"))
    lon, lat, h = (np.array([getattr(p, a) for p in gcps]) for a in "xyz")
    g_row, g_col = np.array([p.row for p in gcps]), np.array([p.col for p in gcps])
    tgt = np.stack(geodetic_to_ecef(lon, lat, h), -1)
    t = np.full(lon.shape, t0 + 0.5 * 10778 * dt)
    for _ in range(20):  # f(t) = V.(T - S) = 0, f' ~ -|V|^2
        s, v = _lagrange(times, pos, t), _lagrange(times, vel, t)
        t = t + np.einsum("mc,mc->m", v, tgt - s) / np.einsum("mc,mc->m", v, v)
    rng = np.linalg.norm(tgt - _lagrange(times, pos, t), axis=-1)
    row = (t - t0) / dt
    ground = g_col * spacing
    for _ in range(10):  # invert the GRSR polynomial
        ground = ground + (rng - grsr(ground)) / grsr.deriv()(ground)
    col = ground / spacing

    model, _ = read_iceye_geotiff(path, orbit_method="lagrange")
    m_row, m_col = model.project(lon, lat, h)
    assert np.abs(m_row - row).max() < ICEYE_RECIPE_ROW
    assert np.abs(m_col - col).max() < ICEYE_RECIPE_COL
    # the recipe's residuals in the units PROVENANCE.md reports (lines; slant m / 0.5 m)
    assert np.abs(row - g_row).max() < ICEYE_LINE_TOL
    assert np.abs(rng - grsr(g_col * spacing)).max() < ICEYE_SLANT_TOL_M


@pytest.mark.realdata
def test_iceye_slc_agrees_with_grd():
    """The SLC HDF5 (another product of the same pass) sees the GRD's GCPs in its image."""
    from saropt.io.iceye import read_iceye_geotiff, read_iceye_h5

    grd, meta = read_iceye_geotiff(shared_file(*ICEYE_GRD))
    slc, smeta = read_iceye_h5(shared_file(*ICEYE_SLC))
    assert smeta["product_level"] == "SLC" and slc.ground_range is None
    g = meta["gcps"]
    row, col = slc.project(g["lon"], g["lat"], g["height"])
    assert row.min() > -1 and row.max() < slc.rows and col.min() > -1 and col.max() < slc.cols
    # same orbit, same zero-Doppler times: azimuth times agree to 1e-5 s
    t_grd = grd.azimuth_time(grd.project(g["lon"], g["lat"], g["height"])[0])
    assert np.abs(slc.azimuth_time(row) - t_grd).max() < 1e-5


def tsx_model():
    return synthetic_model(11.57, 48.14, 520.0, off_nadir_deg=22.99, rows=1200, cols=900,
                           line_interval=1.2e-4, range_pixel_spacing_m=1.0,
                           wavelength_m=SPEED_OF_LIGHT / 9.65e9, height_range=(300., 1800.))


def test_tsx_write_read_round_trip(tmp_path):
    model = tsx_model()
    path = tmp_path / "sar.xml"
    write_tsx_annotation(path, model, {"mission": "TDX-1", "scene_average_height_m": 520.0})
    back, meta = read_tsx_annotation(path)
    assert meta["mission"] == "TDX-1" and meta["scene_average_height_m"] == 520.0
    assert back.shape == model.shape and back.look_side == "right"
    assert back.height_range == model.height_range
    rng = np.random.default_rng(0)
    row, col = rng.uniform(0, 1199, 50), rng.uniform(0, 899, 50)
    lon, lat = model.localize(row, col, 700.0)
    r2, c2 = back.project(lon, lat, 700.0)
    assert np.abs(r2 - row).max() < TSX_ROUND_TRIP_ROW
    assert np.abs(c2 - col).max() < COL_TOL
    # no temporary file left beside the output
    assert [p.name for p in tmp_path.iterdir()] == ["sar.xml"]


def test_tsx_hand_made_file():
    """A small hand-written annotation in the specification's layout (tests/data)."""
    model, meta = read_tsx_annotation(HAND_MADE_TSX)
    assert model.shape == (100, 200)
    assert model.look_side == "left"
    assert meta["imaging_mode"] == "SL" and meta["polarisation"] == "VV"
    assert model.near_range_m == pytest.approx(0.5 * SPEED_OF_LIGHT * 3.9e-3)
    assert model.range_pixel_spacing_m == pytest.approx(0.5 * SPEED_OF_LIGHT * 6.0e-9)
    assert model.line_interval == pytest.approx(1.5e-4)
    assert model.wavelength_m == pytest.approx(SPEED_OF_LIGHT / 9.65e9)
    assert model.orbit.times.size == 10
    lon, lat = model.localize(50.0, 100.0, 500.0)
    assert model.project(lon, lat, 500.0)[1] == pytest.approx(100.0, abs=COL_TOL)


def _mutated(tmp_path, pattern, repl):
    text = HAND_MADE_TSX.read_text()
    new = re.sub(pattern, repl, text, count=1, flags=re.DOTALL)
    assert new != text
    path = tmp_path / "bad.xml"
    path.write_text(new)
    return path


@pytest.mark.parametrize("pattern, repl, element", [
    (r"<numberOfRows>.*?</numberOfRows>", "", ("level1Product/productInfo/imageDataInfo/"
     "imageRaster/numberOfRows")),
    (r"<firstPixel>.*?</firstPixel>", "<firstPixel>abc</firstPixel>",
     "level1Product/productInfo/sceneInfo/rangeTime/firstPixel"),
    (r"<lookDirection>.*?</lookDirection>", "<lookDirection>UP</lookDirection>",
     "level1Product/productInfo/acquisitionInfo/lookDirection"),
    (r"<posY>.*?</posY>", "<posY></posY>", "level1Product/platform/orbit/stateVec[0]/posY"),
    (r"<timeUTC>2015", "<timeUTC>yesterday", "level1Product/productInfo/sceneInfo/start/timeUTC"),
    (r"<centerFrequency>.*?</centerFrequency>", "<centerFrequency>-1</centerFrequency>",
     "level1Product/instrument/radarParameters/centerFrequency"),
    (r'<rowSpacing units="s">', '<rowSpacing units="m">',
     "level1Product/productInfo/imageDataInfo/imageRaster/rowSpacing"),
])
def test_tsx_bad_element_names_its_path(tmp_path, pattern, repl, element):
    path = _mutated(tmp_path, pattern, repl)
    with pytest.raises(ProductFormatError) as err:
        read_tsx_annotation(path)
    assert err.value.field == element
    assert str(path) in str(err.value)


def test_tsx_scene_outside_orbit(tmp_path):
    path = _mutated(tmp_path, r"(<start>\s*<timeUTC>)2015-06-01T05:00:00",
                    r"\g<1>2015-06-01T06:00:00")
    with pytest.raises(ProductFormatError, match="outside the orbit"):
        read_tsx_annotation(path)


def test_tsx_too_few_state_vectors(tmp_path):
    text = HAND_MADE_TSX.read_text()
    vecs = re.findall(r"<stateVec.*?</stateVec>\s*", text, flags=re.DOTALL)
    for v in vecs[7:]:
        text = text.replace(v, "")
    path = tmp_path / "few.xml"
    path.write_text(text)
    with pytest.raises(ProductFormatError, match="needs at least 8") as err:
        read_tsx_annotation(path)
    assert err.value.field == "level1Product/platform/orbit/stateVec"


def test_not_xml_and_wrong_root(tmp_path):
    bad = tmp_path / "x.xml"
    bad.write_text("<level1Product><unclosed></level1Product>")
    with pytest.raises(ProductFormatError, match="not well-formed"):
        read_tsx_annotation(bad)
    bad.write_text("<product/>")
    with pytest.raises(ProductFormatError, match="expected <level1Product>"):
        read_tsx_annotation(bad)


@pytest.mark.realdata
def test_sentinel1_bad_elements(tmp_path):
    from saropt.io.sentinel1 import read_s1_annotation

    text = shared_file(*S1_S3).read_text()
    path = tmp_path / "s1.xml"
    path.write_text(text.replace("<azimuthTimeInterval>", "<azimuthTimeIntervalX>", 1)
                    .replace("</azimuthTimeInterval>", "</azimuthTimeIntervalX>", 1))
    with pytest.raises(ProductFormatError) as err:
        read_s1_annotation(path)
    assert err.value.field == "product/imageAnnotation/imageInformation/azimuthTimeInterval"
    path.write_text(re.sub(r"(<orbit>\s*<time>)[^<]*", r"\g<1>garbage", text, count=1))
    with pytest.raises(ProductFormatError) as err:
        read_s1_annotation(path)
    assert err.value.field == "product/generalAnnotation/orbitList/orbit[0]/time"


@pytest.mark.realdata
def test_iceye_missing_field(tmp_path):
    import rasterio

    from saropt.io.iceye import read_iceye_geotiff

    src = shared_file(*ICEYE_GRD)
    dst = tmp_path / "iceye.tif"
    with rasterio.open(src) as ds:
        profile, data, tags = ds.profile, ds.read(), ds.tags()
    tags.pop("GRSR_COEFFICIENTS")
    with rasterio.open(dst, "w", **profile) as out:
        out.write(data)
        out.update_tags(**tags)
    with pytest.raises(ProductFormatError) as err:
        read_iceye_geotiff(dst)
    assert err.value.field == "GRSR_COEFFICIENTS"


@pytest.mark.realdata
def test_tsx_writer_refuses_ground_range_models(tmp_path):
    from saropt.errors import InputError
    from saropt.io.iceye import read_iceye_geotiff

    grd, _ = read_iceye_geotiff(shared_file(*ICEYE_GRD))
    with pytest.raises(InputError, match="slant-range"):
        write_tsx_annotation(tmp_path / "x.xml", grd)
    assert not (tmp_path / "x.xml").exists()
