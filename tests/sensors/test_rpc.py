"""Layer 1, RPC model: projection against GDAL, round trips, validity box, named errors.

Real RPCs come from ../shared/data (skipped when absent); the synthetic cases run anywhere.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import SHARED_DATA, shared_file
from saropt.errors import LocalizationError, OutsideValidityError, RPCFormatError
from saropt.geodesy import geodetic_to_ecef
from saropt.sensors.rpc import N_TERMS, VALIDITY_MARGIN, RPCModel
from saropt.io.rpc_readers import read_rpc

#: projection agreement with GDAL's RPC transformer [px] (issue 2); both are closed-form
#: double-precision evaluations of the same rationals, so only rounding differs
GDAL_TOL_PX = 1e-6
#: GDAL's RPC transformer reports pixel corners: GDAL pixel = RPC col + 0.5
GDAL_HALF_PIXEL = 0.5
#: project(localize(q)) - q [px] (issue 2)
IMAGE_ROUND_TRIP_PX = 1e-4
#: localize(project(p)) - p on the ground [m] (issue 2)
GROUND_ROUND_TRIP_M = 1e-3

#: every RPC source in ../shared/data: (path parts, how GDAL can read it itself)
RPC_FILES = {
    "rpc/md_dg.RPB": "sidecar:img.RPB",
    "rpc/rpc_WV1.xml": "sidecar:img.XML",
    "rpc/rpc_WV2.xml": "sidecar:img.XML",
    "rpc/rpc_WV3.xml": "sidecar:img.XML",
    "rpc/rpc_IKONOS.txt": "sidecar:img_RPC.TXT",
    "rpc/rpc_PLANET_L1A.txt": "sidecar:img_RPC.TXT",
    "rpc/rpc_PLANET_L1B.txt": "sidecar:img_RPC.TXT",
    "rpc/20191015_073816_ssc1d3_0011_basic_l1a_panchromatic_dn_RPC.TXT": "sidecar:img_RPC.TXT",
    "rpc/wv3_20.NTF": "raster",
    "rpc/wv3_30.NTF": "raster",
    "rpc/rpc_PLEIADES.xml": "ours",
    "rpc/rpc_SPOT6.xml": "ours",
    "rpc/RPC_PHR1B_P_201308051042194_SEN_690908101-001.XML": "ours",
    "rpc/RPC_P1BP--2017092838284574CP.XML": "ours",
    "rpc/RPC_P1BP--2017092838319324CP.XML": "ours",
    "rpc/JAX_068_001_RGB.json": "ours",
    "stereo/ventoux/left_image.geom": "ours",
    "stereo/ventoux/right_image.geom": "ours",
    "triangulation/vissat/000_20141005160138.json": "ours",
    "stereo/s2p/input_pair/img_01.tif": "raster",
    "stereo/s2p/input_triplet/img_02.tif": "raster",
}
SKYSAT = "rpc/20191015_073816_ssc1d3_0011_basic_l1a_panchromatic_dn_RPC.TXT"


def _model(name: str) -> RPCModel:
    return read_rpc(shared_file(*name.split("/")))


def _gdal_rpc(name: str, model: RPCModel, tmp_path):
    """rasterio RPC as GDAL itself parses the file where it can, else from our keys."""
    import rasterio
    from rasterio.rpc import RPC

    how = RPC_FILES[name]
    path = shared_file(*name.split("/"))
    if how == "raster":
        with rasterio.open(path) as src:
            return src.rpcs
    if how.startswith("sidecar:"):
        from saropt.io.raster import write_raster

        img = tmp_path / "img.tif"
        write_raster(img, np.zeros((2, 2), np.uint8))
        shutil.copyfile(path, tmp_path / how.split(":", 1)[1])
        with rasterio.open(img) as src:
            assert src.rpcs is not None, f"GDAL did not read {name} as a sidecar"
            return src.rpcs
    return RPC.from_gdal(model.to_gdal_metadata())


def _ground_grid(m: RPCModel, n: int = 11, nh: int = 5):
    lo0, lo1, la0, la1, h0, h1 = m.validity_box(margin=0.0)
    g = np.meshgrid(np.linspace(lo0, lo1, n), np.linspace(la0, la1, n), np.linspace(h0, h1, nh),
                    indexing="ij")  # fmt: skip
    return [a.ravel() for a in g]


def _image_grid(m: RPCModel, n: int = 15, nh: int = 5):
    """Grid over the image (its shape, else the validity image box) x its height range."""
    if m.shape is not None:
        r0, r1, c0, c1 = 0.0, m.shape[0] - 1.0, 0.0, m.shape[1] - 1.0
    else:
        r0, r1, c0, c1 = m.image_box()
    g = np.meshgrid(np.linspace(r0, r1, n), np.linspace(c0, c1, n),
                    np.linspace(*m.height_range, nh), indexing="ij")  # fmt: skip
    return [a.ravel() for a in g]


# --------------------------------------------------------------------------- real RPCs
def test_every_shared_rpc_file_is_listed(shared_data):
    """A new file in ../shared/data/rpc must join the tests (aoi.geojson is an AOI)."""
    here = {f"rpc/{p.name}" for p in (shared_data / "rpc").iterdir() if p.name != "aoi.geojson"}
    assert here <= set(RPC_FILES), sorted(here - set(RPC_FILES))


@pytest.mark.parametrize("name", sorted(RPC_FILES))
def test_projection_matches_gdal(name, tmp_path):
    from rasterio.transform import RPCTransformer

    m = _model(name)
    lon, lat, h = _ground_grid(m)
    row, col = m.project(lon, lat, h)
    with RPCTransformer(_gdal_rpc(name, m, tmp_path)) as t:
        grow, gcol = t.rowcol(lon, lat, zs=h, op=lambda x: x)
    err = max(np.abs(np.asarray(grow) - GDAL_HALF_PIXEL - row).max(),
              np.abs(np.asarray(gcol) - GDAL_HALF_PIXEL - col).max())  # fmt: skip
    assert err < GDAL_TOL_PX, f"{name}: {err:.3g} px from GDAL"


@pytest.mark.parametrize("name", sorted(RPC_FILES))
def test_image_round_trip(name):
    m = _model(name)
    row, col, h = _image_grid(m)
    lon, lat = m.localize(row, col, h, check_validity=False)
    r2, c2 = m.project(lon, lat, h, check_validity=False)
    err = np.hypot(r2 - row, c2 - col).max()
    assert err < IMAGE_ROUND_TRIP_PX, f"{name}: {err:.3g} px"


def _footprint_grid(m: RPCModel, n: int = 21, nh: int = 5):
    """Ground grid over the image footprint (lon/lat box of the localized image border at
    every height of the range), kept where it projects inside the image."""
    row, col, h = _image_grid(m, n=5, nh=3)
    lon, lat = m.localize(row, col, h, check_validity=False)
    g = np.meshgrid(np.linspace(lon.min(), lon.max(), n), np.linspace(lat.min(), lat.max(), n),
                    np.linspace(*m.height_range, nh), indexing="ij")  # fmt: skip
    lon, lat, h = (a.ravel() for a in g)
    r, c = m.project(lon, lat, h, check_validity=False)
    rr, cc, _ = _image_grid(m, n=2, nh=1)
    inside = (r >= rr.min()) & (r <= rr.max()) & (c >= cc.min()) & (c <= cc.max())
    return lon[inside], lat[inside], h[inside], r[inside], c[inside]


@pytest.mark.parametrize("name", sorted(RPC_FILES))
def test_ground_round_trip(name):
    m = _model(name)
    lon, lat, h, row, col = _footprint_grid(m)
    assert lon.size > 200
    lon2, lat2 = m.localize(row, col, h, check_validity=False)
    d = np.sqrt(sum((a - b) ** 2 for a, b in zip(geodetic_to_ecef(lon, lat, h),
                                                   geodetic_to_ecef(lon2, lat2, h))))  # fmt: skip
    assert d.max() < GROUND_ROUND_TRIP_M, f"{name}: {d.max():.3g} m"


@pytest.mark.parametrize("name", sorted(RPC_FILES))
def test_whole_validity_box_converges_or_reports(name):
    """Over the whole nominal ground box (far beyond the image for SkySat's 1-degree
    scales) localization either converges or names the failing points: never garbage."""
    m = _model(name)
    lon, lat, h = _ground_grid(m, n=21)
    row, col = m.project(lon, lat, h)
    try:
        lon2, lat2 = m.localize(row, col, h, check_validity=False)
        ok = np.ones(lon.size, dtype=bool)
    except LocalizationError as exc:
        assert exc.indices.size < lon.size
        ok = np.ones(lon.size, dtype=bool)
        ok[exc.indices] = False
        lon2, lat2 = m.localize(row[ok], col[ok], h[ok], check_validity=False)
    r2, c2 = m.project(lon2, lat2, h[ok], check_validity=False)
    assert np.hypot(r2 - row[ok], c2 - col[ok]).max() < IMAGE_ROUND_TRIP_PX
    if name != SKYSAT:  # only SkySat's box reaches where its rationals stop being invertible
        assert ok.all()


def test_skysat_corners():
    """SkySat's RPC has 1-degree lat/lon scales and a 19 km height scale; localization
    at the image corners at every height of its range must converge. rpcm's iterative
    localization does not converge at (0, 0) at 70 m (its test_localization_break)."""
    m = _model(SKYSAT)
    assert m.lat_scale == 1.0 and m.lon_scale == 1.0
    for h in (70.0, 90.0):
        lon, lat = m.localize(0.0, 0.0, h)
        assert np.hypot(*(np.array(m.project(lon, lat, h)) - 0.0)) < IMAGE_ROUND_TRIP_PX
    rows, cols = m.shape
    r = np.array([0.0, 0.0, rows - 1.0, rows - 1.0, 0.0, -0.5])
    c = np.array([0.0, cols - 1.0, 0.0, cols - 1.0, 0.5, -0.5])
    for h in np.linspace(*m.height_range, 9):
        lon, lat = m.localize(r, c, h)
        r2, c2 = m.project(lon, lat, h)
        assert np.hypot(r2 - r, c2 - c).max() < IMAGE_ROUND_TRIP_PX


def test_numba_and_numpy_localization_agree():
    m = _model("rpc/rpc_WV2.xml")
    row, col, h = _image_grid(m, n=9)
    a = m.localize(row, col, h)
    b = m.localize(row, col, h, use_numba=False)
    assert np.allclose(a, b, rtol=0, atol=1e-11)


@settings(max_examples=60, deadline=None)
@given(
    name=st.sampled_from(["rpc/rpc_WV2.xml", "rpc/md_dg.RPB", "rpc/rpc_PLANET_L1B.txt",
                          "rpc/RPC_P1BP--2017092838284574CP.XML", SKYSAT]),
    u=st.floats(0.0, 1.0), v=st.floats(0.0, 1.0), w=st.floats(0.0, 1.0),
)  # fmt: skip
def test_round_trip_property(name, u, v, w):
    if not SHARED_DATA.is_dir():
        pytest.skip("no shared data")
    m = _model(name)
    row, col = u * (m.shape[0] - 1), v * (m.shape[1] - 1)
    h = m.height_range[0] + w * (m.height_range[1] - m.height_range[0])
    lon, lat = m.localize(row, col, h)
    r2, c2 = m.project(lon, lat, h)
    assert np.hypot(r2 - row, c2 - col) < IMAGE_ROUND_TRIP_PX


# --------------------------------------------------------------------------- synthetic
def _synthetic(**over) -> dict:
    """A plain affine-ish RPC: row = 500 + 500 * (-P + 0.01 H), col = 400 + 400 * (L + 0.02 H)."""
    ln = [0.0] * N_TERMS
    ln[2], ln[3] = -1.0, 0.01
    sn = [0.0] * N_TERMS
    sn[1], sn[3], sn[4] = 1.0, 0.02, 0.001
    den = [1.0] + [0.0] * (N_TERMS - 1)
    den2 = list(den)
    den2[1] = 1e-3
    d = dict(LINE_OFF=500, SAMP_OFF=400, LAT_OFF=48.1, LONG_OFF=11.5, HEIGHT_OFF=500,
             LINE_SCALE=500, SAMP_SCALE=400, LAT_SCALE=0.05, LONG_SCALE=0.06, HEIGHT_SCALE=500,
             LINE_NUM_COEFF=ln, LINE_DEN_COEFF=den, SAMP_NUM_COEFF=sn, SAMP_DEN_COEFF=den2)  # fmt: skip
    d.update(over)
    return d


def test_from_gdal_strings_lists_and_round_trip():
    d = _synthetic()
    a = RPCModel.from_gdal(d)
    assert a.shape == (1001, 801)  # 2 * OFF + 1
    assert a.height_range == (0.0, 1000.0)
    b = RPCModel.from_gdal(a.to_gdal_metadata())  # all strings
    c = RPCModel.from_gdal({k.lower(): v for k, v in a.to_gdal().items()})  # any case
    for m in (b, c):
        assert m.to_gdal() == {**a.to_gdal(), **{k: m.to_gdal()[k] for k in m.extra}}
    md = a.to_gdal_metadata()
    assert all(isinstance(v, str) for v in md.values())
    assert len(md["LINE_NUM_COEFF"].split()) == N_TERMS
    import json

    json.dumps(a.to_gdal())  # JSON-ready
    # GDAL-style strings with units, and a negative scale (Planet)
    e = RPCModel.from_gdal(_synthetic(LINE_OFF="+000500.00 pixels", LAT_SCALE="-0.05 degrees"))
    assert e.line_off == 500.0 and e.lat_scale == -0.05
    assert RPCModel.from_gdal(_synthetic(MIN_HEIGHT=10, MAX_HEIGHT=90)).height_range == (10.0, 90.0)


def test_scalars_and_arrays_agree():
    m = RPCModel.from_gdal(_synthetic())
    lon = np.array([[11.49, 11.5], [11.52, 11.47]])
    lat = np.array([[48.1, 48.11], [48.09, 48.12]])
    r, c = m.project(lon, lat, 250.0)
    assert r.shape == (2, 2)
    rs, cs = m.project(11.52, 48.09, 250.0)
    assert np.shape(rs) == () and rs == r[1, 0] and cs == c[1, 0]
    lo, la = m.localize(r, c, 250.0)
    assert lo.shape == (2, 2) and np.allclose(lo, lon, atol=1e-10) and np.allclose(la, lat, atol=1e-10)
    los, las = m.localize(float(r[0, 1]), float(c[0, 1]), 250.0)
    assert np.shape(los) == () and abs(los - lo[0, 1]) < 1e-12 and abs(las - la[0, 1]) < 1e-12


def test_nan_in_nan_out():
    m = RPCModel.from_gdal(_synthetic())
    r, c = m.project(11.5, np.array([48.1, np.nan]), 100.0)
    assert np.isfinite(r[0]) and np.isnan(r[1]) and np.isnan(c[1])
    for numba in (True, False):
        lo, la = m.localize(np.array([r[0], np.nan, r[0]]), np.array([c[0], c[0], c[0]]),
                            np.array([100.0, 100.0, np.nan]), use_numba=numba)  # fmt: skip
        assert lo[0] == pytest.approx(11.5, abs=1e-12)
        assert np.isnan(lo[1:]).all() and np.isnan(la[1:]).all()


def test_outside_validity_is_reported_not_extrapolated():
    m = RPCModel.from_gdal(_synthetic())
    lat = np.array([48.1, 48.1 + 0.05 * (1 + 2 * VALIDITY_MARGIN), 48.1])
    h = np.array([0.0, 0.0, 500 + 500 * (1 + 2 * VALIDITY_MARGIN)])
    with pytest.raises(OutsideValidityError) as exc:
        m.project(11.5, lat, h)
    assert exc.value.indices.tolist() == [1, 2]
    r, c = m.project(11.5, lat, h, check_validity=False)  # the caller knows
    assert np.all(np.isfinite(r))
    with pytest.raises(OutsideValidityError) as exc:
        m.localize([10.0, 5000.0], [10.0, 10.0], 0.0)
    assert exc.value.indices.tolist() == [1]
    # inside the margin is accepted
    m.project(11.5, 48.1 + 0.05 * (1 + 0.5 * VALIDITY_MARGIN), 0.0)


def test_localization_error_lists_failed_points():
    """row = LINE_OFF + LINE_SCALE * L^2 has no solution for rows above LINE_OFF."""
    ln = [0.0] * N_TERMS
    ln[7] = -1.0  # -L^2
    m = RPCModel.from_gdal(_synthetic(LINE_NUM_COEFF=ln))
    rows = np.array([400.0, 600.0, 300.0, 700.0])  # 600 and 700: no ground point
    with pytest.raises(LocalizationError) as exc:
        m.localize(rows, 400.0, 500.0, check_validity=False)
    assert exc.value.indices.tolist() == [1, 3]
    assert "did not converge for 2 of 4" in str(exc.value)


@pytest.mark.parametrize(
    "change, field",
    [
        ({"LINE_SCALE": 0}, "LINE_SCALE"),
        ({"HEIGHT_SCALE": "0.0"}, "HEIGHT_SCALE"),
        ({"LAT_OFF": "abc"}, "LAT_OFF"),
        ({"LINE_NUM_COEFF": [1.0] * 19}, "LINE_NUM_COEFF"),
        ({"SAMP_DEN_COEFF": " ".join(["1"] * 21)}, "SAMP_DEN_COEFF"),
        ({"SAMP_NUM_COEFF": ["1"] * 19 + ["x"]}, "SAMP_NUM_COEFF[19]"),
        ({"LINE_DEN_COEFF": [0.0] * 20}, "LINE_DEN_COEFF"),
        ({"LONG_OFF": float("nan")}, "LONG_OFF"),
        ({"LINE_OFF": None}, "LINE_OFF"),
    ],
)
def test_bad_dict_names_the_field(change, field):
    with pytest.raises(RPCFormatError) as exc:
        RPCModel.from_gdal(_synthetic(**change), path="some.json")
    assert exc.value.field == field
    assert "some.json" in str(exc.value) and field in str(exc.value)


def test_missing_key_names_it():
    d = _synthetic()
    del d["SAMP_SCALE"]
    with pytest.raises(RPCFormatError, match="SAMP_SCALE"):
        RPCModel.from_gdal(d)
