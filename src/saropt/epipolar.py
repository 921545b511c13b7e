"""SAR-optical epipolar curves and the paper's analyses of them (paper 2.2, 3.3; Figs 9-14).

A pixel of one image, localized at every height of a range and projected into the other
image, traces its *epipolar curve* there (:func:`trace_epipolar_curve`). For SAR-optical
pairs the curve is not a straight line, but nearly one over a city's height range:

- :func:`fit_curve` fits a polynomial (degree 1 or 2) across the curve's principal
  direction and returns the signed residuals (Fig 11; paper: linear residuals -0.25 to
  0.1 px, quadratic ones far below 0.01 px over 0-1200 m).
- :func:`conjugacy` takes two points of the optical curve of a SAR pixel, traces both back
  into the SAR and compares the two SAR curves: their cross-axis difference (Fig 13) and
  the difference of their slopes (Fig 14). Conjugate curves coincide: a SAR-optical pair can
  be matched along curves without resampling to normal images.
- :func:`fit_eq32` fits the analytic SAR-image curve of an optical ray, paper Eq. 32::

      gamma * y = sqrt(F2 x^2 + F1 x + F0) - R0

  (x: SAR row (azimuth) [px], y: SAR col (range) [px], gamma: range pixel spacing [m],
  R0: near range [m]) and returns its residual.

All functions work on any :class:`~saropt.sensors.base.SensorModel`.
"""

from __future__ import annotations

import inspect
import logging
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from saropt.errors import InputError

log = logging.getLogger(__name__)

#: the paper's height range and step for the epipolar analyses [m] (3.3: 0-1200 m, 10 m)
PAPER_HEIGHTS_M = np.arange(0.0, 1200.0 + 1e-9, 10.0)
#: search interval of log10 of R0/gamma [px] when Eq. 32 is fitted with R0 unknown
EQ32_LOG_R0_PX_RANGE = (0.0, 9.0)


def projection_kwargs(fn, extrapolate: bool) -> dict:
    """``check_validity=False`` for models whose method accepts it, when extrapolating."""
    if not extrapolate:
        return {}
    params = inspect.signature(fn).parameters
    if "check_validity" in params or any(p.kind == p.VAR_KEYWORD for p in params.values()):
        return {"check_validity": False}
    return {}


@dataclass(frozen=True)
class EpipolarCurve:
    """The epipolar curve of reference pixel(s) in the other image.

    Attributes
    ----------
    heights : (H,) heights above the ellipsoid [m].
    ref_row, ref_col : the reference pixel(s), shape S (any broadcast shape) [px].
    lon, lat : (S..., H) ground points [deg].
    row, col : (S..., H) the curve in the other image [px].
    """

    heights: np.ndarray
    ref_row: np.ndarray
    ref_col: np.ndarray
    lon: np.ndarray
    lat: np.ndarray
    row: np.ndarray
    col: np.ndarray


def trace_epipolar_curve(ref_model, other_model, row, col, heights, *, extrapolate=False):
    """Localize reference pixel(s) at each height and project into the other image.

    Parameters
    ----------
    ref_model, other_model : SensorModel of the reference image and of the other image.
    row, col : reference pixel(s) [px], scalars or arrays broadcasting to shape S.
    heights : (H,) heights above the ellipsoid [m].
    extrapolate : pass ``check_validity=False`` to models that take it (RPCs), to trace
        beyond a fitted validity box.

    Returns
    -------
    EpipolarCurve with (S..., H) arrays.
    """
    h = np.atleast_1d(np.asarray(heights, dtype=np.float64))
    if h.ndim != 1 or h.size < 2:
        raise InputError(f"expected a 1-D array of >= 2 heights, got shape {h.shape}",
                         field="heights")
    r, c = np.broadcast_arrays(np.asarray(row, dtype=np.float64),
                               np.asarray(col, dtype=np.float64))
    rr, cc, hh = np.broadcast_arrays(r[..., None], c[..., None], h)
    lon, lat = ref_model.localize(rr, cc, hh, **projection_kwargs(ref_model.localize, extrapolate))
    orow, ocol = other_model.project(lon, lat, hh, **projection_kwargs(other_model.project, extrapolate))
    return EpipolarCurve(h, r, c, lon, lat, np.asarray(orow), np.asarray(ocol))


# ---------------------------------------------------------------------------- curve fits
@dataclass(frozen=True)
class CurveFit:
    """Polynomial fit across a curve's principal direction.

    Attributes
    ----------
    degree : 1 (line) or 2 (parabola).
    origin : (row, col) [px] of the frame origin (the curve's centroid).
    direction : unit (drow, dcol) of the principal direction.
    along : (H,) coordinate along the direction [px].
    coeffs : polynomial coefficients of the cross coordinate in ``along`` (highest first).
    residual_px : (H,) signed cross-direction residuals, curve minus fit [px].
    """

    degree: int
    origin: tuple[float, float]
    direction: tuple[float, float]
    along: np.ndarray
    coeffs: np.ndarray
    residual_px: np.ndarray

    @property
    def max_abs_px(self) -> float:
        return float(np.max(np.abs(self.residual_px)))

    @property
    def rms_px(self) -> float:
        return float(np.sqrt(np.mean(self.residual_px**2)))


