"""Multi-view triangulation of image points through any :class:`SensorModel`.

The ground point (lon, lat, h) minimising the sum of squared reprojection errors over all
views (pixels, equal weights) is found by Gauss-Newton with central-difference Jacobians of
``project``, in a local metric parametrisation (east, north, up steps in metres), vectorised
over many points. Works for RPC, range-Doppler and pushbroom models alike (paper 3.5: a
matched SAR pixel and its optical conjugate intersected as two rays).
"""

from __future__ import annotations

import inspect
import logging
from typing import Sequence

import numpy as np

from saropt.geodesy import WGS84_A
from saropt.sensors.base import SensorModel

logger = logging.getLogger(__name__)

#: finite-difference step of the numeric Jacobian [m]
JACOBIAN_STEP_M = 0.5
#: Gauss-Newton stops when the update is below this [m]
STEP_TOL_M = 1e-5
#: Gauss-Newton iterations at most
MAX_ITER = 20
#: rays so close to parallel that moving the point 1 m changes the reprojection by less
#: than this [px] in some direction are logged as weak geometry
WEAK_GEOMETRY_PX_PER_M = 1e-3
#: metres per degree of latitude (spherical, only used to scale steps: exactness not needed)
_M_PER_DEG = np.pi * WGS84_A / 180.0


def _projector(model: SensorModel):
    """model.project, with validity checks off where the model has that switch.

    Gauss-Newton iterates may step briefly outside an RPC's validity box; the final
    point is what the caller judges.
    """
    if _accepts_check(model):
        # RPC-like models take check_validity (the SensorModel interface does not)
        return lambda lon, lat, h: model.project(lon, lat, h, check_validity=False)  # type: ignore[call-arg]
    return model.project


def _accepts_check(model, method: str = "project") -> bool:
    """Whether model.<method> takes ``check_validity`` (directly or through a ``base``)."""
    try:
        params = inspect.signature(getattr(model, method)).parameters
    except (TypeError, ValueError):
        return False
    if "check_validity" in params:
        return True
    if any(p.kind is p.VAR_KEYWORD for p in params.values()):
        base = getattr(model, "base", None)
        return base is not None and _accepts_check(base, method)
    return False


