"""Terrain-independent RPC fitting to any rigorous sensor model (paper 2.1, 3.2, Table 2).

The rigorous model (range-Doppler SAR, pushbroom optical, or anything implementing
:class:`saropt.sensors.base.SensorModel`) is sampled on a cube of virtual ground control
points (VGCPs): an n x n grid over the image at m height layers spanning the height range,
each localized at its height. A cubic RPC00B (20-term numerator and denominator per image
coordinate, denominators' constant term fixed to 1) is fitted to them by the linearised least
squares of Tao and Hu (2001, PE&RS 67(12), Eqs. 9-19):

    r_n * Den(X) = Num(X)   ->   [ T(X), -r_n T'(X) ] [a; b] = r_n

with Tikhonov regularisation (minimise ||W (M x - y)||^2 + lambda ||x||^2) and the usual
iterative reweighting W = 1 / Den(X) of the previous iterate, which turns the linearised
residual back into the image-space residual. Accuracy is measured on independent check
points placed between the grid nodes and between the layers.

Regularisation weight. ``"gcv"`` (default) minimises Golub, Heath and Wahba's (1979)
generalised cross-validation function G(lambda) = n ||(I - A) y||^2 / trace(I - A)^2 over
the SVD of the weighted design matrix; ``"lcurve"`` takes the point of maximum curvature of
(log ||residual||, log ||x||) (Hansen 1992); a float is used as is. Whatever the choice,
the weight is then raised by decades until the denominator stays >= :data:`DEN_MIN` over
the whole normalised cube, so the RPC has no pole between the VGCPs.

Why GCV: it needs neither a noise level nor a curvature estimate, and the L-curve of
noise-free VGCPs (the residual is pure model error) is nearly flat, so its corner is
ill-defined; measured with 20 x 20 x 10 VGCPs, GCV's check points are as good as or better
than the L-curve's (Sentinel-1 StripMap: max 3.8e-5 vs 4.0e-5 px, row RMSE 8.9e-8 vs
3.3e-7 px; TSX-like spotlight: col RMSE 7.5e-9 vs 4.0e-8 px). Neither guards against
poles alone: with the interpolated (noisy) ICEYE orbit GCV chose 1.4e-14 and the check
points reached 0.7 px until the denominator guard was added (then 1.1e-3 px).

Term order (GDAL / RPC00B): 1, L, P, H, LP, LH, PH, L^2, P^2, H^2, PLH, L^3, LP^2, LH^2,
L^2P, P^3, PH^2, L^2H, P^2H, H^3 with L, P, H the normalised lon, lat, height.
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass

import numpy as np

from saropt.errors import InputError
from saropt.sensors.base import SensorModel

log = logging.getLogger(__name__)

#: RPC00B terms per polynomial [-]
N_TERMS = 20
#: reweighting iterations of the denominator (Tao and Hu); converges in 2-4 [-]
MAX_REWEIGHT = 10
#: stop reweighting when the largest VGCP residual changes less than this [px]
REWEIGHT_TOL_PX = 1e-7
#: lambda search bounds relative to the largest squared singular value [-]
LAMBDA_REL_RANGE = (1e-24, 1e-2)
#: smallest denominator accepted anywhere in the normalised cube [-] (Den = 1 + ..., so
#: 0.5 allows the denominator to halve but never to approach a pole)
DEN_MIN = 0.5
#: default VGCP grid per image side and height layers (paper: a dense cube)
GRID_SIZE = 20
LAYERS = 10


def rpc00b_terms(L, P, H) -> np.ndarray:
    """The 20 RPC00B monomials of normalised (L, P, H), shape (..., 20), GDAL order."""
    L, P, H = np.broadcast_arrays(np.asarray(L, float), np.asarray(P, float),
                                  np.asarray(H, float))
    return np.stack([
        np.ones_like(L), L, P, H, L * P, L * H, P * H, L * L, P * P, H * H,
        P * L * H, L**3, L * P * P, L * H * H, L * L * P, P**3, P * H * H, L * L * H,
        P * P * H, H**3,
    ], axis=-1)


_g = np.linspace(-1.0, 1.0, 11)
#: RPC00B terms on an 11^3 grid of the normalised cube, for the denominator test
_CUBE_TERMS = rpc00b_terms(*np.meshgrid(_g, _g, _g, indexing="ij"))
_CUBE_TERMS = _CUBE_TERMS.reshape(-1, N_TERMS)


@dataclass(frozen=True)
class ResidualStats:
    """Residuals (RPC - rigorous) of one point set, in pixels."""

    n_points: int
    row_mean_px: float
    row_std_px: float
    row_rmse_px: float
    row_max_px: float
    col_mean_px: float
    col_std_px: float
    col_rmse_px: float
    col_max_px: float

    @classmethod
    def of(cls, drow: np.ndarray, dcol: np.ndarray) -> ResidualStats:
        def four(d):
            return (float(d.mean()), float(d.std()), float(np.sqrt(np.mean(d * d))),
                    float(np.abs(d).max()))

        return cls(int(drow.size), *four(drow), *four(dcol))


@dataclass(frozen=True)
class RPCFitReport:
    """The Table 2 figures of one fit, plus how it was obtained."""

    vgcp: ResidualStats
    check: ResidualStats
    lambda_row: float
    lambda_col: float
    regularization: str
    grid_size: int
    layers: int
    height_range: tuple[float, float]
    iterations: int

    def as_dict(self) -> dict:
        return asdict(self)

    def summary(self) -> dict:
        """The ``sar_rpc`` summary keys of the workflow contract."""
        return {
            "vgcp_row_std_px": self.vgcp.row_std_px, "vgcp_col_std_px": self.vgcp.col_std_px,
            "check_row_std_px": self.check.row_std_px,
            "check_col_std_px": self.check.col_std_px,
            "check_max_px": max(self.check.row_max_px, self.check.col_max_px),
            "vgcp_row_rmse_px": self.vgcp.row_rmse_px, "vgcp_col_rmse_px": self.vgcp.col_rmse_px,
            "check_row_rmse_px": self.check.row_rmse_px,
            "check_col_rmse_px": self.check.col_rmse_px,
            "vgcp_max_px": max(self.vgcp.row_max_px, self.vgcp.col_max_px),
            "n_vgcp": self.vgcp.n_points, "n_check": self.check.n_points,
            "regularization": self.regularization,
            "lambda_row": self.lambda_row, "lambda_col": self.lambda_col,
        }

    def table_rows(self) -> list[dict]:
        """Rows of ``table2_rpc_fit.csv``: one per point set."""
        out = []
        for name, s in (("vgcp", self.vgcp), ("check", self.check)):
            row = {"points": name}
            row.update(asdict(s))
            out.append(row)
        return out


def _cube(rows, cols, hmin, hmax, n, m, offset: bool, rng=None):
    if offset:
        rr = np.linspace(0, rows - 1, n)
        cc = np.linspace(0, cols - 1, n)
        hh = np.linspace(hmin, hmax, m)
        rr, cc, hh = [0.5 * (a[1:] + a[:-1]) for a in (rr, cc, hh)]
    else:
        rr, cc, hh = (np.linspace(0, rows - 1, n), np.linspace(0, cols - 1, n),
                      np.linspace(hmin, hmax, m))
    if rng is not None:
        k = rr.size * cc.size * hh.size
        return (rng.uniform(0, rows - 1, k), rng.uniform(0, cols - 1, k),
                rng.uniform(hmin, hmax, k))
    h3, r3, c3 = np.meshgrid(hh, rr, cc, indexing="ij")
    return r3.ravel(), c3.ravel(), h3.ravel()


def _gcv_lambda(s, beta, resid0, n, lam_grid):
    f = s[None, :] ** 2 / (s[None, :] ** 2 + lam_grid[:, None])
    res2 = np.sum(((1 - f) * beta[None, :]) ** 2, axis=1) + resid0
    dof = n - f.sum(axis=1)
    return n * res2 / dof**2


def _lcurve_lambda(s, beta, resid0, lam_grid):
    f = s[None, :] ** 2 / (s[None, :] ** 2 + lam_grid[:, None])
    rho = np.log(np.sqrt(np.sum(((1 - f) * beta[None, :]) ** 2, axis=1) + resid0) + 1e-300)
    eta = np.log(np.sqrt(np.sum((f * beta[None, :] / s[None, :]) ** 2, axis=1)) + 1e-300)
    t = np.log(lam_grid)
    dr, de = np.gradient(rho, t), np.gradient(eta, t)
    ddr, dde = np.gradient(dr, t), np.gradient(de, t)
    kappa = (dr * dde - ddr * de) / (dr**2 + de**2) ** 1.5
    return lam_grid[int(np.nanargmax(kappa[2:-2])) + 2]


def _choose_lambda(s, beta, resid0, n, regularization) -> float:
    """Tikhonov weight by GCV, L-curve or as given (see the module docstring)."""
    if not isinstance(regularization, str):
        lam = float(regularization)
        if not lam >= 0:
            raise InputError(f"regularization weight {lam!r}; expected >= 0",
                             field="regularization")
        return lam
    lam_grid = s[0] ** 2 * np.logspace(np.log10(LAMBDA_REL_RANGE[0]),
                                       np.log10(LAMBDA_REL_RANGE[1]), 241)
    if regularization == "gcv":
        from scipy.optimize import minimize_scalar

        k = int(np.argmin(_gcv_lambda(s, beta, resid0, n, lam_grid)))
        lo = np.log(lam_grid[max(k - 1, 0)])
        hi = np.log(lam_grid[min(k + 1, lam_grid.size - 1)])
        opt = minimize_scalar(
            lambda t: _gcv_lambda(s, beta, resid0, n, np.array([np.exp(t)]))[0],
            bounds=(lo, hi), method="bounded", options={"xatol": 1e-3})
        return float(np.exp(opt.x))
    if regularization == "lcurve":
        return float(_lcurve_lambda(s, beta, resid0, lam_grid))
    raise InputError(f"regularization {regularization!r}; expected 'gcv', 'lcurve' or a "
                     "non-negative number", field="regularization")


def _fit_ratio(terms, target, regularization, scale_px):
    """Fit target = Num/Den (Den[0] = 1) with reweighting; returns (num, den, lam, iters).

    ``target`` is normalised; ``scale_px`` converts it to pixels. Each iteration solves the
    reweighted Tikhonov system by QR + SVD, re-chooses the weight, and raises it by decades
    while the denominator is not bounded away from zero (>= :data:`DEN_MIN`) over the
    normalised validity cube (a pole inside the cube would ruin the RPC between the
    VGCPs). The iterate with the smallest largest VGCP residual is kept.
    """
    w = np.ones(target.size)
    best = (np.inf, None, None, 0.0, 0)
    prev = np.inf
    for it in range(1, MAX_REWEIGHT + 1):
        design = np.hstack([terms, -target[:, None] * terms[:, 1:]]) * w[:, None]
        y = target * w
        # QR first, then the SVD of the small triangular factor (5x faster than a tall SVD)
        q, rfac = np.linalg.qr(np.asfortranarray(design))
        u, s, vt = np.linalg.svd(rfac)
        beta = u.T @ (q.T @ y)
        resid0 = max(float(y @ y - beta @ beta), 0.0)
        lam = _choose_lambda(s, beta, resid0, y.size, regularization)
        for _ in range(40):
            x = vt.T @ (s / (s**2 + lam) * beta)
            den = np.concatenate([[1.0], x[N_TERMS:]])
            if (_CUBE_TERMS @ den).min() >= DEN_MIN:
                break
            lam = max(10.0 * lam, s[0] ** 2 * LAMBDA_REL_RANGE[0])
        num = x[:N_TERMS]
        d = terms @ den
        res = np.abs(terms @ num / d - target).max() * scale_px
        if res < best[0]:
            best = (res, num, den, lam, it)
        if abs(prev - res) < REWEIGHT_TOL_PX:
            break
        prev = res
        w = 1.0 / np.abs(d)
    return best[1], best[2], best[3], best[4]


def fit_rpc(model: SensorModel, *, rows: int | None = None, cols: int | None = None,
            height_range: tuple[float, float] | None = None, grid_size: int = GRID_SIZE,
            layers: int = LAYERS, check_offset: bool = True,
            regularization: str | float = "gcv", seed: int = 0):
    """Fit a cubic RPC00B to a rigorous sensor model, terrain-independently.

    Parameters
    ----------
    model : any :class:`SensorModel` (its ``localize`` defines the VGCPs, its ``project``
        is not needed).
    rows, cols : image size the RPC must cover [px] (default ``model.shape``); VGCPs span
        rows 0..rows-1 and cols 0..cols-1 (pixel centres).
    height_range : (h_min, h_max) [m above WGS84] (default ``model.height_range``).
    grid_size : VGCPs per image side (n x n grid) [-].
    layers : height layers of the VGCP cube (m) [-], at least 2 (4 for a cubic in H).
    check_offset : check points between grid nodes and between layers ((n-1)^2 (m-1) of
        them, Table 2); False: as many at seeded random positions in the cube.
    regularization : "gcv", "lcurve" or a fixed Tikhonov weight (>= 0).

    Returns
    -------
    (RPCModel, RPCFitReport)
    """
    from saropt.sensors.rpc import RPCModel

    shape = model.shape
    rows = rows if rows is not None else (shape[0] if shape else None)
    cols = cols if cols is not None else (shape[1] if shape else None)
    if rows is None or cols is None or rows < 2 or cols < 2:
        raise InputError(f"image size {rows} x {cols}; expected at least 2 x 2 (give rows= "
                         "and cols= when the model has no shape)", field="rows/cols")
    height_range = height_range if height_range is not None else model.height_range
    if height_range is None or not height_range[1] > height_range[0]:
        raise InputError(f"height range {height_range}; expected (h_min, h_max) with "
                         "h_max > h_min [m]", field="height_range")
    if grid_size < 4 or layers < 4:
        raise InputError(f"grid_size {grid_size}, layers {layers}: a cubic RPC needs at "
                         "least 4 nodes per axis", field="grid_size/layers")
    hmin, hmax = map(float, height_range)
    r, c, h = _cube(rows, cols, hmin, hmax, grid_size, layers, offset=False)
    lon, lat = model.localize(r, c, h)
    lon, lat = np.asarray(lon, float), np.asarray(lat, float)

    off = {"LINE_OFF": 0.5 * (rows - 1), "SAMP_OFF": 0.5 * (cols - 1),
           "LINE_SCALE": 0.5 * (rows - 1), "SAMP_SCALE": 0.5 * (cols - 1),
           "LAT_OFF": 0.5 * (lat.min() + lat.max()), "LONG_OFF": 0.5 * (lon.min() + lon.max()),
           "LAT_SCALE": 0.5 * (lat.max() - lat.min()), "LONG_SCALE": 0.5 * (lon.max() - lon.min()),
           "HEIGHT_OFF": 0.5 * (hmin + hmax), "HEIGHT_SCALE": 0.5 * (hmax - hmin)}
    terms = rpc00b_terms((lon - off["LONG_OFF"]) / off["LONG_SCALE"],
                         (lat - off["LAT_OFF"]) / off["LAT_SCALE"],
                         (h - off["HEIGHT_OFF"]) / off["HEIGHT_SCALE"])
    rn = (r - off["LINE_OFF"]) / off["LINE_SCALE"]
    cn = (c - off["SAMP_OFF"]) / off["SAMP_SCALE"]
    lnum, lden, lam_r, it_r = _fit_ratio(terms, rn, regularization, off["LINE_SCALE"])
    snum, sden, lam_c, it_c = _fit_ratio(terms, cn, regularization, off["SAMP_SCALE"])
    gdal = dict(off)
    gdal.update({"LINE_NUM_COEFF": lnum.tolist(), "LINE_DEN_COEFF": lden.tolist(),
                 "SAMP_NUM_COEFF": snum.tolist(), "SAMP_DEN_COEFF": sden.tolist(),
                 "MIN_LONG": float(lon.min()), "MAX_LONG": float(lon.max()),
                 "MIN_LAT": float(lat.min()), "MAX_LAT": float(lat.max()),
                 "MIN_HEIGHT": hmin, "MAX_HEIGHT": hmax})
    rpc = RPCModel.from_gdal(gdal, shape=(int(rows), int(cols)), height_range=(hmin, hmax))

    r_fit, c_fit = rpc.project(lon, lat, h)
    vgcp = ResidualStats.of(r_fit - r, c_fit - c)
    rng = None if check_offset else np.random.default_rng(seed)
    rk, ck, hk = _cube(rows, cols, hmin, hmax, grid_size, layers, offset=True, rng=rng)
    lonk, latk = model.localize(rk, ck, hk)
    rk_fit, ck_fit = rpc.project(lonk, latk, hk)
    check = ResidualStats.of(rk_fit - rk, ck_fit - ck)
    label = regularization if isinstance(regularization, str) else "fixed"
    report = RPCFitReport(vgcp, check, lam_r, lam_c, label, grid_size, layers, (hmin, hmax),
                          max(it_r, it_c))
    log.info("RPC fit (%s, lambda %.3g / %.3g): VGCP std %.2e / %.2e px, check std %.2e / "
             "%.2e px, check max %.2e px", label, lam_r, lam_c, vgcp.row_std_px,
             vgcp.col_std_px, check.row_std_px, check.col_std_px,
             max(check.row_max_px, check.col_max_px))
    return rpc, report
