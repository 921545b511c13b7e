"""The reader protocols of the streaming layer (saropt.streaming.readers), declared once:
the raster window reader and the in-memory readers implement them."""

from __future__ import annotations

import numpy as np

from saropt.streaming.readers import ArrayReader, ArrayValues, Reader, is_reader


def test_array_reader_is_a_reader_and_returns_contiguous_windows():
    a = np.arange(60.0).reshape(6, 10)
    r = ArrayReader(a)
    assert isinstance(r, Reader) and is_reader(r) and not is_reader(a)
    assert r.shape == (6, 10)
    w = r(1, 3, 2, 7)
    np.testing.assert_array_equal(w, a[1:3, 2:7])
    assert w.flags.c_contiguous


def test_raster_window_reader_is_a_reader(tmp_path):
    from saropt.io.raster import write_raster
    from saropt.io.raster_windows import WindowReader

    a = np.arange(300, dtype=np.float32).reshape(15, 20)
    write_raster(tmp_path / "a.tif", a)
    with WindowReader(tmp_path / "a.tif") as r:
        assert isinstance(r, Reader) and r.shape == (15, 20)
        np.testing.assert_array_equal(r(2, 5, 3, 9), a[2:5, 3:9])


def test_array_values_reads_by_index_range():
    v = ArrayValues(np.arange(10))
    assert v.size == 10 and v.read(3, 6).tolist() == [3.0, 4.0, 5.0]


def test_scratch_bins_keep_each_blocks_records_in_the_order_added(tmp_path):
    from saropt.io.scratch_bins import ScratchBins

    bins = ScratchBins(tmp_path, prefix="t", suffix="f8", dtype=np.float64, width=2)
    a = np.arange(12.0).reshape(6, 2)
    run = bins.append(np.array([1, 0, 1, 0, 1, 2]), np.array([0, 0, 0, 0, 0, 5]), a)
    assert run == [((0, 0), 2), ((1, 0), 3), ((2, 5), 1)]
    np.testing.assert_array_equal(bins.load((1, 0)), a[[0, 2, 4]])
    np.testing.assert_array_equal(bins.read((1, 0), 1, 3), a[[2, 4]])
    assert bins.load((9, 9)).shape == (0, 2) and bins.count == 6
