"""Is there an image in the sub-scene? The content check of rule preprocess.

A blank, constant or all-NaN product resamples, filters and matches without complaint and
gives a point cloud of noise with normal-looking tables. :func:`check_content` reads a
preprocessed sub-scene by strips and refuses it, naming the user's product, what was found
and the threshold, when too few of its pixels carry signal or when those that do are
(almost) constant.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from saropt.errors import InputError
from saropt.io.raster_strips import RowReader, raster_info
from saropt.streaming import sizes

#: least share of the sub-scene's pixels that must carry signal (finite, not nodata; for
#: SAR amplitude also > 0) [-]: below half, no DSM of the study area can come out of it
MIN_VALID_SHARE = 0.5
#: least relative spread (standard deviation / mean) of the valid pixels [-]: real optical
#: images of a city and speckle-filtered SAR amplitude lie far above 1 %
MIN_RELATIVE_SPREAD = 0.01
#: rows read at a time [rows]
CONTENT_STRIP_ROWS = sizes.CONTENT_STRIP_ROWS


@dataclass(frozen=True)
class ImageContent:
    """What a sub-scene holds: pixel count, valid share [-], mean and standard deviation
    of the valid pixels (NaN when none), relative spread std / |mean| [-]."""

    pixels: int
    valid_share: float
    mean: float
    std: float

    @property
    def relative_spread(self) -> float:
        if not np.isfinite(self.mean) or self.mean == 0.0:
            return 0.0 if self.std == 0.0 else float("inf")
        return self.std / abs(self.mean)


class ContentTally:
    """Content of an image seen strip by strip (each row counted once, however often it is
    handed over): valid pixels are finite, differ from ``nodata`` and, with ``positive``,
    are above 0."""

    def __init__(self, shape: tuple[int, int], *, positive: bool, nodata=None):
        self.shape = (int(shape[0]), int(shape[1]))
        self.positive, self.nodata = positive, nodata
        self._seen = np.zeros(self.shape[0], dtype=bool)
        self._n, self._sum, self._sq = 0, 0.0, 0.0

    def add(self, rows: np.ndarray, r0: int) -> None:
        """Rows ``r0 .. r0 + len(rows)`` of the image."""
        a = np.asarray(rows, dtype=np.float64)
        new = ~self._seen[r0:r0 + a.shape[0]]
        self._seen[r0:r0 + a.shape[0]] = True
        a = a[new]
        ok = np.isfinite(a)
        if self.nodata is not None and np.isfinite(self.nodata):
            ok &= a != self.nodata
        if self.positive:
            ok &= a > 0.0
        v = a[ok]
        self._n += v.size
        self._sum += float(v.sum())
        self._sq += float(np.square(v).sum())

    def content(self) -> ImageContent:
        pixels = self.shape[0] * self.shape[1]
        if self._n == 0:
            return ImageContent(pixels, 0.0, float("nan"), float("nan"))
        mean = self._sum / self._n
        var = max(self._sq / self._n - mean * mean, 0.0)
        return ImageContent(pixels, self._n / pixels, mean, float(np.sqrt(var)))


def image_content(path: str | os.PathLike, *, positive: bool, nodata=None) -> ImageContent:
    """Content of band 1 of a raster, read by strips (``nodata`` None: the file's own)."""
    fill = raster_info(path)["nodata"] if nodata is None else nodata
    with RowReader(path) as rows:
        tally = ContentTally(rows.shape, positive=positive, nodata=fill)
        for r0 in range(0, rows.shape[0], CONTENT_STRIP_ROWS):
            tally.add(rows(r0, min(r0 + CONTENT_STRIP_ROWS, rows.shape[0])), r0)
    return tally.content()


def check_content(c: ImageContent, *, what: str, source: str | os.PathLike,
                  positive: bool) -> ImageContent:
    """Raise :class:`InputError` naming ``source`` (the user's product) when a sub-scene
    has fewer valid pixels than :data:`MIN_VALID_SHARE` or a relative spread below
    :data:`MIN_RELATIVE_SPREAD`; returns ``c``."""
    valid = "finite, not nodata" + (", above 0" if positive else "")
    if c.valid_share < MIN_VALID_SHARE:
        raise InputError(
            f"the {what} sub-scene has {c.valid_share:.1%} valid pixels ({valid}) of "
            f"{c.pixels}; expected at least {MIN_VALID_SHARE:.0%} (a blank, all-NaN or "
            f"mostly nodata image over the study area)", path=source, field="pixels")
    if c.relative_spread < MIN_RELATIVE_SPREAD:
        raise InputError(
            f"the {what} sub-scene is almost constant (mean {c.mean:.6g}, standard deviation "
            f"{c.std:.3g}: relative spread {c.relative_spread:.2e}); expected at least "
            f"{MIN_RELATIVE_SPREAD:g}", path=source, field="pixels")
    return c
