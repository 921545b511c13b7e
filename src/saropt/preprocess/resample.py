"""Paper-like preprocessing (paper 3.1), for real and synthetic products alike.

Both images are resampled to ``pixel_spacing_m`` on the ground (SAR: azimuth spacing on the
ground, slant-range spacing ``pixel_spacing_m * sin(incidence)`` so that a column is one
ground metre; optical: along both image axes at the scene centre) and cropped to the study
sub-scene centred on the study centre, in one resampling step: new pixel (k, l) takes the old
image at (row_start + row_step k, col_start + col_step l). The sensor models follow exactly:

- range-Doppler: first_line_time += row_start * line_interval, line_interval *= row_step,
  near_range += col_start * range_spacing, range_spacing *= col_step;
- RPC: LINE_OFF' = (LINE_OFF - row_start) / row_step, LINE_SCALE' = LINE_SCALE / row_step,
  and the same for SAMP.

Downsampling is anti-aliased by a Gaussian of sigma 0.5 sqrt(step^2 - 1) old pixels before
bilinear interpolation; SAR is resampled in intensity. The SAR speckle filter is OpenCV's
non-local means (Buades et al. 2005) on the log amplitude, where speckle is additive with a
standard deviation of about 0.56 (single look), so ``h`` is given in log-amplitude units.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from saropt.errors import InputError
from saropt.geodesy import lonlat_to_utm, utm_epsg

log = logging.getLogger(__name__)

#: half-distance of the pixel pairs that measure ground spacing at the centre [px]
SPACING_PROBE_PX = 10.0
#: percentiles of the log amplitude mapped onto 0..255 for the 8-bit NL-means [%]
NLM_RANGE_PERCENT = (0.1, 99.9)


@dataclass(frozen=True)
class ResampleGrid:
    """New pixel (k, l) samples the old image at (row_start + row_step k, col_start + col_step l)."""

    row_start: float
    row_step: float
    col_start: float
    col_step: float
    shape: tuple[int, int]

    def to_old(self, row, col):
        return (self.row_start + self.row_step * np.asarray(row, float),
                self.col_start + self.col_step * np.asarray(col, float))

    def to_new(self, row, col):
        return ((np.asarray(row, float) - self.row_start) / self.row_step,
                (np.asarray(col, float) - self.col_start) / self.col_step)

    def to_dict(self):
        return {"row_start": self.row_start, "row_step": self.row_step,
                "col_start": self.col_start, "col_step": self.col_step,
                "shape": list(self.shape)}


def centred_grid(centre_rc, steps, shape) -> ResampleGrid:
    """Grid of ``shape`` whose central pixel ((n - 1) / 2) falls on ``centre_rc`` (old px)."""
    (r, c), (fr, fc), (rows, cols) = centre_rc, steps, shape
    return ResampleGrid(float(r - fr * (rows - 1) / 2), float(fr), float(c - fc * (cols - 1) / 2),
                        float(fc), (int(rows), int(cols)))


def check_inside(grid: ResampleGrid, old_shape, what: str, path=None) -> None:
    """Raise InputError when the sub-scene reaches outside the old image."""
    r0, c0 = grid.to_old(0, 0)
    r1, c1 = grid.to_old(grid.shape[0] - 1, grid.shape[1] - 1)
    lo_r, hi_r = min(r0, r1), max(r0, r1)
    lo_c, hi_c = min(c0, c1), max(c0, c1)
    if lo_r < -0.5 or lo_c < -0.5 or hi_r > old_shape[0] - 0.5 or hi_c > old_shape[1] - 0.5:
        raise InputError(
            f"the {grid.shape[0]} x {grid.shape[1]} px study sub-scene spans rows "
            f"{lo_r:.0f}..{hi_r:.0f}, cols {lo_c:.0f}..{hi_c:.0f} of the {what} image of "
            f"{old_shape[0]} x {old_shape[1]} px: the image does not cover the study area "
            "(check centre / study size of the area file)", path=path, field="study")


def _ground_distance(model, r0, c0, r1, c1, h) -> float:
    lon, lat = model.localize(np.array([r0, r1], float), np.array([c0, c1], float),
                              np.array([h, h], float))
    epsg = utm_epsg(float(lon[0]), float(lat[0]))
    e, n = lonlat_to_utm(lon, lat, epsg)
    return float(np.hypot(e[1] - e[0], n[1] - n[0]))


def optical_steps(model, centre_rc, spacing_m: float, h: float):
    """(row_step, col_step) [old px per new px] giving ``spacing_m`` at the image centre."""
    r, c = centre_rc
    d = SPACING_PROBE_PX
    g_row = _ground_distance(model, r - d, c, r + d, c, h) / (2 * d)
    g_col = _ground_distance(model, r, c - d, r, c + d, h) / (2 * d)
    return spacing_m / g_row, spacing_m / g_col


def sar_steps(model, centre_rc, spacing_m: float, h: float):
    """(row_step, col_step) for a range-Doppler model: azimuth on the ground, slant range
    ``spacing_m * sin(incidence)``."""
    r, c = centre_rc
    d = SPACING_PROBE_PX
    g_row = _ground_distance(model, r - d, c, r + d, c, h) / (2 * d)
    inc = np.radians(float(model.incidence_angle(r, c, h)))
    return spacing_m / g_row, spacing_m * np.sin(inc) / model.range_pixel_spacing_m


def resampled_sar_model(model, grid: ResampleGrid):
    """The range-Doppler model of the resampled, cropped SAR image."""
    from saropt.sensors.range_doppler import RangeDopplerModel

    if model.ground_range is not None or model.doppler_centroid is not None:
        raise InputError("only zero-Doppler slant-range SAR products can be preprocessed",
                         field="sar_annotation")
    return RangeDopplerModel(
        model.orbit, first_line_time=model.first_line_time + grid.row_start * model.line_interval,
        line_interval=model.line_interval * grid.row_step, rows=grid.shape[0], cols=grid.shape[1],
        wavelength_m=model.wavelength_m,
        near_range_m=model.near_range_m + grid.col_start * model.range_pixel_spacing_m,
        range_pixel_spacing_m=model.range_pixel_spacing_m * grid.col_step,
        look_side=model.look_side, height_range=model.height_range)


def resampled_rpc(rpc, grid: ResampleGrid):
    """The RPC of the resampled, cropped optical image."""
    from saropt.sensors.rpc import RPCModel

    d = rpc.to_gdal()
    d.update({"LINE_OFF": (rpc.line_off - grid.row_start) / grid.row_step,
              "LINE_SCALE": rpc.line_scale / grid.row_step,
              "SAMP_OFF": (rpc.samp_off - grid.col_start) / grid.col_step,
              "SAMP_SCALE": rpc.samp_scale / grid.col_step})
    return RPCModel.from_gdal(d, shape=grid.shape, height_range=rpc.height_range)


def antialias_sigmas(grid: ResampleGrid) -> tuple[float, float]:
    """(row, col) sigma [old px] of the Gaussian applied before bilinear sampling."""
    sr = 0.5 * np.sqrt(max(grid.row_step ** 2 - 1.0, 0.0))
    sc = 0.5 * np.sqrt(max(grid.col_step ** 2 - 1.0, 0.0))
    return float(sr), float(sc)


def antialias(image: np.ndarray, sigmas: tuple[float, float]) -> np.ndarray:
    """The float32 image blurred by ``sigmas`` (row, col) [px]; as it is when both are tiny."""
    img = np.asarray(image, np.float32)
    sr, sc = sigmas
    if sr > 0.05 or sc > 0.05:
        img = cv2.GaussianBlur(img, (0, 0), sigmaX=max(sc, 1e-3), sigmaY=max(sr, 1e-3))
    return img


def sample_rows(image: np.ndarray, grid: ResampleGrid, k0: int, k1: int, row0: int = 0, *,
                fill: float = 0.0) -> np.ndarray:
    """Bilinear samples (float32, (k1 - k0, cols)) of new rows ``k0:k1`` from the float32
    ``image`` whose first row is row ``row0`` of the old image; outside it ``fill``."""
    cols = grid.shape[1]
    rr, cc = grid.to_old(np.arange(k0, k1, dtype=np.float64)[:, None],
                         np.arange(cols, dtype=np.float64)[None, :])
    mr = np.broadcast_to(rr, (k1 - k0, cols)).astype(np.float32)
    if row0:
        mr -= np.float32(row0)  # exact in float32: the map moves by whole pixels
    mc = np.broadcast_to(cc, (k1 - k0, cols)).astype(np.float32)
    return cv2.remap(image, mc, mr, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                     borderValue=float(fill))


def resample(image: np.ndarray, grid: ResampleGrid, *, fill: float = 0.0) -> np.ndarray:
    """Anti-aliased bilinear resampling of ``image`` onto ``grid`` (float32).

    The whole-image path; :func:`saropt.preprocess.strips.resample_rows` gives the
    same values, bit for bit, from a window of rows.
    """
    img = antialias(image, antialias_sigmas(grid))
    return sample_rows(img, grid, 0, grid.shape[0], fill=fill)


def log_amplitude(amplitude: np.ndarray, min_positive: float) -> np.ndarray:
    """ln of the amplitude (float64), pixels <= 0 taking ``min_positive`` [ln DN]."""
    a = np.asarray(amplitude, np.float64)
    return np.log(np.where(a > 0, a, min_positive))


def nlmeans_on_log(la: np.ndarray, lo: float, span: float, *, h: float, patch_px: int,
                   search_px: int) -> np.ndarray:
    """OpenCV's 8-bit non-local means of the log amplitude ``la``, ``lo .. lo + span``
    mapped onto 0..255; returns the amplitude (float32)."""
    t = np.subtract(la, lo)  # the steps of clip(round((la - lo) / span * 255), 0, 255), in place
    t /= span
    t *= 255.0
    u8 = np.clip(np.round(t, out=t), 0, 255, out=t).astype(np.uint8)
    del t
    out = cv2.fastNlMeansDenoising(u8, None, h=float(h) * 255.0 / span,
                                   templateWindowSize=int(patch_px), searchWindowSize=int(search_px))
    e = out.astype(np.float64)  # exp(lo + out / 255 * span), in place
    e /= 255.0
    e *= span
    np.add(lo, e, out=e)
    return np.exp(e, out=e).astype(np.float32)


def nlmeans_reach_px(patch_px: int, search_px: int) -> int:
    """Farthest pixel [px] that one output pixel of the non-local means reads."""
    return int(search_px) // 2 + int(patch_px) // 2


def nlmeans_log_amplitude(amplitude: np.ndarray, *, h: float, patch_px: int,
                          search_px: int) -> np.ndarray:
    """Non-local means on the log amplitude (8-bit OpenCV kernel); returns amplitude."""
    a = np.asarray(amplitude, np.float64)
    pos = a > 0
    if not pos.any():
        return np.asarray(amplitude, np.float32)
    la = log_amplitude(a, a[pos].min())
    lo, hi = np.percentile(la, NLM_RANGE_PERCENT)
    span = max(hi - lo, 1e-6)
    return nlmeans_on_log(la, lo, span, h=h, patch_px=patch_px, search_px=search_px)


def transform_points(table, sar_grid: ResampleGrid, opt_grid: ResampleGrid):
    """Tie / check points (and their truth_* columns) in the new image geometries."""
    from saropt.io.points import PointTable

    sr, sc = sar_grid.to_new(table.sar_row, table.sar_col)
    orr, oc = opt_grid.to_new(table.opt_row, table.opt_col)
    extra = dict(table.extra)
    for img, grid in (("sar", sar_grid), ("opt", opt_grid)):
        kr, kc = f"truth_{img}_row", f"truth_{img}_col"
        if kr in extra and kc in extra:
            extra[kr], extra[kc] = grid.to_new(extra[kr], extra[kc])
    return PointTable(table.ids, sr, sc, orr, oc, extra)


def speckle_cv(amplitude: np.ndarray, window: int = 15) -> float:
    """Median over windows of the amplitude coefficient of variation (std / mean) [-].

    On a single-look image the most homogeneous windows approach sqrt(4 / pi - 1) = 0.52;
    the median over all windows is larger where texture and edges are mixed in.
    """
    a = np.asarray(amplitude, np.float64)
    m = cv2.blur(a, (window, window))
    m2 = cv2.blur(a * a, (window, window))
    cv = np.sqrt(np.maximum(m2 - m * m, 0)) / np.maximum(m, 1e-12)
    return float(np.median(cv[window:-window:window, window:-window:window]))