def triangulate(
    models: Sequence[SensorModel],
    rows: Sequence,
    cols: Sequence,
    h0: float | None = None,
    *,
    max_iter: int = MAX_ITER,
):
    """Least-squares intersection of the rays of V >= 2 views.

    Parameters
    ----------
    models : V sensor models.
    rows, cols : V array-likes [px] (one per view, broadcastable to a common shape S);
        NaN marks a point not seen in that view (it then counts in no residual).
    h0 : starting height [m]; default the middle of the first model's ``height_range``
        (0 where it has none). The start point is view 0 localized at ``h0``.
    max_iter : Gauss-Newton iterations at most.

    Returns
    -------
    lon, lat : ndarray, shape S [deg]
    h : ndarray, shape S [m above the ellipsoid]
    residuals_px : ndarray, shape (V,) + S: per view, the distance [px] between the
        observed point and the projection of the solution (NaN where not observed).
        Points seen in fewer than 2 views come back as NaN.
    """
    V = len(models)
    if V < 2 or len(rows) != V or len(cols) != V:
        raise ValueError(f"need >= 2 views and one rows/cols entry per model, got {V}, {len(rows)}, {len(cols)}")
    obs = np.broadcast_arrays(*[np.asarray(r, dtype=np.float64) for r in rows],
                              *[np.asarray(c, dtype=np.float64) for c in cols])  # fmt: skip
    shape = obs[0].shape
    orow = np.stack([o.ravel() for o in obs[:V]])  # (V, N)
    ocol = np.stack([o.ravel() for o in obs[V:]])
    seen = np.isfinite(orow) & np.isfinite(ocol)
    N = orow.shape[1]
    proj = [_projector(m) for m in models]
    if h0 is None:
        hr = models[0].height_range
        h0 = 0.0 if hr is None else 0.5 * (hr[0] + hr[1])
    # start: the first view that sees the point, localized at h0
    lon = np.full(N, np.nan)
    lat = np.full(N, np.nan)
    h = np.full(N, float(h0))
    for v, m in enumerate(models):
        todo = np.isnan(lon) & seen[v]
        if np.any(todo):
            kw = {"check_validity": False} if _accepts_check(m, "localize") else {}
            lo, la = m.localize(orow[v, todo], ocol[v, todo], h[todo], **kw)
            lon[todo], lat[todo] = lo, la
    ok = (seen.sum(axis=0) >= 2) & np.isfinite(lon)
    w = seen.astype(np.float64)
    orow0, ocol0 = np.where(seen, orow, 0.0), np.where(seen, ocol, 0.0)

    def residuals(lo, la, hh, idx):
        r = np.empty((2 * V, idx.size))
        for v, p in enumerate(proj):
            pr, pc = p(lo, la, hh)
            r[2 * v] = (pr - orow0[v, idx]) * w[v, idx]
            r[2 * v + 1] = (pc - ocol0[v, idx]) * w[v, idx]
        return r

    active = ok.copy()
    first, n_weak = True, 0
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        lo, la, hh = lon[idx], lat[idx], h[idx]
        m_per_deg_lon = _M_PER_DEG * np.cos(np.radians(la))
        r0 = residuals(lo, la, hh, idx)
        J = np.empty((2 * V, 3, idx.size))
        s = JACOBIAN_STEP_M
        dlo, dla = s / m_per_deg_lon, s / _M_PER_DEG
        J[:, 0] = (residuals(lo + dlo, la, hh, idx) - residuals(lo - dlo, la, hh, idx)) / (2 * s)
        J[:, 1] = (residuals(lo, la + dla, hh, idx) - residuals(lo, la - dla, hh, idx)) / (2 * s)
        J[:, 2] = (residuals(lo, la, hh + s, idx) - residuals(lo, la, hh - s, idx)) / (2 * s)
        JtJ = np.einsum("kin,kjn->nij", J, J)
        Jtr = np.einsum("kin,kn->ni", J, r0)
        if first:  # all points are active: the weakest direction [px per m] of each
            weakest = np.sqrt(np.clip(np.linalg.eigvalsh(JtJ)[:, 0], 0.0, None))
            n_weak, first = int(np.sum(weakest < WEAK_GEOMETRY_PX_PER_M)), False
        try:
            step = -np.linalg.solve(JtJ, Jtr[..., None])[..., 0]  # (n, 3) east, north, up [m]
        except np.linalg.LinAlgError:
            step = -np.stack([np.linalg.lstsq(a, b, rcond=None)[0] for a, b in zip(JtJ, Jtr)])
        lon[idx] = lo + step[:, 0] / m_per_deg_lon
        lat[idx] = la + step[:, 1] / _M_PER_DEG
        h[idx] = hh + step[:, 2]
        small = ~(np.linalg.norm(step, axis=1) >= STEP_TOL_M)
        active[idx[small]] = False
    if np.any(active):
        logger.warning("triangulation: %d point(s) still moving after %d iterations", active.sum(), max_iter)
    if n_weak:
        logger.warning("triangulation: %d point(s) with near-parallel rays (< %g px per m in "
                       "the weakest direction): their position is poorly determined",
                       n_weak, WEAK_GEOMETRY_PX_PER_M)  # fmt: skip
    lon[~ok], lat[~ok], h[~ok] = np.nan, np.nan, np.nan
    res = np.full((V, N), np.nan)
    idx = np.flatnonzero(ok)
    if idx.size:
        r = residuals(lon[idx], lat[idx], h[idx], idx)
        d = np.hypot(r[0::2], r[1::2])
        res[:, idx] = np.where(seen[:, idx], d, np.nan)
    return lon.reshape(shape), lat.reshape(shape), h.reshape(shape), res.reshape((V,) + shape)
