"""Whole-image statistics computed from row strips, equal bit for bit to the whole-image ones.

The preprocessing (:mod:`saropt.preprocess.resample`) needs two statistics of the resampled SAR
amplitude that look at the whole image: the speckle coefficient of variation
(:func:`~saropt.preprocess.resample.speckle_cv`, a 15 x 15 box mean by ``cv2.blur``) and the
0.1 / 99.9 % percentiles of the log amplitude that set the 8-bit range of the non-local
means (``np.percentile``). Both are computed here from rows fed top to bottom, holding a
strip at a time (:mod:`saropt.preprocess.strips`):

* :class:`RunningBoxMean` repeats OpenCV's box filter arithmetic for float64
  (``RowSum`` / ``ColumnSum`` of ``box_filter.simd.hpp``: running sums along each row, then a
  running sum down each column that is carried from the top of the image, times 1 / k^2;
  borders BORDER_REFLECT_101). Because the column sums run from row 0, a strip filtered on
  its own differs from the whole image in the last bits; carrying the sums keeps them equal.
* the percentiles come from :class:`saropt.streaming.stats.TailPercentiles` (re-exported
  here), which keeps only the smallest and largest values that the requested percentiles
  can reach (0.1 % of the pixels each).

Both are tested against ``cv2.blur`` and ``np.percentile`` on whole arrays (tests/preprocess/test_strips.py).
"""

from __future__ import annotations

import logging

import numba
import numpy as np

from saropt.streaming.stats import TailPercentiles as TailPercentiles  # re-exported (tests)

log = logging.getLogger(__name__)


def reflect101(index: int, n: int) -> int:
    """OpenCV's BORDER_REFLECT_101 (``borderInterpolate``): -1 -> 1, n -> n - 2 [px]."""
    if n == 1:
        return 0
    p = int(index)
    while p < 0 or p >= n:
        p = -p if p < 0 else 2 * n - 2 - p
    return p


@numba.njit(cache=True)
def _row_running_sums(rows, cols_ext, ksize, square):  # pragma: no cover - compiled
    """OpenCV ``RowSum`` over the columns ``cols_ext`` (the row with its border) of each
    row, of the values or (``square``) of their squares: s = sum of the first k values,
    then s += x[i + k] - x[i] (float64)."""
    n_rows = rows.shape[0]
    width = cols_ext.size - ksize + 1
    out = np.empty((n_rows, width), np.float64)
    for r in range(n_rows):
        s = 0.0
        for i in range(ksize):
            v = rows[r, cols_ext[i]]
            s += v * v if square else v
        out[r, 0] = s
        for i in range(width - 1):
            vp = rows[r, cols_ext[i + ksize]]
            vm = rows[r, cols_ext[i]]
            if square:
                s += vp * vp - vm * vm
            else:
                s += vp - vm
            out[r, i + 1] = s
    return out


def row_running_sums(rows: np.ndarray, ksize: int, *, square: bool = False) -> np.ndarray:
    """Horizontal box sums of each row as OpenCV computes them (BORDER_REFLECT_101).

    Parameters
    ----------
    rows : (n, cols) image rows (converted to float64).
    ksize : box width [px], odd.
    square : sum the squares of the values (``cv2.blur(a * a)``'s input) instead.

    Returns
    -------
    (n, cols) float64 sums over columns c - ksize // 2 .. c + ksize // 2.
    """
    a = np.ascontiguousarray(rows, np.float64)
    half = ksize // 2
    cols = a.shape[1]
    idx = np.array([reflect101(c, cols) for c in range(-half, cols + half)], np.intp)
    return _row_running_sums(a, idx, int(ksize), bool(square))


