"""Where :func:`saropt.adjustment.tiepoints.match.match_tie_points` gets its SAR patches and optical
resamplings: from whole images in memory, or from windows of the rasters read per candidate,
so that the matching holds a few small windows whatever the image size.

Both kinds give the same arrays, bit for bit:

- SAR features (:func:`saropt.adjustment.tiepoints.similarity.sar_features`, after
  :func:`saropt.adjustment.tiepoints.similarity.smooth_log_amplitude`) depend on the image within
  :data:`saropt.adjustment.tiepoints.similarity.FEATURE_REACH_PX` plus the smoothing blur's reach of a pixel, so
  a window with that halo (clipped at the image edge, where the whole-image filters see the
  same edge) gives the patch's features exactly; windows start at multiples of
  :data:`saropt.adjustment.tiepoints.corners.ALIGN_PX` columns, so OpenCV's vectorised filters see every pixel at
  the same lane; the smoothing floor is the whole image's.
- ``cv2.remap`` (bilinear, constant NaN border) of the optical image at map coordinates
  (x, y) reads pixels floor(x) .. floor(x) + 1 (and rows alike); a window holding them all,
  with the maps shifted by the window's integer origin in float32 (exact: an integer
  subtracted from a float32 below 2^23 that is not less than it), gives the same samples.
  :meth:`WindowedOptical.prepare` reads one window per candidate, the bounding box of its
  patch mappings over all height hypotheses and shifts; a resampling that reaches outside
  it reads a window that holds it (counted in ``reloads``), so the result never depends
  on that box.

A *reader* is a :class:`saropt.streaming.readers.Reader`: ``read(r0, r1, c0, c1) ->
2-D array`` of rows r0:r1 and columns c0:c1 (half-open [px]) with a ``shape`` (rows, cols),
e.g. :class:`saropt.io.raster_windows.WindowReader` or
:class:`saropt.streaming.readers.ArrayReader`.
"""

from __future__ import annotations

import contextlib
import logging
import math

import cv2
import numpy as np

from saropt.adjustment.tiepoints.corners import ALIGN_PX, gaussian_radius_px, positive_floor
from saropt.adjustment.tiepoints.similarity import FEATURE_REACH_PX, sar_features, smooth_log_amplitude
from saropt.streaming.readers import ArrayReader, Reader, is_reader
from saropt.streaming.windows import align_down, grow

__all__ = ["ArrayReader", "WholeOptical", "WholeSar", "WindowedOptical", "WindowedSar",
           "is_reader", "one_numba_thread", "sources"]

log = logging.getLogger(__name__)

#: extra pixels around the touched pixels of a resampling when a window is read [px]
REMAP_MARGIN_PX = 2
#: extra reach of the SAR feature windows beyond the features' own [px] (slack)
FEATURE_SLACK_PX = 4


@contextlib.contextmanager
def one_numba_thread():
    """Numba's parallel kernels (the census transform) on one thread inside the block: a
    window of ~100 x 200 px is less work than waking the pool (measured on the shared
    2-core machine under load: 15 ms per census of 97 x 200 px with two threads, 0.4 ms
    with one); the codes do not depend on the thread count."""
    import numba

    n = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(n)


# ------------------------------------------------------------------------- SAR
class WholeSar:
    """SAR features of a whole image in memory (the reference)."""

    def __init__(self, sar_image, similarity: str):
        self.features = sar_features(sar_image, similarity)
        self.shape = self.features.shape[:2]

    def inside(self, r0: int, c0: int, half: int) -> bool:
        """Whether the patch of half size ``half`` around (r0, c0) lies in the image."""
        return not (r0 - half < 0 or c0 - half < 0 or r0 + half >= self.shape[0]
                    or c0 + half >= self.shape[1])

    def patch(self, r0: int, c0: int, half: int):
        """Features of rows r0 - half .. r0 + half, cols alike ((2 half + 1, 2 half + 1, ...))."""
        return self.features[r0 - half:r0 + half + 1, c0 - half:c0 + half + 1]


