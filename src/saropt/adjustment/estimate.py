"""Multi-sensor block adjustment of the optical RPC to the SAR (paper 2.3, 3.4; Tables 3-4).

The SAR model is kept fixed: its geolocation (orbit, range timing) is far better than the
optical RPC's. Each SAR tie point is localized at a known height (the area's mean, or the
LiDAR / SRTM height of the point) with the SAR model and projected into the optical image
with the optical model; the difference to the measured optical point is explained by an
image-space bias of the optical model (Grodecki and Dial 2003; paper Eq. 33,
:class:`saropt.sensors.bias.ImageBias`, x = col, y = row)::

    shift:   drow = n0,                  dcol = m0                       (2 unknowns)
    affine:  drow = n0 + n1 x + n2 y,    dcol = m0 + m1 x + m2 y         (6 unknowns)

evaluated at the optical model's projection (x, y) = (col, row). The unknowns are solved by
iterative least squares in the Gauss-Markov model (paper Eqs. 38-41)::

    v = A dx - (l - f(x_k))                  (38) observation equations, residuals v
    dx = (A^T P A)^-1 A^T P (l - f(x_k))     (39) normal equations, x_{k+1} = x_k + dx
    sigma0^2 = v^T P v / (2n - u)            (40) a-posteriori variance of unit weight
    C_xx = sigma0^2 (A^T P A)^-1             (41) a-posteriori covariance of the unknowns

iterated until the update is below a tolerance; then the tie point with the largest
residual is dropped if it exceeds the threshold, and the adjustment is repeated, until no
used tie point exceeds it. Check points (Eq. 44) measure what the adjustment bought on the
ground: :func:`check_point_residuals`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from saropt.errors import ConvergenceError, InputError
from saropt.geodesy import geodetic_to_ecef
from saropt.sensors.bias import BiasCorrectedModel, ImageBias

log = logging.getLogger(__name__)

#: unknowns of each bias model, in ImageBias.as_vector order where they appear there
MODEL_PARAMETERS = {"shift": ("n0", "m0"), "affine": ("m0", "m1", "m2", "n0", "n1", "n2")}
#: default rejection threshold of a tie-point residual [px] (the paper drops gross errors)
DEFAULT_THRESHOLD_PX = 3.0
#: default bound on Gauss-Newton iterations per adjustment [-]
DEFAULT_MAX_ITER = 20
#: default convergence threshold on the image-space size of the update [px]
DEFAULT_TOL_PX = 1e-6
#: reciprocal condition number below which the normal matrix counts as singular [-]
SINGULAR_RCOND = 1e-12


@dataclass(frozen=True)
class AdjustmentResult:
    """Outcome of :func:`estimate_bias`.

    Attributes
    ----------
    model : 'shift' or 'affine'.
    bias : the estimated :class:`ImageBias` (apply to the optical model's projection).
    names : parameter names ('n0' = row shift [px], 'm0' = col shift [px], ...).
    params, std : (u,) estimates and their a-posteriori STDs (Eq. 41).
    sigma0_px : a-posteriori STD of unit weight (Eq. 40) [px].
    residual_row_px, residual_col_px : (n,) measured minus corrected prediction for every
        tie point, used or not [px].
    before_row_px, before_col_px : (n,) measured minus uncorrected prediction [px].
    used : (n,) bool, the tie points kept.
    iterations : Gauss-Newton iterations of the last solve.
    rejected_order : indices of the dropped tie points, in the order they were dropped.
    """

    model: str
    bias: ImageBias
    names: tuple[str, ...]
    params: np.ndarray
    std: np.ndarray
    sigma0_px: float
    residual_row_px: np.ndarray
    residual_col_px: np.ndarray
    before_row_px: np.ndarray
    before_col_px: np.ndarray
    used: np.ndarray
    iterations: int
    rejected_order: tuple[int, ...] = field(default=())

    @property
    def n_used(self) -> int:
        return int(np.count_nonzero(self.used))

    def param(self, name: str) -> tuple[float, float]:
        """(value, std) of a named parameter; 0, 0 for one the model does not have."""
        if name in self.names:
            i = self.names.index(name)
            return float(self.params[i]), float(self.std[i])
        return 0.0, 0.0

    @property
    def shift_row_px(self) -> float:
        return self.param("n0")[0]

    @property
    def shift_col_px(self) -> float:
        return self.param("m0")[0]

    def adjusted(self, base) -> BiasCorrectedModel:
        """``base`` (the optical model the tie points were predicted with), corrected."""
        return BiasCorrectedModel(base, self.bias)


def _bias_from(model: str, x: np.ndarray) -> ImageBias:
    if model == "shift":
        return ImageBias.shift(x[0], x[1])
    return ImageBias.affine(*x)


def _design(model: str, row, col) -> tuple[np.ndarray, np.ndarray]:
    """Rows of A for the row and the col observations of each point, (n, u) each."""
    n = row.size
    one, zero = np.ones(n), np.zeros(n)
    if model == "shift":
        return np.column_stack([one, zero]), np.column_stack([zero, one])
    # (m0, m1, m2, n0, n1, n2); dcol = m0 + m1 col + m2 row, drow = n0 + n1 col + n2 row
    a_row = np.column_stack([zero, zero, zero, one, col, row])
    a_col = np.column_stack([one, col, row, zero, zero, zero])
    return a_row, a_col


def _solve(model, pred_row, pred_col, meas_row, meas_col, w, x0, max_iter, tol_px):
    """Gauss-Newton (Eqs. 38-39) to convergence; returns x, N^-1, iterations."""
    a_row, a_col = _design(model, pred_row, pred_col)
    A = np.vstack([a_row, a_col])
    l = np.concatenate([meas_row - pred_row, meas_col - pred_col])  # noqa: E741 (paper notation)
    P = np.concatenate([w, w])
    N = A.T @ (A * P[:, None])
    if 1.0 / np.linalg.cond(N) < SINGULAR_RCOND:
        raise ConvergenceError(
            f"normal matrix of the {model} adjustment is singular (the tie points do not "
            "span the image: collinear or coincident); add tie points spread over the image")
    Ninv = np.linalg.inv(N)
    x = x0.copy()
    for it in range(1, max_iter + 1):
        dx = Ninv @ (A.T @ (P * (l - A @ x)))
        x = x + dx
        # size of the update in pixels over the tie points
        step_px = float(np.max(np.abs(A @ dx))) if A.size else 0.0
        if not np.all(np.isfinite(x)):
            break
        if step_px < tol_px:
            return x, Ninv, it
    raise ConvergenceError(
        f"{model} bias adjustment did not converge in {max_iter} iterations "
        f"(last update {step_px:.3g} px > tolerance {tol_px:g} px)")


def estimate_bias(pred_row, pred_col, meas_row, meas_col, *, model: str = "shift",
                  threshold_px: float = DEFAULT_THRESHOLD_PX,
                  max_iter: int = DEFAULT_MAX_ITER, tol_px: float = DEFAULT_TOL_PX,
                  sigma_px=None, robust_start: bool = False) -> AdjustmentResult:
    """Image-space bias of the optical model from tie points, with outlier removal.

    Parameters
    ----------
    pred_row, pred_col : (n,) tie points predicted in the optical image by the models
        (SAR localization at the point's height, optical projection) [px].
    meas_row, meas_col : (n,) the measured optical tie points [px].
    model : 'shift' (2 unknowns) or 'affine' (6, Eq. 33).
    threshold_px : a used tie point whose residual norm exceeds this is dropped (worst
        first, one at a time, re-adjusting after each) [px].
    max_iter, tol_px : Gauss-Newton bound and convergence threshold on the update [px].
    sigma_px : optional (n,) a-priori STDs of the measurements [px] (weights 1/sigma^2).
    robust_start : first drop every point farther than ``threshold_px`` from the median
        shift (for automatic tie points with many mismatches).

    Raises
    ------
    InputError : fewer tie points than unknowns, bad model name, shapes that differ.
    ConvergenceError : the iteration did not converge, the normal matrix is singular, or
        outlier removal left fewer tie points than unknowns.
    """
    if model not in MODEL_PARAMETERS:
        raise InputError(f"unknown bias model {model!r}; expected one of "
                         f"{sorted(MODEL_PARAMETERS)}", field="model")
    arrs = [np.ravel(np.asarray(a, dtype=np.float64)) for a in
            (pred_row, pred_col, meas_row, meas_col)]
    n = arrs[0].size
    if any(a.size != n for a in arrs):
        raise InputError(f"tie point arrays of different lengths {[a.size for a in arrs]}",
                         field="tie_points")
    pr, pc, mr, mc = arrs
    names = MODEL_PARAMETERS[model]
    u = len(names)
    if n < u:
        raise InputError(f"{n} tie point(s) for the {model} model with {u} unknowns; "
                         f"expected at least {u}", field="tie_points")
    if not all(np.all(np.isfinite(a)) for a in arrs):
        raise InputError("non-finite tie point coordinates", field="tie_points")
    w = np.ones(n) if sigma_px is None else 1.0 / np.asarray(sigma_px, dtype=np.float64) ** 2
    used = np.ones(n, dtype=bool)
    x = np.zeros(u)
    if robust_start:
        med = np.array([np.median(mr - pr), np.median(mc - pc)])
        used &= np.hypot(mr - pr - med[0], mc - pc - med[1]) <= threshold_px
        x = med if model == "shift" else np.array([med[1], 0, 0, med[0], 0, 0])
    rejected: list[int] = []
    while True:
        if used.sum() < u:
            raise ConvergenceError(
                f"outlier rejection (threshold {threshold_px} px) left {used.sum()} of {n} "
                f"tie points, fewer than the {u} unknowns of the {model} model")
        idx = np.flatnonzero(used)
        x, Ninv, iters = _solve(model, pr[idx], pc[idx], mr[idx], mc[idx], w[idx], x,
                                max_iter, tol_px)
        bias = _bias_from(model, x)
        cr, cc = bias.apply(pr, pc)
        vr, vc = mr - cr, mc - cc
        norm = np.hypot(vr, vc)
        worst = idx[np.argmax(norm[idx])]
        if norm[worst] > threshold_px and used.sum() > u:
            used[worst] = False
            rejected.append(int(worst))
            log.info("tie point %d dropped: residual %.3f px > %.3f px", worst, norm[worst],
                     threshold_px)
            continue
        if norm[worst] > threshold_px:
            raise ConvergenceError(
                f"tie point {worst} keeps a residual of {norm[worst]:.3f} px > threshold "
                f"{threshold_px} px with only {used.sum()} tie points left for {u} unknowns")
        break
    redundancy = 2 * used.sum() - u
    vtpv = float(np.sum(w[used] * (vr[used] ** 2 + vc[used] ** 2)))
    sigma0 = float(np.sqrt(vtpv / redundancy)) if redundancy > 0 else float("nan")
    std = sigma0 * np.sqrt(np.diag(Ninv)) if redundancy > 0 else np.full(u, np.nan)
    log.info("%s adjustment: %s = %s px, sigma0 %.3f px, %d of %d tie points", model,
             names, np.round(x, 4), sigma0, used.sum(), n)
    return AdjustmentResult(model, bias, names, x, std, sigma0, vr, vc, mr - pr, mc - pc,
                            used, iters, tuple(rejected))


def combine_groups(groups, *, model: str = "shift", threshold_px: float = DEFAULT_THRESHOLD_PX,
                   max_iter: int = DEFAULT_MAX_ITER, tol_px: float = DEFAULT_TOL_PX
                   ) -> tuple[AdjustmentResult, list[np.ndarray]]:
    """One adjustment from several groups of tie points (e.g. manual and automatic).

    Each group enters with the points its own adjustment kept and the weight 1 / sigma0^2
    of that adjustment (Eq. 40): one step of Helmert's variance component estimation, so a
    group measured with half the noise counts four times as much per point.

    Parameters
    ----------
    groups : sequence of (pred_row, pred_col, meas_row, meas_col, AdjustmentResult): the
        (n_g,) predicted and measured optical points of each group [px] and the result of
        :func:`estimate_bias` on that group alone (its ``used`` and ``sigma0_px``).
    model, threshold_px, max_iter, tol_px : as :func:`estimate_bias`; the threshold applies
        to the joint residuals [px].

    Returns
    -------
    (joint AdjustmentResult over the concatenated kept points, its sigma0 in units of the
    a-priori weights (near 1 when the groups' noise estimates hold), list with each group's
    indices into its own arrays of the points that entered).
    """
    cols: list[list[np.ndarray]]
    cols, sig, kept = [[], [], [], []], [], []
    for pr, pc, mr, mc, res in groups:
        s0 = float(res.sigma0_px)
        if not (np.isfinite(s0) and s0 > 0):
            raise InputError("a tie-point group without a positive a-posteriori sigma0 "
                             f"({s0}) cannot be weighted", field="tie_points")
        idx = np.flatnonzero(res.used)
        kept.append(idx)
        for k, a in enumerate((pr, pc, mr, mc)):
            cols[k].append(np.asarray(a, dtype=np.float64)[idx])
        sig.append(np.full(idx.size, s0))
    pr, pc, mr, mc = (np.concatenate(c) for c in cols)
    res = estimate_bias(pr, pc, mr, mc, model=model, threshold_px=threshold_px,
                        max_iter=max_iter, tol_px=tol_px, sigma_px=np.concatenate(sig))
    return res, kept


def predict_in_optical(sar_model, opt_model, sar_row, sar_col, heights, *, extrapolate=True):
    """SAR points localized at ``heights`` [m] (SAR model) and projected into the optical.

    Returns (opt_row, opt_col, lon, lat), arrays of the broadcast shape.
    """
    from saropt.epipolar import projection_kwargs

    r, c, h = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64)
                                    for a in (sar_row, sar_col, heights)))
    lon, lat = sar_model.localize(r, c, h, **projection_kwargs(sar_model.localize, extrapolate))
    orow, ocol = opt_model.project(lon, lat, h, **projection_kwargs(opt_model.project, extrapolate))
    return np.asarray(orow), np.asarray(ocol), lon, lat


def adjust_optical_rpc(sar_model, opt_model, sar_row, sar_col, opt_row, opt_col, heights,
                       **kwargs):
    """Block adjustment with the SAR fixed: predict, then :func:`estimate_bias`.

    Parameters
    ----------
    sar_model, opt_model : SensorModels (the optical one usually an RPCModel).
    sar_row, sar_col, opt_row, opt_col : (n,) tie points [px].
    heights : (n,) or scalar height of each tie point [m above the ellipsoid].
    kwargs : passed to :func:`estimate_bias` (model, threshold_px, max_iter, tol_px, ...).

    Returns
    -------
    (adjusted model :class:`BiasCorrectedModel`, :class:`AdjustmentResult`)
    """
    pr, pc, _, _ = predict_in_optical(sar_model, opt_model, sar_row, sar_col, heights)
    res = estimate_bias(pr, pc, opt_row, opt_col, **kwargs)
    return res.adjusted(opt_model), res


# ------------------------------------------------------------------------ check points
@dataclass(frozen=True)
class CheckResiduals:
    """Eq. 44 residuals of check points: SAR and optical points localized at one height.

    Attributes
    ----------
    d_east_m, d_north_m : (n,) optical minus SAR ground position [m].
    distance_m : (n,) horizontal distance, Eq. 44: sqrt(dE^2 + dN^2) [m].
    row_px, col_px : (n,) measured optical point minus the SAR point projected [px].
    """

    d_east_m: np.ndarray
    d_north_m: np.ndarray
    distance_m: np.ndarray
    row_px: np.ndarray
    col_px: np.ndarray

    def stats(self) -> dict:
        d = self.distance_m
        return {
            "count": int(d.size), "mean_m": float(np.mean(d)), "max_m": float(np.max(d)),
            "rmse_m": float(np.sqrt(np.mean(d**2))),
            "rmse_east_m": float(np.sqrt(np.mean(self.d_east_m**2))),
            "rmse_north_m": float(np.sqrt(np.mean(self.d_north_m**2))),
            "rmse_row_px": float(np.sqrt(np.mean(self.row_px**2))),
            "rmse_col_px": float(np.sqrt(np.mean(self.col_px**2))),
        }


def check_point_residuals(sar_model, opt_model, sar_row, sar_col, opt_row, opt_col,
                          heights) -> CheckResiduals:
    """Paper Eq. 44: horizontal distance between the SAR and the optical check point.

    Both image points are localized at the check point's height (from the LiDAR) with
    their own model; the distance is measured in the local east-north plane.
    """
    from saropt.epipolar import projection_kwargs

    r, c, orow, ocol, h = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in
                                               (sar_row, sar_col, opt_row, opt_col, heights)))
    lon_s, lat_s = sar_model.localize(r, c, h, **projection_kwargs(sar_model.localize, True))
    lon_o, lat_o = opt_model.localize(orow, ocol, h, **projection_kwargs(opt_model.localize, True))
    xs = np.stack(geodetic_to_ecef(lon_s, lat_s, h), -1)
    xo = np.stack(geodetic_to_ecef(lon_o, lat_o, h), -1)
    lo, la = np.radians(lon_s), np.radians(lat_s)
    e = np.stack([-np.sin(lo), np.cos(lo), np.zeros_like(lo)], -1)
    nn = np.stack([-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)], -1)
    d = xo - xs
    de, dn = np.sum(d * e, -1), np.sum(d * nn, -1)
    pr, pc = opt_model.project(lon_s, lat_s, h, **projection_kwargs(opt_model.project, True))
    return CheckResiduals(de, dn, np.hypot(de, dn), orow - pr, ocol - pc)


# ------------------------------------------------------------------------ tables
def residual_stats(row_px, col_px) -> dict:
    """Mean, STD, MAD (median absolute deviation from the median), min, max per axis [px]."""
    out = {}
    for axis, v in (("row", np.asarray(row_px, float)), ("col", np.asarray(col_px, float))):
        out[axis] = {
            "mean": float(np.mean(v)), "std": float(np.std(v, ddof=1)) if v.size > 1 else 0.0,
            "mad": float(np.median(np.abs(v - np.median(v)))), "min": float(np.min(v)),
            "max": float(np.max(v)),
        }
    return out


def table3_rows(result: AdjustmentResult, *, sar_label: str = "SAR",
                opt_label: str = "optical") -> list[dict]:
    """Table 3 rows: per sensor the bias coefficients with STD, and the tie-point residual
    statistics (used tie points, after the adjustment) in rows and columns [px]."""
    rows = [{"sensor": sar_label, "item": "bias (fixed)", "row_px": 0.0, "col_px": 0.0}]
    pairs = [("n0", "m0", "shift")]
    if result.model == "affine":
        pairs += [("n1", "m1", "coefficient of col"), ("n2", "m2", "coefficient of row")]
    for rn, cn, label in pairs:
        (vr, sr), (vc, sc) = result.param(rn), result.param(cn)
        rows.append({"sensor": opt_label, "item": f"bias {label} ({rn} / {cn})",
                     "row_px": vr, "col_px": vc})
        rows.append({"sensor": opt_label, "item": f"STD {label} ({rn} / {cn})",
                     "row_px": sr, "col_px": sc})
    u = result.used
    st = residual_stats(result.residual_row_px[u], result.residual_col_px[u])
    for k in ("mean", "std", "mad", "min", "max"):
        rows.append({"sensor": opt_label, "item": f"tie-point residual {k.upper()}",
                     "row_px": st["row"][k], "col_px": st["col"][k]})
    rows.append({"sensor": opt_label, "item": "tie points used",
                 "row_px": result.n_used, "col_px": result.n_used})
    rows.append({"sensor": opt_label, "item": "sigma0 (Eq. 40)",
                 "row_px": result.sigma0_px, "col_px": result.sigma0_px})
    return rows


def table4_rows(before: CheckResiduals, after: CheckResiduals) -> list[dict]:
    """Table 4 rows: Eq. 44 check-point residuals before and after the adjustment [m]."""
    out = []
    for label, r in (("before", before), ("after", after)):
        s = r.stats()
        out.append({"adjustment": label, "count": s["count"], "mean_m": s["mean_m"],
                    "max_m": s["max_m"], "rmse_m": s["rmse_m"],
                    "rmse_east_m": s["rmse_east_m"], "rmse_north_m": s["rmse_north_m"],
                    "rmse_row_px": s["rmse_row_px"], "rmse_col_px": s["rmse_col_px"]})
    return out
