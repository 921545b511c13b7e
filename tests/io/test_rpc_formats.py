"""Layer 1, RPC file formats: every vendor format read, GDAL parity, writers, bad input."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pytest

from tests.conftest import shared_file
from saropt.errors import RPCFormatError
from saropt.io.raster import read_raster, write_raster
from saropt.io.rpc_formats import read_rpc, write_geotiff_rpc, write_rpb, write_rpc_json
from saropt.sensors.rpc import RPCModel

#: DIMAP XML vs OSSIM .geom of the same Pleiades scene [px] (issue 2)
DIMAP_VS_GEOM_PX = 1e-3
#: GDAL's reading of a written RPC vs ours [px]: RPB text carries 16 significant digits,
#: GDAL's metadata strings 15; either moves a projection by ~1e-11 px
WRITTEN_TOL_PX = 1e-7

DIMAP = "rpc/RPC_PHR1B_P_201308051042194_SEN_690908101-001.XML"
GEOM = "stereo/ventoux/left_image.geom"


def _f(name: str):
    return shared_file(*name.split("/"))


def _grid_project(a: RPCModel, b: RPCModel, n: int = 15):
    lo0, lo1, la0, la1, h0, h1 = a.validity_box(margin=0.0)
    g = np.meshgrid(np.linspace(lo0, lo1, n), np.linspace(la0, la1, n), np.linspace(h0, h1, 5))
    ra, ca = a.project(*g, check_validity=False)
    rb, cb = b.project(*g, check_validity=False)
    return max(np.abs(ra - rb).max(), np.abs(ca - cb).max())


def _gdal_sidecar(path, tmp_path, sidecar: str) -> RPCModel:
    """Let GDAL itself parse an RPC sidecar file next to a dummy image."""
    import rasterio

    img = tmp_path / "img.tif"
    write_raster(img, np.zeros((2, 2), np.uint8))
    shutil.copyfile(path, tmp_path / sidecar)
    with rasterio.open(img) as src:
        md = src.tags(ns="RPC")
    assert md, f"GDAL read no RPC from {sidecar}"
    return RPCModel.from_gdal(md)


# --------------------------------------------------------------------------- reading
@pytest.mark.parametrize(
    "name, values",
    [  # a few values read off each file by eye (PROVENANCE.md / the file text)
        ("rpc/md_dg.RPB", {"line_off": 812, "samp_off": 850, "lat_off": 41.8791, "height_scale": 501}),
        ("rpc/rpc_WV2.xml", {"line_off": 10108, "samp_off": 14104, "lon_off": -0.3248}),
        ("rpc/rpc_IKONOS.txt", {"line_off": 5124, "lat_off": -34.903, "height_off": 28}),
        ("rpc/rpc_PLANET_L1B.txt", {"lat_scale": -0.0234, "height_scale": 2511}),
        ("rpc/20191015_073816_ssc1d3_0011_basic_l1a_panchromatic_dn_RPC.TXT", {"lat_scale": 1.0, "line_off": 539.48675}),
        ("rpc/wv3_20.NTF", {"lat_off": -34.5043, "lon_off": -58.6024}),
        # DIMAP: one-based 21110.5 / 19208.5 in the file, zero-based here
        (DIMAP, {"line_off": 21109.5, "samp_off": 19207.5, "height_off": 1075}),
        ("rpc/RPC_P1BP--2017092838284574CP.XML", {"line_off": 11469.5, "samp_off": 19999.5}),
        ("rpc/rpc_SPOT6.xml", {"line_off": 12387.5, "lon_off": -72.26895693}),
        (GEOM, {"line_off": 21109.5, "lat_off": 44.1371659937345, "height_scale": 885}),
        ("rpc/JAX_068_001_RGB.json", {"line_off": 405.51806724276, "lon_scale": 0.002165237162}),
        ("triangulation/vissat/000_20141005160138.json", {"line_off": 9614, "samp_off": -5237}),
    ],
)
def test_known_values(name, values):
    m = read_rpc(_f(name))
    for attr, v in values.items():
        assert getattr(m, attr) == pytest.approx(v, rel=1e-12, abs=1e-12), attr


@pytest.mark.parametrize(
    "name, shape",
    [
        ("rpc/rpc_WV2.xml", (20289, 28244)),  # IMD NUMROWS / NUMCOLUMNS
        ("rpc/wv3_20.NTF", (500, 500)),  # raster size
        (GEOM, (41801, 39182)),  # number_lines / number_samples
        ("rpc/JAX_068_001_RGB.json", (815, 746)),  # SatNeRF height / width
        ("rpc/md_dg.RPB", (1625, 1701)),  # no size in the file: 2 * OFF + 1
    ],
)
def test_shape(name, shape):
    assert read_rpc(_f(name)).shape == shape


def test_satnerf_height_range():
    assert read_rpc(_f("rpc/JAX_068_001_RGB.json")).height_range == (-27.0, 30.0)


def test_vissat_json_has_no_misleading_shape():
    # its height / width are the full image's, its RPC is shifted to a crop (colOff < 0)
    assert read_rpc(_f("triangulation/vissat/000_20141005160138.json")).shape is None


@pytest.mark.parametrize(
    "name, sidecar",
    [
        ("rpc/md_dg.RPB", "img.RPB"),
        ("rpc/rpc_WV1.xml", "img.XML"),
        ("rpc/rpc_WV2.xml", "img.XML"),
        ("rpc/rpc_IKONOS.txt", "img_RPC.TXT"),
        ("rpc/rpc_PLANET_L1A.txt", "img_RPC.TXT"),
        ("rpc/20191015_073816_ssc1d3_0011_basic_l1a_panchromatic_dn_RPC.TXT", "img_RPC.TXT"),
    ],
)
def test_parsing_matches_gdal(name, sidecar, tmp_path):
    ours = read_rpc(_f(name)).to_gdal()
    gdal = _gdal_sidecar(_f(name), tmp_path, sidecar).to_gdal()
    for key in ours.keys() & gdal.keys():
        assert np.array_equal(ours[key], gdal[key]), key


def test_dimap_vs_geom_same_scene():
    """One-based DIMAP offsets converted: the .geom (zero-based) projects identically."""
    err = _grid_project(read_rpc(_f(DIMAP)), read_rpc(_f(GEOM)))
    assert err < DIMAP_VS_GEOM_PX
    # and the one-pixel origin matters: without the conversion it is 1 px off
    from saropt.io.rpc_readers import read_rpc_dict

    d, _ = read_rpc_dict(_f(DIMAP))
    raw = RPCModel.from_gdal({**d, "LINE_OFF": d["LINE_OFF"] + 1, "SAMP_OFF": d["SAMP_OFF"] + 1})
    assert _grid_project(raw, read_rpc(_f(GEOM))) == pytest.approx(1.0, abs=1e-6)


def test_geom_polynomial_format_a_reordered(tmp_path):
    """An RPC00A .geom (PLH 8th) reads as the same model as its RPC00B twin."""
    from saropt.io.rpc_readers import RPC00A_TO_B

    text = _f(GEOM).read_text()
    b = read_rpc(_f(GEOM))
    lines = [ln for ln in text.splitlines() if "_coeff_" not in ln and "polynomial_format" not in ln]
    for key, coeffs in (("line_num", b.line_num), ("line_den", b.line_den),
                        ("samp_num", b.samp_num), ("samp_den", b.samp_den)):  # fmt: skip
        a = np.empty(20)
        a[list(RPC00A_TO_B)] = coeffs  # B term i is A term RPC00A_TO_B[i]
        lines += [f"{key}_coeff_{i:02d}:  {float(v)!r}" for i, v in enumerate(a)]
    lines.append("polynomial_format:  A")
    (tmp_path / "a.geom").write_text("\n".join(lines) + "\n")
    assert _grid_project(read_rpc(tmp_path / "a.geom"), b) < 1e-9


def test_gdal_key_json_top_level_and_nested(tmp_path):
    m = read_rpc(_f("rpc/md_dg.RPB"))
    (tmp_path / "flat.json").write_text(json.dumps(m.to_gdal_metadata()))  # strings
    (tmp_path / "nested.json").write_text(json.dumps({"rpc": m.to_gdal()}))
    for p in ("flat.json", "nested.json"):
        assert _grid_project(read_rpc(tmp_path / p), m) == 0.0


# --------------------------------------------------------------------------- writers
def test_json_writer_round_trip(tmp_path):
    m = read_rpc(_f("rpc/rpc_WV2.xml"))
    write_rpc_json(tmp_path / "x.rpc.json", m)
    back = read_rpc(tmp_path / "x.rpc.json")
    assert back.to_gdal() == {**m.to_gdal(), "MIN_HEIGHT": m.height_range[0], "MAX_HEIGHT": m.height_range[1]}
    assert back.shape == m.shape and back.height_range == m.height_range


def test_rpb_writer_read_by_gdal_and_us(tmp_path):
    m = read_rpc(_f("rpc/RPC_P1BP--2017092838284574CP.XML"))
    write_rpb(tmp_path / "w.RPB", m)
    assert _grid_project(read_rpc(tmp_path / "w.RPB"), m) < WRITTEN_TOL_PX
    side = tmp_path / "side"
    side.mkdir()
    g = _gdal_sidecar(tmp_path / "w.RPB", side, "img.RPB")
    assert _grid_project(g, m) < WRITTEN_TOL_PX


def test_geotiff_rpc_written_and_replaced(tmp_path):
    import rasterio
    from rasterio.transform import RPCTransformer

    m = read_rpc(_f("rpc/rpc_IKONOS.txt"))
    write_raster(tmp_path / "img.tif", np.ones((8, 9), np.uint16), rpc=m)
    with rasterio.open(tmp_path / "img.tif") as src:  # GDAL reads it back...
        g = RPCModel.from_gdal(src.tags(ns="RPC"))
        with RPCTransformer(src.rpcs) as t:  # ... and can transform with it
            r, c = t.rowcol(m.lon_off, m.lat_off, zs=m.height_off, op=lambda x: x)
    # GDAL formats the tag's doubles with 15 significant digits: 1e-11 px here
    assert _grid_project(g, m) < WRITTEN_TOL_PX
    r0, c0 = m.project(m.lon_off, m.lat_off, m.height_off)
    assert abs(r - 0.5 - r0) < 1e-6 and abs(c - 0.5 - c0) < 1e-6
    shifted = m.shifted(3.0, -2.0)
    write_geotiff_rpc(tmp_path / "img.tif", shifted)
    arr, meta = read_raster(tmp_path / "img.tif")
    assert meta["rpc"].line_off == m.line_off + 3.0 and meta["rpc"].samp_off == m.samp_off - 2.0
    assert (arr == 1).all() and meta["rpc"].shape == (8, 9)


# --------------------------------------------------------------------------- bad input
def _assert_names(exc, path, field=None):
    assert str(path) in str(exc.value)
    if field is not None:
        assert exc.value.field == field and field in str(exc.value)


def test_bad_rpb(tmp_path):
    text = _f("rpc/md_dg.RPB").read_text()
    cases = {
        "truncated.RPB": (text[: len(text) // 2], "END_GROUP"),
        "missing.RPB": (text.replace("\tsampScale = 1152;\n", ""), "sampScale"),
        "nonnum.RPB": (text.replace("latOffset =   41.8791", "latOffset = 41.8x91"), "LAT_OFF"),
        "zero.RPB": (text.replace("heightScale = 501", "heightScale = 0"), "HEIGHT_SCALE"),
        "count.RPB": (text.replace("\t\t\t+4.696998E-05,\n", "", 1), "LINE_DEN_COEFF"),
        "empty.RPB": ("", "BEGIN_GROUP"),
    }
    for name, (content, field) in cases.items():
        (tmp_path / name).write_text(content)
        with pytest.raises(RPCFormatError) as exc:
            read_rpc(tmp_path / name)
        _assert_names(exc, tmp_path / name, field)


def test_bad_rpc_txt(tmp_path):
    text = _f("rpc/rpc_IKONOS.txt").read_text()
    cases = {
        "missing_RPC.TXT": (text.replace("LAT_SCALE: +00.06610000 degrees\n", ""), "LAT_SCALE"),
        "coef_RPC.TXT": ("\n".join(ln for ln in text.splitlines() if not ln.startswith("SAMP_DEN_COEFF_20")),
                         "SAMP_DEN_COEFF_20"),
        "extra_RPC.TXT": (text + "LINE_NUM_COEFF_21: 0.0\n", "LINE_NUM_COEFF_21"),
        "zero_RPC.TXT": (text.replace("SAMP_SCALE: +006334.00", "SAMP_SCALE: 0"), "SAMP_SCALE"),
        "nonnum_RPC.TXT": (text.replace("HEIGHT_OFF: +0028.000", "HEIGHT_OFF: n/a"), "HEIGHT_OFF"),
        "malformed_RPC.TXT": (text + "garbage line without separator\n", None),
    }
    for name, (content, field) in cases.items():
        (tmp_path / name).write_text(content)
        with pytest.raises(RPCFormatError) as exc:
            read_rpc(tmp_path / name)
        _assert_names(exc, tmp_path / name, field)


def test_bad_xml(tmp_path):
    dg = _f("rpc/rpc_WV2.xml").read_text()
    dimap = _f(DIMAP).read_text()
    cases = {
        "trunc_dg.xml": (dg[: len(dg) // 2], None),
        "missing_dg.xml": (dg.replace("<LATSCALE>4.570000000000000e-02</LATSCALE>", ""), "LATSCALE"),
        "trunc_dimap.xml": (dimap[:-200], None),
        "missing_dimap.xml": (dimap.replace("<HEIGHT_SCALE>885</HEIGHT_SCALE>", ""), "HEIGHT_SCALE"),
        # a coefficient lost from the Inverse_Model (the one used; Direct_Model is ignored)
        "coef_dimap.xml": (re.sub(r"(<Inverse_Model>.*?)<LINE_DEN_COEFF_20>[^<]*</LINE_DEN_COEFF_20>",
                                  r"\1", dimap, flags=re.S), "LINE_DEN_COEFF_20"),  # fmt: skip
        "other.xml": ("<root><a>1</a></root>", None),
    }
    for name, (content, field) in cases.items():
        (tmp_path / name).write_text(content)
        with pytest.raises(RPCFormatError) as exc:
            read_rpc(tmp_path / name)
        _assert_names(exc, tmp_path / name, field)


def test_bad_json_and_geom(tmp_path):
    good = json.loads(_f("rpc/JAX_068_001_RGB.json").read_text())
    bad = json.loads(json.dumps(good))
    bad["rpc"]["row_num"] = bad["rpc"]["row_num"][:19]
    (tmp_path / "count.json").write_text(json.dumps(bad))
    with pytest.raises(RPCFormatError) as exc:
        read_rpc(tmp_path / "count.json")
    _assert_names(exc, tmp_path / "count.json", "LINE_NUM_COEFF")
    (tmp_path / "trunc.json").write_text(json.dumps(good)[:500])
    with pytest.raises(RPCFormatError, match="malformed or truncated JSON") as exc:
        read_rpc(tmp_path / "trunc.json")
    _assert_names(exc, tmp_path / "trunc.json")
    (tmp_path / "unknown.json").write_text(json.dumps({"foo": 1}))
    with pytest.raises(RPCFormatError, match="known RPC layout"):
        read_rpc(tmp_path / "unknown.json")
    geom = _f(GEOM).read_text().replace("samp_num_coeff_07:", "samp_num_coeff_7x:")
    (tmp_path / "bad.geom").write_text(geom)
    with pytest.raises(RPCFormatError) as exc:
        read_rpc(tmp_path / "bad.geom")
    _assert_names(exc, tmp_path / "bad.geom", "samp_num_coeff_07")


def test_missing_file_and_raster_without_rpc(tmp_path):
    with pytest.raises(RPCFormatError, match="not found"):
        read_rpc(tmp_path / "nope.RPB")
    write_raster(tmp_path / "plain.tif", np.zeros((4, 4), np.uint8))
    with pytest.raises(RPCFormatError, match="no RPC metadata") as exc:
        read_rpc(tmp_path / "plain.tif")
    _assert_names(exc, tmp_path / "plain.tif")
