"""saropt.evaluation.stream, saropt.evaluation.stats and the streaming parts of
saropt.io.point_bins (issue 8): the evaluation with no cloud held whole gives the whole-cloud
report and arrays bit for bit; chunked mean / std / rmse / quantile equal numpy's; per-block
rows come back in file order; the streamed .npz equals np.savez_compressed's."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from saropt.evaluation import stats as es
from saropt.errors import InputError
from saropt.evaluation.api import accuracy_report
from saropt.evaluation.blocks import ArrayReference
from saropt.evaluation.reference import blockwise_accuracy_report
from saropt.evaluation.stream import (
    FILTERED_COLUMNS,
    POINT_COLUMNS,
    streamed_accuracy_report,
)
from saropt.io.point_bins import (
    BlockRows,
    PointBlockStore,
    RawColumn,
    ScratchFolder,
    rows_in_input_order,
    write_npz,
)
from tests.evaluation.conftest import BLOCK_KEYS, make_clouds, make_lidar

#: lengths that cross numpy's pairwise block (128), its split rule (multiples of 8) and the
#: chunk sizes below
LENGTHS = (1, 2, 3, 7, 8, 9, 127, 128, 129, 1000, 4097, 65_537, 300_001)
#: chunk sizes [values]: the least allowed (one pairwise block), odd, and larger than all
CHUNKS = (128, 1000, 1 << 20)


def _values(n, seed):
    rng = np.random.default_rng(seed)
    d = np.abs(rng.standard_normal(n) * rng.choice([0.01, 1.0, 30.0], n))
    d[rng.random(n) < 0.05] = 0.0  # exact zeros
    d[: n // 3] = np.round(d[: n // 3], 1)  # many ties
    c = rng.standard_normal((n, 3)) * [1.2, 0.9, 2.0] + [0.0, 0.01, -0.06]
    return d, c


@pytest.mark.parametrize("n", LENGTHS)
def test_chunked_statistics_equal_numpy_bit_for_bit(n):
    d, c = _values(n, n)
    for chunk in CHUNKS:
        src = es.ArrayValues(d)
        assert es.quantiles(src, chunk=chunk) == [float(x) for x in np.quantile(d, es.QUANTILES)]
        assert es.mean(src, chunk) == d.mean()
        for j in range(3):
            v = c[:, j]  # a strided view, as axis_statistics takes it
            s = es.ArrayValues(v)
            assert es.mean(s, chunk) == v.mean()
            assert es.std(s, chunk) == v.std()
            assert es.rmse(s, chunk) == np.sqrt(np.mean(v * v))


def test_order_statistics_are_the_sorted_values():
    d, _ = _values(20_011, 5)
    ranks = [0, 1, 17, 10_005, 20_009, 20_010]
    got = es.order_statistics(es.ArrayValues(d), ranks, chunk=999)
    s = np.sort(d)
    assert got == {r: float(s[r]) for r in ranks}
    with pytest.raises(InputError, match="ranks"):
        es.order_statistics(es.ArrayValues(d), [len(d)])
    with pytest.raises(InputError, match="non-negative"):
        es.quantiles(es.ArrayValues(np.array([1.0, -2.0, 3.0])))
    with pytest.raises(InputError, match="no finite distance"):
        es.distance_figures(es.ArrayValues(np.zeros(0)))


def test_raw_column_and_block_rows_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    a = rng.standard_normal((1001, 3))
    col = RawColumn(tmp_path / "a.col", width=3)
    for part in np.array_split(a, 6):
        col.append(part)
    assert col.shape == (1001, 3)
    np.testing.assert_array_equal(col.read(0, 1001), a)
    np.testing.assert_array_equal(col.read(500, 2000), a[500:])
    flags = RawColumn(tmp_path / "b.col", bool)
    flags.append(a[:, 0] > 0)
    np.testing.assert_array_equal(flags.read(3, 40), a[3:40, 0] > 0)
    with pytest.raises(InputError, match="exists"):
        RawColumn(tmp_path / "a.col")
    rows = BlockRows(tmp_path, 3, "r")
    rows.write((2, -1), a[:10])
    np.testing.assert_array_equal(rows.read((2, -1), 4, 9), a[4:9])
    with pytest.raises(InputError, match="one"):
        rows.write((2, -1), a[:10])  # once per block
    with pytest.raises(InputError, match="fewer"):
        rows.read((2, -1), 5, 11)


def test_rows_come_back_in_file_order(tmp_path):
    """Points added in uneven chunks to blocks in any order; rows written per block in the
    block's order come back chunk by chunk in the added order."""
    rng = np.random.default_rng(2)
    n = 5000
    pts = np.column_stack([rng.uniform(0, 200, (n, 2)), rng.normal(0, 1, n),
                           np.arange(n, dtype=np.float64)])
    store = PointBlockStore(tmp_path, 30.0, columns=4, prefix="p")
    for part in np.split(pts, [0, 1, 700, 701, 3000]):  # an empty and a one-point chunk
        store.add(part)
    assert len(store.runs) == 6 and store.count == n
    rows = BlockRows(tmp_path, 2, "res")
    for key in store.counts:
        b = store.load(key)
        assert np.all(np.diff(b[:, 3]) > 0)  # the block keeps the added order
        rows.write(key, np.column_stack([b[:, 3], b[:, 2] * 2.0]))
    got = list(rows_in_input_order(store, rows))
    assert [s for s, _ in got] == [0, 0, 1, 700, 701, 3000]
    allrows = np.concatenate([r for _, r in got])
    np.testing.assert_array_equal(allrows[:, 0], np.arange(n))
    np.testing.assert_array_equal(allrows[:, 1], pts[:, 2] * 2.0)
    # a block whose rows are short or swapped is refused, not silently reordered
    bad = BlockRows(tmp_path, 2, "bad")
    for key in store.counts:
        b = store.load(key)
        r = np.column_stack([b[:, 3], b[:, 2]])
        bad.write(key, r[::-1] if len(r) > 1 else r)
    with pytest.raises(InputError, match="do not cover"):
        list(rows_in_input_order(store, bad))