class WindowedSar(WholeSar):
    """SAR features of a patch from a window of the raw image read with a halo.

    ``smoothing_px``: :func:`saropt.adjustment.tiepoints.similarity.smooth_log_amplitude`'s sigma [px], applied
    to the window with the whole image's floor (found by a pass over blocks when not given).
    """

    def __init__(self, read: Reader, similarity: str, *, smoothing_px: float = 0.0,
                 floor: float | None = None):
        self.read, self.similarity = read, similarity
        self.shape = tuple(int(v) for v in read.shape[:2])
        self.smoothing_px = float(smoothing_px)
        if self.smoothing_px > 0 and floor is None:
            floor = positive_floor(read, self.shape)
        self.floor = floor
        self.halo = (FEATURE_REACH_PX[similarity] + gaussian_radius_px(self.smoothing_px)
                     + FEATURE_SLACK_PX)

    def patch(self, r0: int, c0: int, half: int):
        # the right edge also past a vector's width of columns (OpenCV's scalar tail)
        halo = (self.halo, self.halo, self.halo, self.halo + ALIGN_PX)
        wr0, wr1, wc0, wc1 = grow((r0 - half, r0 + half + 1, c0 - half, c0 + half + 1), halo,
                                  self.shape)
        wc0 = align_down(wc0, ALIGN_PX)
        raw = np.ascontiguousarray(self.read(wr0, wr1, wc0, wc1))
        with one_numba_thread():
            f = sar_features(smooth_log_amplitude(raw, self.smoothing_px, floor=self.floor),
                             self.similarity)
        return f[r0 - half - wr0:r0 + half + 1 - wr0, c0 - half - wc0:c0 + half + 1 - wc0]


# ------------------------------------------------------------------------- optical
class WholeOptical:
    """Bilinear resampling of a whole optical image in memory (the reference)."""

    def __init__(self, opt_image):
        self.image = np.asarray(opt_image, np.float32)
        self.shape = self.image.shape[:2]

    def prepare(self, r0: float, r1: float, c0: float, c1: float) -> None:
        """Announce the optical rows / cols [px] the next resamplings reach (no-op here)."""

    def remap(self, qr, qc):
        """The image at float32 rows ``qr``, cols ``qc`` (bilinear, NaN outside)."""
        return cv2.remap(self.image, qc, qr, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=float("nan"))


class WindowedOptical(WholeOptical):
    """Bilinear resampling of an optical raster from windows (see the module docstring)."""

    def __init__(self, read: Reader):
        self.read = read
        self.shape = tuple(int(v) for v in read.shape[:2])
        self.image, self.origin = None, (0, 0)
        self.reads = self.reloads = 0

    def _box(self, r0, r1, c0, c1):
        """Whole pixels rows r0..r1, cols c0..c1 (inclusive, float [px]) with the margin,
        clipped to the image: (r0, r1, c0, c1) half-open, or None when empty."""
        br0, br1, bc0, bc1 = grow((math.floor(r0), math.floor(r1) + 2, math.floor(c0),
                                   math.floor(c1) + 2), REMAP_MARGIN_PX, self.shape)
        return (br0, br1, bc0, bc1) if br1 > br0 and bc1 > bc0 else None

    def _load(self, box) -> None:
        r0, r1, c0, c1 = box
        self.image = np.asarray(self.read(r0, r1, c0, c1), np.float32)
        self.origin = (r0, c0)
        self.reads += 1

    def _holds(self, box) -> bool:
        if self.image is None:
            return False
        (r0, r1, c0, c1), (o0, o1) = box, self.origin
        return (r0 >= o0 and c0 >= o1 and r1 <= o0 + self.image.shape[0]
                and c1 <= o1 + self.image.shape[1])

    def prepare(self, r0, r1, c0, c1) -> None:
        box = self._box(r0, r1, c0, c1)
        if box is not None and not self._holds(box):
            self._load(box)

    def remap(self, qr, qc):
        qr, qc = np.asarray(qr, np.float32), np.asarray(qc, np.float32)
        box = self._box(float(qr.min()), float(qr.max()), float(qc.min()), float(qc.max()))
        if box is None:  # wholly outside the image: all NaN, as the whole-image remap
            return np.full(qr.shape, np.nan, np.float32)
        if not self._holds(box):
            self.reloads += 1
            log.debug("optical window %s reloaded for a resampling outside %s", box,
                      self.origin)
            self._load(box)
        o0, o1 = self.origin
        return cv2.remap(self.image, qc - np.float32(o1), qr - np.float32(o0),
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=float("nan"))


def sources(sar_image, opt_image, similarity: str, *, smoothing_px: float = 0.0):
    """(SAR features, optical resampler) of images or readers: whole-image ones for arrays,
    windowed ones for readers. An array SAR image is taken as already smoothed (as
    :func:`saropt.adjustment.tiepoints.match.find_tie_points` passes it); a reader is smoothed per window."""
    sar = (WindowedSar(sar_image, similarity, smoothing_px=smoothing_px)
           if is_reader(sar_image) else WholeSar(sar_image, similarity))
    opt = WindowedOptical(opt_image) if is_reader(opt_image) else WholeOptical(opt_image)
    return sar, opt
