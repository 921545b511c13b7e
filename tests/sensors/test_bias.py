"""Layer 1, image-space bias (paper Eq. 33) on an RPC: apply, invert, compose, export."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import shared_file
from saropt.sensors.bias import AFFINE_EXPORT_MAX_ERR_PX, BiasCorrectedModel, ImageBias
from saropt.sensors.rpc import N_TERMS, RPCModel
from saropt.io.rpc_readers import read_rpc

#: a shift export only moves LINE_OFF / SAMP_OFF: equal up to float rounding [px]
SHIFT_EXPORT_PX = 1e-9
#: the size of the cross terms (m2, n1) the affine export cost is measured for [-]
CROSS_TERM = 1e-4

#: real RPCs whose affine export is measured (all with a known image size)
EXPORT_FILES = [
    "rpc/rpc_WV1.xml", "rpc/rpc_WV2.xml", "rpc/rpc_WV3.xml", "rpc/md_dg.RPB",
    "rpc/rpc_IKONOS.txt", "rpc/rpc_PLANET_L1A.txt", "rpc/rpc_PLEIADES.xml", "rpc/rpc_SPOT6.xml",
    "rpc/RPC_P1BP--2017092838284574CP.XML", "stereo/ventoux/left_image.geom",
    "rpc/20191015_073816_ssc1d3_0011_basic_l1a_panchromatic_dn_RPC.TXT", "rpc/wv3_20.NTF",
]  # fmt: skip


def _rpc(same_den: bool = False) -> RPCModel:
    ln = [0.0] * N_TERMS
    ln[2], ln[3], ln[8] = -1.0, 0.01, 0.002
    sn = [0.0] * N_TERMS
    sn[1], sn[3], sn[4] = 1.0, 0.02, 0.001
    dl = [1.0, 1e-3, -2e-3] + [0.0] * (N_TERMS - 3)
    ds = dl if same_den else [1.0, -1e-3, 5e-4] + [0.0] * (N_TERMS - 3)
    return RPCModel.from_gdal(dict(
        LINE_OFF=500, SAMP_OFF=400, LAT_OFF=48.1, LONG_OFF=11.5, HEIGHT_OFF=500,
        LINE_SCALE=500, SAMP_SCALE=400, LAT_SCALE=0.05, LONG_SCALE=0.06, HEIGHT_SCALE=500,
        LINE_NUM_COEFF=ln, LINE_DEN_COEFF=dl, SAMP_NUM_COEFF=sn, SAMP_DEN_COEFF=ds,
    ))  # fmt: skip


def test_eq33_which_is_x():
    """x is the column, y the row: dcol = m0 + m1 col + m2 row, drow = n0 + n1 col + n2 row."""
    b = ImageBias.affine(m0=1.0, m1=0.01, m2=0.002, n0=-2.0, n1=0.003, n2=0.04)
    row, col = 100.0, 50.0
    r2, c2 = b.apply(row, col)
    assert c2 == pytest.approx(50.0 + (1.0 + 0.01 * 50.0 + 0.002 * 100.0))
    assert r2 == pytest.approx(100.0 + (-2.0 + 0.003 * 50.0 + 0.04 * 100.0))
    s = ImageBias.shift(drow=2.0, dcol=-3.0)
    assert s.apply(10.0, 20.0) == (12.0, 17.0) and s.is_shift and not b.is_shift
    assert np.array_equal(ImageBias.from_vector(b.as_vector()).as_vector(), b.as_vector())
    assert ImageBias.from_vector([2.0, -3.0]) == s


@settings(max_examples=80, deadline=None)
@given(
    st.lists(st.floats(-50, 50), min_size=2, max_size=2),
    st.lists(st.floats(-1e-2, 1e-2), min_size=4, max_size=4),
    st.lists(st.floats(-1e-2, 1e-2), min_size=4, max_size=4),
    st.floats(0, 40000), st.floats(0, 40000),
)
def test_invert_and_compose(shift, lin1, lin2, row, col):
    a = ImageBias.affine(shift[0], lin1[0], lin1[1], shift[1], lin1[2], lin1[3])
    b = ImageBias.affine(-shift[1], lin2[0], lin2[1], 0.5, lin2[2], lin2[3])
    r, c = a.apply(row, col)
    r0, c0 = a.invert(r, c)
    assert abs(r0 - row) < 1e-7 and abs(c0 - col) < 1e-7
    ab = a.compose(then=b)
    assert np.allclose(ab.apply(row, col), b.apply(*a.apply(row, col)), rtol=0, atol=1e-7)


def test_bias_corrected_model_project_localize_and_nesting():
    base = _rpc()
    b1 = ImageBias.affine(1.5, 2e-4, -1e-4, -0.7, 3e-4, 1e-4)
    b2 = ImageBias.shift(0.25, -0.5)
    m = BiasCorrectedModel(base, b1)
    lon, lat, h = np.array([11.49, 11.53]), np.array([48.08, 48.12]), np.array([100.0, 900.0])
    r, c = m.project(lon, lat, h)
    assert np.allclose((r, c), b1.apply(*base.project(lon, lat, h)), rtol=0, atol=0)
    lo, la = m.localize(r, c, h)
    assert np.allclose(lo, lon, atol=1e-11) and np.allclose(la, lat, atol=1e-11)
    nested = BiasCorrectedModel(m, b2)  # flattens: one base, one composed bias
    assert nested.base is base
    assert np.allclose(nested.project(lon, lat, h), b2.apply(r, c), rtol=0, atol=1e-9)
    assert np.allclose(m.compose(b2).project(lon, lat, h), nested.project(lon, lat, h), rtol=0, atol=0)
    assert m.shape == base.shape and m.height_range == base.height_range
    # keyword arguments reach the base
    with pytest.raises(ValueError):
        m.project(11.5, 50.0, 0.0)
    m.project(11.5, 50.0, 0.0, check_validity=False)


def test_shift_export_is_exact():
    base = _rpc()
    m = BiasCorrectedModel(base, ImageBias.shift(12.25, -7.5))
    e = m.to_rpc()
    assert e.line_off == base.line_off + 12.25 and e.samp_off == base.samp_off - 7.5
    assert np.array_equal(e.line_num, base.line_num)
    lo0, lo1, la0, la1, h0, h1 = base.validity_box(0.0)
    g = np.meshgrid(np.linspace(lo0, lo1, 9), np.linspace(la0, la1, 9), np.linspace(h0, h1, 3))
    assert np.abs(np.subtract(m.project(*g), e.project(*g))).max() < SHIFT_EXPORT_PX


def test_affine_export_exact_with_equal_denominators():
    base = _rpc(same_den=True)
    m = BiasCorrectedModel(base, ImageBias.affine(2.0, 1e-3, -2e-3, -1.0, 3e-3, 1e-3))
    e = m.to_rpc()
    r, c, h = (a.ravel() for a in np.meshgrid(np.linspace(0, 1000, 11), np.linspace(0, 800, 11),
                                              np.linspace(0, 1000, 3)))  # fmt: skip
    lon, lat = base.localize(r, c, h)
    assert np.abs(np.subtract(m.project(lon, lat, h), e.project(lon, lat, h))).max() < 1e-8


def _offset_image_grid(m: RPCModel, n: int = 20, nh: int = 8):
    """Nodes between the export's 21 x 21 x 9 fitting nodes, over image x height range."""
    r = np.linspace(0, m.shape[0] - 1, 2 * n + 1)[1::2]
    c = np.linspace(0, m.shape[1] - 1, 2 * n + 1)[1::2]
    h = np.linspace(*m.height_range, 2 * nh + 1)[1::2]
    return (a.ravel() for a in np.meshgrid(r, c, h, indexing="ij"))