def curve_frame(row, col):
    """Centroid and principal direction (SVD) of a 2-D curve; (origin, unit direction)."""
    pts = np.column_stack([np.ravel(row), np.ravel(col)])
    origin = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - origin, full_matrices=False)
    d = vt[0]
    # orient the direction from the first point to the last, so 'along' grows with height
    if np.dot(pts[-1] - pts[0], d) < 0:
        d = -d
    return origin, d


def fit_curve(row, col, degree: int) -> CurveFit:
    """Least-squares polynomial of the cross coordinate in the along coordinate (Fig 11).

    The frame is the curve's centroid and principal direction, so the residuals are
    distances across the curve in pixels, whatever the curve's orientation in the image.
    """
    row, col = np.ravel(row).astype(np.float64), np.ravel(col).astype(np.float64)
    if row.size < degree + 2:
        raise InputError(f"expected more than {degree + 1} curve points, got {row.size}",
                         field="curve")
    origin, d = curve_frame(row, col)
    n = np.array([-d[1], d[0]])
    rel = np.column_stack([row, col]) - origin
    u, v = rel @ d, rel @ n
    coeffs = np.polyfit(u, v, degree)
    res = v - np.polyval(coeffs, u)
    return CurveFit(degree, (float(origin[0]), float(origin[1])), (float(d[0]), float(d[1])),
                    u, coeffs, res)


# ---------------------------------------------------------------------------- conjugacy
@dataclass(frozen=True)
class Conjugacy:
    """Two optical points of a SAR pixel's curve, traced back into the SAR (Figs 12-14).

    Attributes
    ----------
    sar_curve : (H,) optical curve of the SAR pixel, as :class:`EpipolarCurve`.
    pick_heights : (2,) heights [m] of the two chosen optical points.
    back : the two SAR curves (an EpipolarCurve of shape (2, H)).
    axis : 'row' or 'col': the SAR axis along which the curves run (the larger extent);
        differences are taken in the other axis at equal values of this one.
    along : (K,) common values of ``axis`` where both curves exist [px].
    cross_diff_px : (K,) curve 2 minus curve 1 in the cross axis (Fig 13) [px].
    slope_diff : (K,) difference of d(cross)/d(along) of the two curves (Fig 14) [-].
    """

    sar_curve: EpipolarCurve
    pick_heights: np.ndarray
    back: EpipolarCurve
    axis: str
    along: np.ndarray
    cross_diff_px: np.ndarray
    slope_diff: np.ndarray

    @property
    def cross_axis(self) -> str:
        return "col" if self.axis == "row" else "row"

    @property
    def max_abs_diff_px(self) -> float:
        return float(np.max(np.abs(self.cross_diff_px)))

    @property
    def max_abs_slope_diff(self) -> float:
        return float(np.max(np.abs(self.slope_diff)))


def conjugacy(sar_model, opt_model, row, col, heights, pick_heights=None, *,
              extrapolate=False, samples: int = 200) -> Conjugacy:
    """Trace a SAR pixel into the optical image, two of its points back into the SAR.

    Parameters
    ----------
    sar_model, opt_model : SensorModels of the SAR and the optical image.
    row, col : the SAR pixel [px] (scalars).
    heights : (H,) heights [m] of all curves.
    pick_heights : the two heights [m] whose optical points are traced back; default the
        heights at 1/4 and 3/4 of the range.
    samples : number of common along-axis values where the two SAR curves are compared.
    """
    h = np.asarray(heights, dtype=np.float64)
    if pick_heights is None:
        pick_heights = (h.min() + 0.25 * np.ptp(h), h.min() + 0.75 * np.ptp(h))
    ph = np.asarray(pick_heights, dtype=np.float64)
    fwd = trace_epipolar_curve(sar_model, opt_model, row, col, h, extrapolate=extrapolate)
    # the two optical points: the SAR pixel localized at the two heights
    lon, lat = sar_model.localize(np.full(2, row, float), np.full(2, col, float), ph,
                                  **projection_kwargs(sar_model.localize, extrapolate))
    qr, qc = opt_model.project(lon, lat, ph, **projection_kwargs(opt_model.project, extrapolate))
    back = trace_epipolar_curve(opt_model, sar_model, qr, qc, h, extrapolate=extrapolate)
    ext = [np.ptp(back.row[0]), np.ptp(back.col[0])]
    axis = "row" if ext[0] >= ext[1] else "col"
    a1, a2 = (back.row if axis == "row" else back.col)
    b1, b2 = (back.col if axis == "row" else back.row)
    lo = max(a1.min(), a2.min())
    hi = min(a1.max(), a2.max())
    if not hi > lo:
        raise InputError("the two back-traced SAR curves do not overlap along "
                         f"{axis}; widen the height range", field="heights")
    along = np.linspace(lo, hi, samples)

    def interp(a, b, x):
        order = np.argsort(a)
        return np.interp(x, a[order], b[order])

    def slope(a, b, x):
        order = np.argsort(a)
        s = np.gradient(b[order], a[order], edge_order=2)
        return np.interp(x, a[order], s)

    diff = interp(a2, b2, along) - interp(a1, b1, along)
    sdiff = slope(a2, b2, along) - slope(a1, b1, along)
    return Conjugacy(fwd, ph, back, axis, along, diff, sdiff)