class RunningBoxMean:
    """``cv2.blur(image, (ksize, ksize))`` of a float64 image fed as row sums, top to bottom.

    Feed the horizontal sums of consecutive image rows (:func:`row_running_sums`) with
    :meth:`push`; it returns the finished mean rows as ``(row, values)`` pairs in order. The
    last rows come from :meth:`finish`, once all ``n_rows`` rows were pushed. Holds
    ``ksize + 1`` rows of sums.
    """

    def __init__(self, n_rows: int, ksize: int):
        self.n_rows = int(n_rows)
        self.ksize = int(ksize)
        self.half = self.ksize // 2
        self.scale = 1.0 / (self.ksize * self.ksize)
        self._rows: dict[int, np.ndarray] = {}
        self._fed = 0
        self._next = 0
        self._sum: np.ndarray | None = None

    def _ext(self, e: int) -> np.ndarray:
        return self._rows[reflect101(e, self.n_rows)]

    def _ready(self, y: int) -> bool:
        # the window's last image row: y + half, or the last row (reflections fall inside)
        return min(y + self.half, self.n_rows - 1) < self._fed

    def _emit(self) -> list[tuple[int, np.ndarray]]:
        done = []
        while self._next < self.n_rows and self._ready(self._next):
            y = self._next
            if self._sum is None:  # ColumnSum's first call: the first ksize - 1 rows
                self._sum = np.zeros_like(self._ext(y - self.half))
                for e in range(y - self.half, y + self.half):
                    self._sum += self._ext(e)
            s0 = self._sum + self._ext(y + self.half)
            done.append((y, s0 * self.scale))
            self._sum = s0 - self._ext(y - self.half)
            self._next += 1
            # the row above the next window is no longer needed (reflections are below it)
            self._rows.pop(self._next - self.half - 1, None)
        return done

    def push(self, row_sums: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """Add the sums of the next rows ((n, cols) float64); return the mean rows now finished."""
        for r in np.asarray(row_sums, np.float64):
            if self._fed >= self.n_rows:
                raise ValueError(f"more than the {self.n_rows} rows announced were pushed")
            self._rows[self._fed] = r.copy()  # a view would keep the caller's strip alive
            self._fed += 1
        return self._emit()

    def finish(self) -> list[tuple[int, np.ndarray]]:
        """The remaining mean rows; all rows must have been pushed."""
        if self._fed != self.n_rows:
            raise ValueError(f"{self._fed} of {self.n_rows} rows were pushed")
        return self._emit()


class SpeckleCV:
    """:func:`saropt.preprocess.resample.speckle_cv` of an image fed in row strips, bit for bit.

    Parameters
    ----------
    shape : (rows, cols) of the whole image [px].
    window : box edge [px] (the whole-image function's ``window``).
    """

    def __init__(self, shape, window: int = 15):
        self.shape = (int(shape[0]), int(shape[1]))
        self.window = int(window)
        self._m = RunningBoxMean(self.shape[0], self.window)
        self._m2 = RunningBoxMean(self.shape[0], self.window)
        self._rows = set(range(self.shape[0])[self.window:-self.window:self.window])
        self._cols = slice(self.window, -self.window, self.window)
        self._pending: dict[int, np.ndarray] = {}
        self._samples: list[np.ndarray] = []

    def _take(self, m_rows, m2_rows) -> None:
        for y, m in m_rows:
            if y in self._rows:
                self._pending[y] = m
        for y, m2 in m2_rows:
            if y in self._rows:
                m = self._pending.pop(y)
                cv = np.sqrt(np.maximum(m2 - m * m, 0)) / np.maximum(m, 1e-12)
                self._samples.append(cv[self._cols])

    def push(self, amplitude_rows: np.ndarray) -> None:
        """Feed the next rows of the amplitude ((n, cols), any real dtype)."""
        a = np.asarray(amplitude_rows, np.float64)
        if a.ndim != 2 or a.shape[1] != self.shape[1]:
            raise ValueError(f"rows of {self.shape[1]} columns expected, got shape {a.shape}")
        self._take(self._m.push(row_running_sums(a, self.window)),
                   self._m2.push(row_running_sums(a, self.window, square=True)))

    def result(self) -> float:
        """Median over the sampled windows of std / mean [-]; all rows must have been fed."""
        self._take(self._m.finish(), self._m2.finish())
        if not self._samples:
            return float(np.median(np.empty(0)))
        return float(np.median(np.stack(self._samples)))