@pytest.mark.parametrize("name", EXPORT_FILES)
def test_affine_export_cost_on_real_rpcs(name):
    """The measured cost stated in BiasCorrectedModel.to_rpc (max 4.6e-5 px, WV1)."""
    base = read_rpc(shared_file(*name.split("/")))
    bias = ImageBias.affine(2.5, CROSS_TERM, -CROSS_TERM, -3.0, -CROSS_TERM, CROSS_TERM)
    m = BiasCorrectedModel(base, bias)
    e = m.to_rpc()
    row, col, h = _offset_image_grid(base)
    lon, lat = base.localize(row, col, h, check_validity=False)
    r1, c1 = m.project(lon, lat, h, check_validity=False)
    r2, c2 = e.project(lon, lat, h, check_validity=False)
    err = np.hypot(r1 - r2, c1 - c2).max()
    assert err < AFFINE_EXPORT_MAX_ERR_PX, f"{name}: {err:.3g} px"


def test_exported_rpc_usable_by_gdal(tmp_path):
    """The export is a plain RPC: GDAL's transformer reproduces the corrected model."""
    import shutil

    import rasterio
    from rasterio.transform import RPCTransformer

    from saropt.io.raster import write_raster
    from saropt.io.rpc_formats import write_rpb

    base = read_rpc(shared_file("rpc", "rpc_WV2.xml"))
    m = BiasCorrectedModel(base, ImageBias.affine(2.5, 1e-4, -1e-4, -3.0, -1e-4, 1e-4))
    write_rpb(tmp_path / "img.RPB", m)
    write_raster(tmp_path / "img.tif", np.zeros((2, 2), np.uint8))
    row, col, h = _offset_image_grid(base, n=5, nh=2)
    lon, lat = base.localize(row, col, h)
    with rasterio.open(tmp_path / "img.tif") as src, RPCTransformer(src.rpcs) as t:
        gr, gc = t.rowcol(lon, lat, zs=h, op=lambda x: x)
    r, c = m.project(lon, lat, h)
    assert np.hypot(np.asarray(gr) - 0.5 - r, np.asarray(gc) - 0.5 - c).max() < AFFINE_EXPORT_MAX_ERR_PX
    shutil.rmtree(tmp_path)


def test_to_rpc_needs_an_rpc_base():
    other = BiasCorrectedModel.__new__(BiasCorrectedModel)
    other.base, other.bias = object(), ImageBias.shift(1, 1)
    with pytest.raises(TypeError, match="RPCModel"):
        other.to_rpc()