# ---------------------------------------------------------------------------- Eq. 32
@dataclass(frozen=True)
class Eq32Fit:
    """Fit of paper Eq. 32 in pixel units: y = sqrt(a x^2 + b x + c) - d.

    With gamma the range pixel spacing [m] and R0 the near range [m]: a = F2/gamma^2,
    b = F1/gamma^2, c = F0/gamma^2, d = R0/gamma. ``x0`` is subtracted from x before the
    fit (conditioning), i.e. the polynomial is in (x - x0).

    Attributes
    ----------
    a, b, c, d : coefficients [px^2, px^2, px^2, px].
    x0 : centring of x [px].
    r0_known : whether d was given (from the rigorous model) or estimated.
    residual_px : (H,) y(curve) - y(fit) [px].
    normal_residual_px : (H,) the same across the curve: residual / sqrt(1 + (dy/dx)^2).
    """

    a: float
    b: float
    c: float
    d: float
    x0: float
    r0_known: bool
    residual_px: np.ndarray
    normal_residual_px: np.ndarray

    def __call__(self, x):
        u = np.asarray(x, dtype=np.float64) - self.x0
        return np.sqrt(self.a * u**2 + self.b * u + self.c) - self.d

    @property
    def max_abs_px(self) -> float:
        return float(np.max(np.abs(self.residual_px)))

    @property
    def max_abs_normal_px(self) -> float:
        return float(np.max(np.abs(self.normal_residual_px)))


def _eq32_linear(u, y, d):
    """(a, b, c) and the y residuals of (y + d)^2 = a u^2 + b u + c for a given d."""
    A = np.column_stack([u**2, u, np.ones_like(u)])
    t = (y + d) ** 2
    scale = np.abs(A).max(axis=0)
    scale[scale == 0] = 1.0
    sol, *_ = np.linalg.lstsq(A / scale, t, rcond=None)
    a, b, c = sol / scale
    q = a * u**2 + b * u + c
    yfit = np.sqrt(np.maximum(q, 0.0)) - d
    return (a, b, c), y - yfit


def fit_eq32(x, y, r0_px: float | None = None) -> Eq32Fit:
    """Fit paper Eq. 32 to a SAR-image epipolar curve (x = SAR row, y = SAR col).

    Parameters
    ----------
    x, y : (H,) the curve in the SAR image [px]: azimuth (row) and range (col).
    r0_px : R0 / gamma, the near range in range pixels (from the rigorous SAR model:
        ``near_range_m / range_pixel_spacing_m``). With it the fit is linear in
        (F2, F1, F0); without it R0 is estimated too (1-D search of the linear fit's
        residual over log10(R0/gamma) in :data:`EQ32_LOG_R0_PX_RANGE`).
    """
    x = np.ravel(x).astype(np.float64)
    y = np.ravel(y).astype(np.float64)
    if x.size < 5:
        raise InputError(f"expected >= 5 curve points, got {x.size}", field="curve")
    x0 = float(x.mean())
    u = x - x0
    known = r0_px is not None
    if r0_px is not None:
        d = float(r0_px)
    else:
        # y + d must stay positive: d beyond -min(y)
        lo = max(EQ32_LOG_R0_PX_RANGE[0], np.log10(max(1.0, -y.min() + 1.0)))

        def cost(logd):
            return float(np.sum(_eq32_linear(u, y, 10.0**logd)[1] ** 2))

        opt = minimize_scalar(cost, bounds=(lo, EQ32_LOG_R0_PX_RANGE[1]), method="bounded",
                              options={"xatol": 1e-6})
        d = float(10.0**opt.x)
    (a, b, c), res = _eq32_linear(u, y, d)
    q = np.maximum(a * u**2 + b * u + c, 1e-300)
    dydx = (2 * a * u + b) / (2 * np.sqrt(q))
    normal = res / np.sqrt(1.0 + dydx**2)
    return Eq32Fit(float(a), float(b), float(c), d, x0, known, res, normal)
