"""Layer 1, raster I/O: GeoTIFF written tiled / deflate / atomically, read back with RPC."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
from affine import Affine

from tests.conftest import shared_file
from saropt.errors import InputError
from saropt.io.raster import TILE_SIZE, read_raster, write_raster
from saropt.sensors.bias import BiasCorrectedModel, ImageBias
from saropt.sensors.rpc import RPCModel
from saropt.io.rpc_readers import read_rpc


def test_round_trip_georeferenced(tmp_path):
    rng = np.random.default_rng(13)
    a = rng.normal(size=(300, 520)).astype(np.float32)
    t = Affine(1.0, 0.0, 690000.0, 0.0, -1.0, 5340000.0)
    p = write_raster(tmp_path / "dsm.tif", a, crs=32632, transform=t, nodata=-9999.0,
                     tags={"AREA": "munich", "STEP_M": 1.0})  # fmt: skip
    b, meta = read_raster(p)
    assert np.array_equal(a, b) and b.dtype == np.float32
    assert meta["crs"].to_epsg() == 32632 and meta["transform"] == t
    assert meta["nodata"] == -9999.0 and meta["rpc"] is None
    assert meta["tags"]["AREA"] == "munich" and meta["tags"]["STEP_M"] == "1.0"
    assert meta["shape"] == (300, 520) and meta["count"] == 1
    with rasterio.open(p) as src:
        prof = src.profile
    assert prof["tiled"] and prof["blockxsize"] == TILE_SIZE and prof["compress"] == "deflate"
    # a GDAL 6-tuple transform is accepted too
    write_raster(tmp_path / "g.tif", a, transform=t.to_gdal())
    assert read_raster(tmp_path / "g.tif")[1]["transform"] == t


def test_multiband_dtype_and_bool(tmp_path):
    a = np.arange(2 * 5 * 7, dtype=np.int32).reshape(2, 5, 7)
    write_raster(tmp_path / "m.tif", a, dtype="uint16")
    b, meta = read_raster(tmp_path / "m.tif", band=None)
    assert b.shape == (2, 5, 7) and b.dtype == np.uint16 and np.array_equal(a, b)
    assert np.array_equal(read_raster(tmp_path / "m.tif", band=2)[0], a[1])
    write_raster(tmp_path / "v.tif", np.eye(4, dtype=bool))
    v, _ = read_raster(tmp_path / "v.tif")
    assert v.dtype == np.uint8 and np.array_equal(v, np.eye(4))


def test_rpc_written_in_gdal_metadata(tmp_path):
    m = read_rpc(shared_file("rpc", "rpc_WV2.xml"))
    write_raster(tmp_path / "opt.tif", np.zeros((64, 80), np.uint16), rpc=m)
    _, meta = read_raster(tmp_path / "opt.tif")
    r = meta["rpc"]
    assert isinstance(r, RPCModel) and r.shape == (64, 80)  # the raster's own size
    for k in ("line_num", "line_den", "samp_num", "samp_den"):
        assert np.allclose(getattr(r, k), getattr(m, k), rtol=1e-14, atol=0)
    with rasterio.open(tmp_path / "opt.tif") as src:
        assert src.rpcs is not None and src.rpcs.line_off == m.line_off
    # a bias-corrected model is exported first
    bm = BiasCorrectedModel(m, ImageBias.shift(5.0, -4.0))
    write_raster(tmp_path / "adj.tif", np.zeros((4, 4), np.uint8), rpc=bm)
    assert read_raster(tmp_path / "adj.tif")[1]["rpc"].line_off == m.line_off + 5.0


def test_reads_nitf_rpc():
    a, meta = read_raster(shared_file("rpc", "wv3_20.NTF"))
    assert a.shape == (500, 500) and meta["rpc"].lat_off == pytest.approx(-34.5043)


def test_atomic_failure_leaves_nothing(tmp_path):
    dest = tmp_path / "x.tif"
    write_raster(dest, np.ones((3, 3), np.uint8))
    with pytest.raises(InputError) as exc:
        write_raster(dest, np.ones((3, 3), np.uint8), crs="EPSG:not-a-code")
    assert str(dest) in str(exc.value)

    class Broken:  # fails half-way, after the pixels went to the temporary file
        def to_gdal_metadata(self):
            raise RuntimeError("boom")

    with pytest.raises(InputError, match="boom"):
        write_raster(dest, np.zeros((3, 3), np.uint8), rpc=Broken())
    assert np.array_equal(read_raster(dest)[0], np.ones((3, 3)))  # old file intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.tif"]  # no temporaries


def test_errors_name_the_file(tmp_path):
    with pytest.raises(InputError, match="not found") as exc:
        read_raster(tmp_path / "missing.tif")
    assert "missing.tif" in str(exc.value)
    (tmp_path / "junk.tif").write_text("not a tiff")
    with pytest.raises(InputError) as exc:
        read_raster(tmp_path / "junk.tif")
    assert "junk.tif" in str(exc.value)
    write_raster(tmp_path / "one.tif", np.zeros((2, 2), np.uint8))
    with pytest.raises(InputError, match="band 3") as exc:
        read_raster(tmp_path / "one.tif", band=3)
    assert exc.value.field == "band"
    with pytest.raises(InputError, match="2-D or 3-D"):
        write_raster(tmp_path / "bad.tif", np.zeros(5))


def test_gdal_orthorectifies_with_a_written_rpc(tmp_path):
    """What `gdalwarp -rpc` does, through rasterio: a bright patch written in sensor
    geometry with an (affine-bias exported) RPC lands where the RPC says on the ground."""
    from rasterio.warp import Resampling, calculate_default_transform, reproject

    m = BiasCorrectedModel(read_rpc(shared_file("rpc", "md_dg.RPB")),
                           ImageBias.affine(2.0, 1e-4, 0.0, 1.0, 0.0, 1e-4)).to_rpc()  # fmt: skip
    img = np.zeros(m.shape, np.uint8)
    img[800:820, 840:860] = 255  # centre (809.5, 849.5)
    write_raster(tmp_path / "opt.tif", img, rpc=m)
    h = m.height_off
    with rasterio.open(tmp_path / "opt.tif") as src:
        t, w, hgt = calculate_default_transform(src.crs, "EPSG:4326", src.width, src.height,
                                                rpcs=src.rpcs, RPC_HEIGHT=h)  # fmt: skip
        dst = np.zeros((hgt, w), np.uint8)
        reproject(rasterio.band(src, 1), dst, rpcs=src.rpcs, dst_transform=t, dst_crs="EPSG:4326",
                  resampling=Resampling.nearest, RPC_HEIGHT=h)  # fmt: skip
    ys, xs = np.nonzero(dst)
    lon, lat = t @ (xs.mean() + 0.5, ys.mean() + 0.5)
    r, c = m.project(lon, lat, h)
    # the centroid of a resampled 20 x 20 patch: within half a pixel
    assert abs(r - 809.5) < 0.5 and abs(c - 849.5) < 0.5


def test_window_read_shifts_transform_and_rpc(tmp_path):
    m = read_rpc(shared_file("rpc", "md_dg.RPB"))
    a = np.arange(40 * 50, dtype=np.uint16).reshape(40, 50)
    t = Affine(0.5, 0.0, 1000.0, 0.0, -0.5, 2000.0)
    write_raster(tmp_path / "w.tif", a, rpc=m, transform=t, crs=32633)
    b, meta = read_raster(tmp_path / "w.tif", window=(10, 30, 5, 45))
    assert np.array_equal(b, a[10:30, 5:45]) and meta["shape"] == (20, 40)
    assert meta["transform"] @ (0, 0) == t @ (5, 10)
    w = meta["rpc"]
    assert w.shape == (20, 40)
    r, c = m.project(m.lon_off, m.lat_off, m.height_off)
    rw, cw = w.project(m.lon_off, m.lat_off, m.height_off)
    assert abs(rw - (r - 10)) < 1e-9 and abs(cw - (c - 5)) < 1e-9
    with pytest.raises(InputError, match="window") as exc:
        read_raster(tmp_path / "w.tif", window=(0, 41, 0, 10))
    assert exc.value.field == "window"


def test_band_descriptions_units_and_overviews(tmp_path):
    from saropt.io.raster import OVERVIEW_MIN_PX, describe_raster, overview_factors

    big = np.ones((2, OVERVIEW_MIN_PX + 1, 40), np.float32)
    write_raster(tmp_path / "big.tif", big, crs=32632, transform=(0, 1, 0, 0, 0, -1),
                 band_descriptions=["height", "count"], units=["metre", ""])
    with rasterio.open(tmp_path / "big.tif") as src:
        assert src.descriptions == ("height", "count") and src.units[0] == "metre"
        # GDAL reports the factor of the rounded level size (2, 4, 8, 13 here)
        assert len(src.overviews(1)) == len(overview_factors(big.shape[1:])) == 4
    write_raster(tmp_path / "small.tif", big[:, :100], crs=32632, transform=(0, 1, 0, 0, 0, -1))
    with rasterio.open(tmp_path / "small.tif") as src:
        assert src.overviews(1) == [] and src.descriptions == (None, None)
    describe_raster(tmp_path / "small.tif", band_descriptions=["a", "b"], units=["metre", "metre"],
                    tags={"NOTE": "x"}, overviews=True)
    back, meta = read_raster(tmp_path / "small.tif", band=None)
    np.testing.assert_array_equal(back, big[:, :100])
    with rasterio.open(tmp_path / "small.tif") as src:
        assert src.descriptions == ("a", "b") and src.tags()["NOTE"] == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.tif", "small.tif"]  # no leftovers
    with pytest.raises(InputError, match="1 band_descriptions for 2 band"):
        write_raster(tmp_path / "bad.tif", big[:, :10], band_descriptions=["only one"])