def test_streamed_npz_equals_savez_compressed(tmp_path, monkeypatch):
    import saropt.io.point_bins as pb

    monkeypatch.setattr(pb, "NPZ_WRITE_ROWS", 777)  # several writes per member
    rng = np.random.default_rng(3)
    arrays = {"xyz": rng.standard_normal((5000, 3)) * 1e3,
              "sar_row": rng.integers(0, 3000, 5000).astype(np.int32),
              "inside": rng.random(5000) < 0.9, "empty": np.zeros(0),
              "d": np.where(rng.random(5000) < 0.1, np.nan, rng.random(5000))}
    members = {}
    for k, a in arrays.items():
        if k == "empty":
            members[k] = a  # an array member as numpy writes it
            continue
        c = RawColumn(tmp_path / k, a.dtype, 1 if a.ndim == 1 else a.shape[1])
        for part in np.array_split(a, 4):
            c.append(part)
        members[k] = c
    want, got = io.BytesIO(), io.BytesIO()
    np.savez_compressed(want, **arrays)
    write_npz(got, members)
    zw, zg = zipfile.ZipFile(want), zipfile.ZipFile(got)
    assert zw.namelist() == zg.namelist()
    for iw, ig in zip(zw.infolist(), zg.infolist()):
        assert zw.read(iw) == zg.read(ig)  # the same .npy bytes
        assert (iw.CRC, iw.compress_size, iw.compress_type) == \
            (ig.CRC, ig.compress_size, ig.compress_type)
    got.seek(0)
    with np.load(got) as npz:
        for k, a in arrays.items():
            np.testing.assert_array_equal(npz[k], a)


