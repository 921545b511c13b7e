"""ICEYE in real areas (saropt.io.iceye_product): the SLC HDF5 is detected by content and
drives the model, the GRD is refused naming why; the ICEYE-like writer (tools/iceye_writer.py)
emits the real file's datasets and reads back, by our reader and by sarpy's, as the model
it was given."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from saropt.config_checks import check_sar_product
from saropt.errors import ConfigError, ProductFormatError
from saropt.io.sar_products import FORMAT_FAMILY, open_sar_rows, read_sar_product, sar_image_shape
from saropt.io.sicd import ICEYE_GRD, ICEYE_SLC, detect_sar_format
from saropt.sensors.sar_synthetic import synthetic_model
from tests.conftest import shared_file

ICEYE_SLC_FILE = ("sar", "iceye", "ICEYE_SLC_54549_20210427T215124_hollow_20x20pixels_fake_0.h5")
ICEYE_GRD_FILE = ("sar", "iceye", "ICEYE_GRD_54549_20210427T215124_hollow_10x10pixels_fake_0.tif")
#: the SLC's model against the 810 GCPs of the same acquisition's GRD (their annotated
#: zero-Doppler times and slant ranges, in SLC rows / columns) [px]: measured 0.0135 rows,
#: 0.069 columns, the GRD's own figures (tests/io/test_sar_readers.py) with some margin
SLC_GCP_ROW_TOL_PX, SLC_GCP_COL_TOL_PX = 0.02, 0.1
#: the written product's model against the model it was written from [px]: the
#: microsecond times of the format move the first line by up to 0.5 us (0.5e-6 / the
#: line interval below = 0.0033 rows); columns are written exactly
WRITTEN_ROW_TOL_PX = 0.5e-6 / 1.5e-4 + 1e-5
WRITTEN_COL_TOL_PX = 1e-6
#: sarpy's ICEYE reader against the model, columns [px] (its SICD is formed from the
#: file's first_pixel_time / range_sampling_rate with microsecond times; measured 3e-5 px)
SARPY_COL_TOL_PX = 1e-3


def _model(rows: int = 60, cols: int = 50):
    return synthetic_model(11.57, 48.14, 520.0, off_nadir_deg=30.0, rows=rows, cols=cols,
                           line_interval=1.5e-4, range_pixel_spacing_m=0.6,
                           wavelength_m=0.031, ascending=False)


def _grid(model, heights=(470.0, 520.0, 600.0)):
    rr, cc = np.meshgrid(np.linspace(0, model.shape[0] - 1, 5),
                         np.linspace(0, model.shape[1] - 1, 5), indexing="ij")
    for h in heights:
        lon, lat = model.localize(rr, cc, np.full(rr.shape, h))
        yield rr, cc, lon, lat, np.full(rr.shape, h)


@pytest.fixture
def written(tmp_path):
    from tools.iceye_writer import write_iceye_product

    model = _model()
    amplitude = np.random.default_rng(3).gamma(2.0, 20.0, model.shape).astype(np.float32)
    path = write_iceye_product(tmp_path / "ice.h5", model, amplitude, height_m=520.0, seed=1)
    return model, amplitude, path


@pytest.mark.realdata
def test_real_iceye_slc_drives_the_model_and_meets_its_grd_gcps():
    from saropt.io.iceye import read_iceye_geotiff
    from saropt.sensors.orbit import to_seconds

    slc = shared_file(*ICEYE_SLC_FILE)
    assert detect_sar_format(slc) == ICEYE_SLC and FORMAT_FAMILY[ICEYE_SLC] == "iceye"
    model, meta = read_sar_product(slc)
    assert meta["format"] == ICEYE_SLC and meta["product_type"] == "SLC"
    assert meta["orbit_direction"] == "ASCENDING" and model.shape == (28160, 7424)
    assert sar_image_shape(slc, meta) == (20, 20)  # hollow: the preprocessing refuses it
    # the hollow SLC has no grid of its own; the GRD of the same acquisition has 810 GCPs
    # with terrain heights: their annotated (time, slant range) in SLC pixels
    grd, gmeta = read_iceye_geotiff(shared_file(*ICEYE_GRD_FILE))
    g = gmeta["gcps"]
    dt = float(to_seconds(gmeta["epoch"], model.orbit.epoch))
    t = grd.azimuth_time(g["row"]) + dt
    row_ref = model.row_of_time(t)
    col_ref = model.col_of_range(grd.slant_range(g["col"], g["row"]), t)
    row, col = model.project(g["lon"], g["lat"], g["height"])
    assert np.abs(row - row_ref).max() < SLC_GCP_ROW_TOL_PX
    assert np.abs(col - col_ref).max() < SLC_GCP_COL_TOL_PX


@pytest.mark.realdata
def test_real_iceye_grd_is_refused_naming_why(tmp_path):
    grd = shared_file(*ICEYE_GRD_FILE)
    assert detect_sar_format(grd) == ICEYE_GRD
    with pytest.raises(ProductFormatError, match="ground-range columns.*SLC HDF5"):
        read_sar_product(grd)
    with pytest.raises(ConfigError, match="cannot be preprocessed") as err:
        check_sar_product({"products": {"sar_annotation": str(grd)}}, source=tmp_path / "a.yaml")
    assert err.value.field == "products.sar_annotation"


def test_non_iceye_hdf5_and_tiff_are_named(tmp_path):
    import h5py

    from saropt.io.raster import write_raster

    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as h5:
        h5["data"] = np.zeros(3)
    with pytest.raises(ProductFormatError, match="without the ICEYE SLC dataset"):
        detect_sar_format(other)
    tif = tmp_path / "sar.tif"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        write_raster(tif, np.ones((4, 4), np.float32))
    with pytest.raises(ProductFormatError, match="GeoTIFF without ICEYE metadata"):
        detect_sar_format(tif)


@pytest.mark.realdata
def test_written_product_has_the_real_files_datasets(written):
    import h5py

    _, _, path = written
    with h5py.File(shared_file(*ICEYE_SLC_FILE), "r") as real, h5py.File(path, "r") as ours:
        extra = sorted(set(ours) - set(real))
        assert not extra, f"datasets the real ICEYE SLC does not have: {extra}"
        for key in ours:
            a, b = ours[key], real[key]
            assert a.ndim == b.ndim, key
            assert (a.dtype.kind in "SO") == (b.dtype.kind in "SO"), key  # text stays text
            if b.dtype.kind in "iuf":
                assert a.dtype.kind == b.dtype.kind, key


def test_written_product_reads_back_as_its_model(written, tmp_path):
    model, amplitude, path = written
    assert detect_sar_format(path) == ICEYE_SLC
    back, meta = read_sar_product(path)
    assert back.shape == model.shape and sar_image_shape(path, meta) == model.shape
    for rr, cc, lon, lat, h in _grid(model):
        row, col = back.project(lon, lat, h)
        assert np.abs(row - rr).max() < WRITTEN_ROW_TOL_PX
        assert np.abs(col - cc).max() < WRITTEN_COL_TOL_PX
    with open_sar_rows(path, meta) as rows:
        pix = rows(0, model.shape[0])
    assert pix.dtype == np.complex64
    np.testing.assert_allclose(np.abs(pix), amplitude, rtol=1e-6)
    area = {"products": {"sar_annotation": str(path), "sar_format": "iceye"}}
    check_sar_product(area, source=tmp_path / "a.yaml")
    assert area["products"]["sar"] == str(path)  # the HDF5 holds the pixels
    other = tmp_path / "x.tif"
    other.write_bytes(b"x")
    with pytest.raises(ConfigError, match="is not the ICEYE SLC HDF5"):
        check_sar_product({"products": {"sar_annotation": str(path), "sar": str(other)}},
                          source=tmp_path / "a.yaml")


def test_sarpy_reads_the_written_product_as_its_model(written):
    """An independent reader of the format: sarpy's ICEYE -> SICD conversion."""
    from sarpy.io.complex.iceye import ICEYEReader

    from saropt.geodesy import geodetic_to_ecef

    model, amplitude, path = written
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reader = ICEYEReader(str(path))
        sicd = reader.sicd_meta
        for rr, cc, lon, lat, h in _grid(model):
            ecf = np.stack([np.ravel(v) for v in geodetic_to_ecef(lon, lat, h)], -1)
            ip = sicd.project_ground_to_image(ecf)[0]
            # SICD rows are range (saropt columns), SICD columns azimuth (right-looking)
            assert np.abs(ip[:, 0] - cc.ravel()).max() < SARPY_COL_TOL_PX
            assert np.abs(ip[:, 1] - rr.ravel()).max() < WRITTEN_ROW_TOL_PX
        np.testing.assert_allclose(np.abs(reader[:, :]).T, amplitude, rtol=1e-6)