def _bin(scratch, pts, filt, srtm_z, size, chunk):
    points = scratch.store("points", size, POINT_COLUMNS)
    for s in range(0, len(pts), chunk):
        e = min(s + chunk, len(pts))
        points.add(np.column_stack([pts[s:e], srtm_z[s:e], np.arange(s, e, dtype=float)]))
    filtered = scratch.store("filtered", size, FILTERED_COLUMNS)
    for s in range(0, len(filt), chunk):
        e = min(s + chunk, len(filt))
        filtered.add(np.column_stack([filt[s:e], np.arange(s, e, dtype=float)]))
    return points, filtered


def _read_all(arrays):
    return {k: v.read(0, v.size) for k, v in arrays.items()}


@pytest.fixture(scope="module")
def synthetic():
    ref = make_lidar()
    return ref, *make_clouds(ref)


@pytest.mark.parametrize("size,chunk,margin", [(40.0, 333, None), (25.0, 4000, 1.0),
                                               (1000.0, 1, None)])
def test_streamed_equals_blockwise_and_whole(tmp_path, synthetic, size, chunk, margin):
    """Every figure and array bit for bit, for several block sizes, file chunkings (one
    point per chunk included) and a margin so small that points are evaluated again."""
    ref, pts, filt, srtm_z = synthetic
    if chunk == 1:  # one point per chunk: a subset keeps it fast
        pts, srtm_z, filt = pts[:300], srtm_z[:300], filt[:200]
    scratch = ScratchFolder(tmp_path)
    points, filtered = _bin(scratch, pts, filt, srtm_z, size, chunk)
    lidar = PointBlockStore(tmp_path, size)
    lidar.add(ref)
    report, arrays = streamed_accuracy_report(points, filtered, lidar, scratch,
                                              margin_m=margin)
    blocks = blockwise_accuracy_report(pts, filt, ArrayReference(ref), srtm_z,
                                       block_size_m=size, margin_m=margin)
    assert report == blocks[0]  # the block counters included
    got = _read_all(arrays)
    assert list(got) == list(blocks[1])
    for key, a in blocks[1].items():
        np.testing.assert_array_equal(got[key], a, err_msg=key)
    whole, whole_arrays = accuracy_report(pts, filt, ref, srtm_z)
    assert {k: v for k, v in report.items() if k not in BLOCK_KEYS} == whole
    for key, a in whole_arrays.items():
        np.testing.assert_array_equal(got[key], a, err_msg=key)
    if margin is not None:
        assert report["blocks"]["reevaluated_points"] > 0


def test_streamed_errors(tmp_path, synthetic):
    ref, pts, filt, srtm_z = synthetic
    lidar = ArrayReference(ref)
    scratch = ScratchFolder(tmp_path)
    points, filtered = _bin(scratch, pts, filt[:0], srtm_z, 40.0, 1000)
    with pytest.raises(InputError, match="empty"):
        streamed_accuracy_report(points, filtered, lidar, scratch)
    (tmp_path / "far").mkdir()
    far = ScratchFolder(tmp_path / "far")
    p2, f2 = _bin(far, pts + [1e5, 0, 0], filt + [1e5, 0, 0], srtm_z, 40.0, 1000)
    with pytest.raises(InputError, match="within"):
        streamed_accuracy_report(p2, f2, lidar, far)
    (tmp_path / "void").mkdir()
    void = ScratchFolder(tmp_path / "void")
    p3, f3 = _bin(void, pts, filt, np.full(len(pts), np.nan), 40.0, 1000)
    with pytest.raises(InputError, match="SRTM is void"):
        streamed_accuracy_report(p3, f3, lidar, void)
    (tmp_path / "mixed").mkdir()
    mixed = ScratchFolder(tmp_path / "mixed")
    p4, _ = _bin(mixed, pts, filt, srtm_z, 40.0, 1000)
    f4 = mixed.store("f50", 50.0, FILTERED_COLUMNS)
    f4.add(np.column_stack([filt, np.arange(len(filt), dtype=float)]))
    with pytest.raises(InputError, match="blocks"):
        streamed_accuracy_report(p4, f4, lidar, mixed)