@pytest.mark.parametrize("value", [b"garbage", b"", b"2021-13-45T99:99:99"])
def test_an_unparsable_start_time_is_named(written, value):
    import h5py

    _, _, path = written
    with h5py.File(path, "r+") as h5:
        del h5["zerodoppler_start_utc"]
        h5["zerodoppler_start_utc"] = value
    with pytest.raises(ProductFormatError, match="ISO 8601") as err:
        read_sar_product(path)
    assert err.value.field == "zerodoppler_start_utc"


def test_every_dataset_removed_emptied_or_garbled_is_named(written, tmp_path):
    """The ICEYE SLC reader fuzzed (issue 30): each dataset removed, replaced by an empty
    array or by text in turn; each read succeeds or stops with a saropt error (never raw)."""
    import shutil

    import h5py

    from saropt.errors import SaroptError

    _, _, path = written
    names: list[str] = []
    with h5py.File(path, "r") as h5:
        h5.visit(lambda n: names.append(n) if isinstance(h5[n], h5py.Dataset) else None)
    assert len(names) > 40
    work = tmp_path / "fuzzed.h5"
    for name in names:
        for mode in ("removed", "garbage", "empty"):
            shutil.copy(path, work)
            with h5py.File(work, "r+") as h5:
                del h5[name]
                if mode == "garbage":
                    h5[name] = b"garbage"
                elif mode == "empty":
                    h5[name] = np.zeros(0)
            try:
                read_sar_product(work)
            except SaroptError as exc:
                assert "fuzzed.h5" in str(exc), (name, mode, str(exc))
