"""Rational polynomial camera (RPC00B) sensor model.

An RPC maps normalised ground coordinates to normalised image coordinates by ratios of
cubic polynomials (NIMA STDI-0002 RPC00B, the term order GDAL uses)::

    P = (lat - LAT_OFF) / LAT_SCALE,  L = (lon - LONG_OFF) / LONG_SCALE,
    H = (h - HEIGHT_OFF) / HEIGHT_SCALE
    row = LINE_OFF + LINE_SCALE * Num_L(L, P, H) / Den_L(L, P, H)
    col = SAMP_OFF + SAMP_SCALE * Num_S(L, P, H) / Den_S(L, P, H)

with the 20 terms, in this order (RPC00B; the paper's section 2.1)::

    1, L, P, H, LP, LH, PH, L^2, P^2, H^2, PLH, L^3, LP^2, LH^2, L^2P, P^3, PH^2,
    L^2H, P^2H, H^3

(row, col) are zero-based with integer values at pixel centres, as LINE / SAMP count them
(GDAL's RPC transformer reports pixel *corners*, i.e. GDAL pixel = col + 0.5).

Projection (ground -> image) is closed form. Localization (image + height -> ground) is a
vectorised Newton iteration on the normalised inverse, started from an affine inverse
fitted once per model on the normalised validity cube; points that do not reach
:data:`LOCALIZE_ACCEPT_PX` raise :class:`~saropt.errors.LocalizationError` with their
indices. Reference: Grodecki and Dial (2003); GDAL ``gdal_rpc.cpp``; rpcm.
"""

from __future__ import annotations

import logging
from typing import Any, Mapping

import numpy as np

from saropt.errors import LocalizationError, OutsideValidityError, RPCFormatError
from saropt.sensors.base import SensorModel
from saropt.sensors.rpc_kernels import monomial_derivatives, monomials, newton_kernel, rpc_poly

logger = logging.getLogger(__name__)

#: the ten scalar keys of GDAL's RPC metadata domain
OFFSET_SCALE_KEYS = (
    "LINE_OFF", "SAMP_OFF", "LAT_OFF", "LONG_OFF", "HEIGHT_OFF",
    "LINE_SCALE", "SAMP_SCALE", "LAT_SCALE", "LONG_SCALE", "HEIGHT_SCALE",
)  # fmt: skip
#: the four coefficient keys, 20 numbers each in RPC00B order
COEFF_KEYS = ("LINE_NUM_COEFF", "LINE_DEN_COEFF", "SAMP_NUM_COEFF", "SAMP_DEN_COEFF")
#: optional keys GDAL knows (validity box in degrees / metres, errors in metres)
OPTIONAL_KEYS = (
    "MIN_LONG", "MIN_LAT", "MAX_LONG", "MAX_LAT", "MIN_HEIGHT", "MAX_HEIGHT",
    "ERR_BIAS", "ERR_RAND",
)  # fmt: skip
#: number of RPC00B terms per polynomial
N_TERMS = 20

#: tolerated excess over the validity box, in normalised units (0.1 = 10 % of each scale
#: beyond OFF +- SCALE); RPCs are fitted on the box and extrapolate poorly beyond it
VALIDITY_MARGIN = 0.1
#: a point leaves the Newton loop once it reprojects within this [px]
LOCALIZE_STOP_PX = 1e-10
#: a localized point counts as converged when it reprojects within this [px]
LOCALIZE_ACCEPT_PX = 1e-6
#: Newton iterations before giving up
LOCALIZE_MAX_ITER = 30
#: grid nodes per axis of the normalised cube used to fit the affine Newton start
_INIT_GRID_N = 7
#: grid nodes per horizontal axis of the cube sampled for restarts and the image box
_SAMPLE_GRID_N = 15
#: points per block when searching restart samples (bounds memory: block x samples)
_RESTART_CHUNK = 4096


#: largest latitude a localization may return [deg]
MAX_LATITUDE_DEG = 90.0


def _refuse_infinite(values, names: str) -> None:
    """An infinite coordinate is outside every validity domain (NaN means "no point")."""
    arrays = np.broadcast_arrays(*[np.asarray(v, dtype=np.float64) for v in values])
    bad = np.zeros(arrays[0].shape, dtype=bool)
    for a in arrays:
        bad |= np.isinf(a)
    if np.any(bad):
        idx = np.flatnonzero(bad)
        raise OutsideValidityError(f"{idx.size} point(s) with an infinite coordinate ({names}), "
                                   f"first indices {idx[:10].tolist()}", idx)


def parse_number(value: Any, key: str, path: Any) -> float:
    """A float from a number or a GDAL-style string (unit words such as 'pixels' ignored)."""
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
        out = float(value)
    elif isinstance(value, str) and value.strip():
        token = value.strip().split()[0]
        try:
            out = float(token)
        except ValueError:
            raise RPCFormatError(f"expected a number, got {value!r}", path=path, field=key) from None
    else:
        raise RPCFormatError(f"expected a number, got {value!r}", path=path, field=key)
    if not np.isfinite(out):
        raise RPCFormatError(f"expected a finite number, got {value!r}", path=path, field=key)
    return out


def parse_coeffs(value: Any, key: str, path: Any) -> np.ndarray:
    """20 floats from a list of numbers / numeric strings or a space-separated string."""
    if isinstance(value, str):
        items: list[Any] = value.replace(",", " ").split()
    elif isinstance(value, (list, tuple, np.ndarray)):
        items = list(np.asarray(value, dtype=object).ravel())
    else:
        raise RPCFormatError(
            f"expected {N_TERMS} numbers (list or space-separated string), got {value!r}",
            path=path, field=key,
        )
    if len(items) != N_TERMS:
        raise RPCFormatError(
            f"expected {N_TERMS} coefficients in RPC00B order, got {len(items)}",
            path=path, field=key,
        )
    return np.array([parse_number(v, f"{key}[{i}]", path) for i, v in enumerate(items)])


def _fmt(x: float) -> str:
    """Shortest round-trip decimal text of a float (what GDAL metadata strings carry)."""
    return repr(float(x))


class RPCModel(SensorModel):
    """RPC00B model of one image, built from GDAL RPC metadata keys.

    Parameters
    ----------
    rpc : mapping with the GDAL keys (see :meth:`from_gdal`).
    shape : (rows, cols) of the image; default ``round(2 * OFF + 1)`` of LINE / SAMP
        (None where that is not positive, e.g. crops with negative offsets).
    height_range : (h_min, h_max) [m]; default MIN/MAX_HEIGHT if given, else
        HEIGHT_OFF -+ HEIGHT_SCALE.

    Attributes
    ----------
    line_off, samp_off, lat_off, lon_off, height_off, line_scale, samp_scale, lat_scale,
    lon_scale, height_scale : float
        Offsets and scales (px, deg, m).
    line_num, line_den, samp_num, samp_den : ndarray, shape (20,)
        Coefficients in RPC00B order.
    extra : dict of the optional keys present (MIN_LONG ... ERR_RAND).
    """

    height_range: tuple[float, float]  # always set (SensorModel allows None)

    def __init__(self, rpc: Mapping[str, Any], *, shape=None, height_range=None, path=None):
        missing = [k for k in OFFSET_SCALE_KEYS + COEFF_KEYS if k not in rpc]
        if missing:
            raise RPCFormatError(
                f"missing RPC key(s) {missing}; expected all of "
                f"{list(OFFSET_SCALE_KEYS + COEFF_KEYS)}",
                path=path, field=missing[0],
            )
        v = {k: parse_number(rpc[k], k, path) for k in OFFSET_SCALE_KEYS}
        for k in OFFSET_SCALE_KEYS[5:]:
            if v[k] == 0.0:
                raise RPCFormatError("scale must be non-zero", path=path, field=k)
        self.line_off, self.samp_off = v["LINE_OFF"], v["SAMP_OFF"]
        self.lat_off, self.lon_off, self.height_off = v["LAT_OFF"], v["LONG_OFF"], v["HEIGHT_OFF"]
        self.line_scale, self.samp_scale = v["LINE_SCALE"], v["SAMP_SCALE"]
        self.lat_scale, self.lon_scale = v["LAT_SCALE"], v["LONG_SCALE"]
        self.height_scale = v["HEIGHT_SCALE"]
        self.line_num = parse_coeffs(rpc["LINE_NUM_COEFF"], "LINE_NUM_COEFF", path)
        self.line_den = parse_coeffs(rpc["LINE_DEN_COEFF"], "LINE_DEN_COEFF", path)
        self.samp_num = parse_coeffs(rpc["SAMP_NUM_COEFF"], "SAMP_NUM_COEFF", path)
        self.samp_den = parse_coeffs(rpc["SAMP_DEN_COEFF"], "SAMP_DEN_COEFF", path)
        for k, c in (("LINE_NUM_COEFF", self.line_num), ("LINE_DEN_COEFF", self.line_den),
                     ("SAMP_NUM_COEFF", self.samp_num), ("SAMP_DEN_COEFF", self.samp_den)):
            if not np.any(c):
                part = "numerator" if "_NUM_" in k else "denominator"
                raise RPCFormatError(f"{part} coefficients are all zero (expected at least one "
                                     f"non-zero of the 20)", path=path, field=k)
        self.extra = {
            k: parse_number(rpc[k], k, path)
            for k in OPTIONAL_KEYS
            if k in rpc and rpc[k] is not None and str(rpc[k]).strip() != ""
        }
        if shape is None:
            rows, cols = round(2 * self.line_off + 1), round(2 * self.samp_off + 1)
            shape = (int(rows), int(cols)) if rows > 0 and cols > 0 else None
        self.shape = None if shape is None else (int(shape[0]), int(shape[1]))
        if height_range is None:
            if "MIN_HEIGHT" in self.extra and "MAX_HEIGHT" in self.extra:
                height_range = (self.extra["MIN_HEIGHT"], self.extra["MAX_HEIGHT"])
            else:
                hs = abs(self.height_scale)
                height_range = (self.height_off - hs, self.height_off + hs)
        self.height_range = (float(height_range[0]), float(height_range[1]))
        self.path = None if path is None else str(path)
        self._cube_cache: tuple | None = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_gdal(cls, d: Mapping[str, Any], *, shape=None, height_range=None, path=None):
        """Build from GDAL RPC metadata keys.

        Values may be numbers, numeric strings (GDAL's, unit words after the number are
        ignored) and, for the four ``*_COEFF`` keys, 20 numbers as a list or one
        space-separated string. Keys are matched case-insensitively. MIN/MAX_LONG/LAT,
        MIN/MAX_HEIGHT, ERR_BIAS, ERR_RAND are optional.
        """
        upper = {str(k).upper(): val for k, val in d.items()}
        return cls(upper, shape=shape, height_range=height_range, path=path)

    def to_gdal(self) -> dict[str, Any]:
        """GDAL metadata keys with float and list-of-float values (JSON-ready)."""
        out: dict[str, Any] = {
            "LINE_OFF": self.line_off, "SAMP_OFF": self.samp_off, "LAT_OFF": self.lat_off,
            "LONG_OFF": self.lon_off, "HEIGHT_OFF": self.height_off,
            "LINE_SCALE": self.line_scale, "SAMP_SCALE": self.samp_scale,
            "LAT_SCALE": self.lat_scale, "LONG_SCALE": self.lon_scale,
            "HEIGHT_SCALE": self.height_scale,
            "LINE_NUM_COEFF": self.line_num.tolist(), "LINE_DEN_COEFF": self.line_den.tolist(),
            "SAMP_NUM_COEFF": self.samp_num.tolist(), "SAMP_DEN_COEFF": self.samp_den.tolist(),
        }  # fmt: skip
        out.update({k: float(val) for k, val in self.extra.items()})
        return out

    def to_gdal_metadata(self) -> dict[str, str]:
        """GDAL RPC metadata domain: every value a string, coefficients space-separated.

        This is what rasterio's ``update_tags(ns="RPC", ...)`` / GDAL ``SetMetadata(...,
        "RPC")`` expect. The validity box keys are filled from the offsets and scales when
        absent, since GDAL's RPC transformer requires none of them but some tools do.
        """
        md = {}
        for k, val in self.to_gdal().items():
            md[k] = " ".join(_fmt(x) for x in val) if isinstance(val, list) else _fmt(val)
        box = self.validity_box(margin=0.0)
        for k, val in zip(("MIN_LONG", "MAX_LONG", "MIN_LAT", "MAX_LAT"), box[:4]):
            md.setdefault(k, _fmt(val))
        return md

    def copy(self, **changes) -> "RPCModel":
        """A new model with some GDAL keys replaced (e.g. ``LINE_OFF=...``)."""
        d = self.to_gdal()
        d.update({k.upper(): val for k, val in changes.items()})
        return RPCModel(d, shape=self.shape, height_range=self.height_range, path=self.path)

    def __repr__(self) -> str:
        return (
            f"RPCModel(lon {self.lon_off:.5f}+-{self.lon_scale:.5f}, lat {self.lat_off:.5f}"
            f"+-{self.lat_scale:.5f}, h {self.height_off:g}+-{self.height_scale:g}, "
            f"shape={self.shape})"
        )

    # ------------------------------------------------------------------ normalisation
    def validity_box(self, margin: float = VALIDITY_MARGIN):
        """(lon_min, lon_max, lat_min, lat_max, h_min, h_max) of OFF -+ (1+margin)*|SCALE|."""
        k = 1.0 + margin
        return (
            self.lon_off - k * abs(self.lon_scale), self.lon_off + k * abs(self.lon_scale),
            self.lat_off - k * abs(self.lat_scale), self.lat_off + k * abs(self.lat_scale),
            self.height_off - k * abs(self.height_scale),
            self.height_off + k * abs(self.height_scale),
        )  # fmt: skip

    def _norm_ground(self, lon, lat, h):
        dlon = (np.asarray(lon, dtype=np.float64) - self.lon_off + 180.0) % 360.0 - 180.0
        L = dlon / self.lon_scale
        P = (np.asarray(lat, dtype=np.float64) - self.lat_off) / self.lat_scale
        H = (np.asarray(h, dtype=np.float64) - self.height_off) / self.height_scale
        return np.broadcast_arrays(L, P, H)

    @staticmethod
    def _check_box(arrays, names, what: str):
        bad = np.zeros(arrays[0].shape, dtype=bool)
        for a in arrays:
            bad |= np.abs(a) > 1.0 + VALIDITY_MARGIN  # NaN (no point) is not outside
        if np.any(bad):
            idx = np.flatnonzero(bad)
            raise OutsideValidityError(
                f"{idx.size} point(s) outside the RPC validity box in {what} ({names}: more "
                f"than {VALIDITY_MARGIN:.0%} beyond OFF +- SCALE), first indices "
                f"{idx[:10].tolist()}; pass check_validity=False to extrapolate",
                idx,
            )

    # ------------------------------------------------------------------ projection
    def _project_normalised(self, L, P, H):
        m = monomials(L, P, H)
        rn = rpc_poly(self.line_num, m) / rpc_poly(self.line_den, m)
        cn = rpc_poly(self.samp_num, m) / rpc_poly(self.samp_den, m)
        return rn, cn

    def project(self, lon, lat, h, *, check_validity: bool = True):
        """Ground (lon [deg], lat [deg], h [m]) to image (row, col) [px], closed form.

        Broadcasts its inputs; returns float64 arrays of the broadcast shape. NaN inputs
        give NaN outputs (they are neither outside the box nor an error).

        Raises
        ------
        OutsideValidityError
            When ``check_validity`` and some point lies beyond the validity box by more
            than :data:`VALIDITY_MARGIN` (indices into the flattened broadcast input).
        """
        _refuse_infinite((lon, lat, h), "lon, lat, h")
        L, P, H = self._norm_ground(lon, lat, h)
        if check_validity:
            self._check_box((L, P, H), "lon, lat, h", "ground")
        rn, cn = self._project_normalised(L, P, H)
        return self.line_off + self.line_scale * rn, self.samp_off + self.samp_scale * cn

    # ------------------------------------------------------------------ localization
    def _cube(self):
        """Fit, once, what localization needs from the normalised validity cube.

        Returns the (4, 2) least-squares affine map [1, rn, cn, H] -> [L, P] (the Newton
        start) and the image bounding box (row_min, row_max, col_min, col_max) [px] of the
        projected cube: the image-side validity box. It equals LINE/SAMP OFF -+ SCALE for
        vendor RPCs, and stays right for RPCs whose offsets were moved into the numerator
        constants (e.g. crops).
        """
        if self._cube_cache is None:
            g = np.linspace(-1.0, 1.0, _INIT_GRID_N)
            L, P, H = (a.ravel() for a in np.meshgrid(g, g, np.linspace(-1, 1, 3), indexing="ij"))
            rn, cn = self._project_normalised(L, P, H)
            ok = np.isfinite(rn) & np.isfinite(cn)
            A = np.column_stack([np.ones_like(rn), rn, cn, H])[ok]
            sol, *_ = np.linalg.lstsq(A, np.column_stack([L, P])[ok], rcond=None)
            g = np.linspace(-1.0, 1.0, _SAMPLE_GRID_N)
            L, P, H = (a.ravel() for a in np.meshgrid(g, g, np.linspace(-1, 1, 5), indexing="ij"))
            rn, cn = self._project_normalised(L, P, H)
            ok = np.isfinite(rn) & np.isfinite(cn)
            rows = self.line_off + self.line_scale * rn[ok]
            cols = self.samp_off + self.samp_scale * cn[ok]
            box = (rows.min(), rows.max(), cols.min(), cols.max())
            samples = np.column_stack([rn, cn, H, L, P])[ok]
            self._cube_cache = (sol, tuple(float(b) for b in box), samples)
        return self._cube_cache[:2]

    def _restart_points(self, r, c, H):
        """Newton starts (L, P) from the nearest cube sample in (rn, cn, H), for retries."""
        self._cube()
        s = self._cube_cache[2]
        L0, P0 = np.empty(r.size), np.empty(r.size)
        for a in range(0, r.size, _RESTART_CHUNK):
            b = min(a + _RESTART_CHUNK, r.size)
            d = ((r[a:b, None] - s[None, :, 0]) ** 2 + (c[a:b, None] - s[None, :, 1]) ** 2
                 + (H[a:b, None] - s[None, :, 2]) ** 2)  # fmt: skip
            k = np.argmin(d, axis=1)
            L0[a:b], P0[a:b] = s[k, 3], s[k, 4]
        return L0, P0

    def localize(self, row, col, h, *, check_validity: bool = True, use_numba: bool = True):
        """Image (row, col) [px] at height h [m] to ground (lon [deg], lat [deg]).

        Newton's method on the normalised equations Num/Den(L, P, H) = (rn, cn), with the
        analytic 2x2 Jacobian, started from an affine inverse fitted on the validity cube;
        points that do not converge from there are restarted once from the nearest of the
        15 x 15 x 5 cube samples (this brings in e.g. the far corners of SkySat's 2-degree
        box).
        A point leaves the loop once it reprojects within :data:`LOCALIZE_STOP_PX`
        (or after :data:`LOCALIZE_MAX_ITER` steps); it counts as converged when it
        reprojects within :data:`LOCALIZE_ACCEPT_PX`.

        NaN inputs give NaN outputs. ``use_numba`` selects the compiled per-point kernel (default) or the vectorised
        numpy reference :meth:`_newton` (same iteration, kept for tests).

        Raises
        ------
        OutsideValidityError
            ``check_validity`` and (row, col, h) beyond :meth:`image_box` / the height
            box by more than :data:`VALIDITY_MARGIN` of their half sizes.
        LocalizationError
            Some points did not converge; ``.indices`` are flat indices into the
            broadcast input. Nothing is returned for the others in that case.
        """
        _refuse_infinite((row, col, h), "row, col, h")
        r = (np.asarray(row, dtype=np.float64) - self.line_off) / self.line_scale
        c = (np.asarray(col, dtype=np.float64) - self.samp_off) / self.samp_scale
        H = (np.asarray(h, dtype=np.float64) - self.height_off) / self.height_scale
        r, c, H = np.broadcast_arrays(r, c, H)
        shape = r.shape
        A, (r0, r1, c0, c1) = self._cube()
        if check_validity:
            rows = self.line_off + self.line_scale * r
            cols = self.samp_off + self.samp_scale * c
            ru = (rows - 0.5 * (r0 + r1)) / max(0.5 * (r1 - r0), 1.0)
            cu = (cols - 0.5 * (c0 + c1)) / max(0.5 * (c1 - c0), 1.0)
            self._check_box((ru, cu, H), "row, col, h", "image / height")
        r, c, H = r.ravel(), c.ravel(), H.ravel()
        L = A[0, 0] + A[1, 0] * r + A[2, 0] * c + A[3, 0] * H
        P = A[0, 1] + A[1, 1] * r + A[2, 1] * c + A[3, 1] * H
        with np.errstate(all="ignore"):  # diverging points are caught by the final check
            L, P, err_px = self._solve(r, c, H, L, P, use_numba)
            retry = np.flatnonzero(~(err_px <= LOCALIZE_ACCEPT_PX))
            if retry.size:  # second chance from the nearest sample of the validity cube
                L0, P0 = self._restart_points(r[retry], c[retry], H[retry])
                L2, P2, e2 = self._solve(r[retry], c[retry], H[retry], L0, P0, use_numba)
                better = e2 < err_px[retry]
                L[retry[better]], P[retry[better]] = L2[better], P2[better]
                err_px[retry[better]] = e2[better]
        missing = np.isnan(r) | np.isnan(c) | np.isnan(H)  # NaN in, NaN out
        bad = ~(err_px <= LOCALIZE_ACCEPT_PX) & ~missing
        if np.any(bad):
            idx = np.flatnonzero(bad)
            raise LocalizationError(
                f"RPC localization did not converge for {idx.size} of {r.size} point(s) "
                f"(reprojection > {LOCALIZE_ACCEPT_PX} px after {LOCALIZE_MAX_ITER} Newton "
                f"iterations), first indices {idx[:10].tolist()}",
                idx,
            )
        L[missing], P[missing] = np.nan, np.nan
        lon = self.lon_off + L * self.lon_scale
        lon = (lon + 180.0) % 360.0 - 180.0
        lat = self.lat_off + P * self.lat_scale
        off_globe = np.abs(lat) > MAX_LATITUDE_DEG  # an extrapolation past a pole is no point
        if np.any(off_globe):
            idx = np.flatnonzero(off_globe)
            raise LocalizationError(
                f"RPC localization of {idx.size} of {r.size} point(s) gave a latitude beyond "
                f"+-{MAX_LATITUDE_DEG:g} deg (extrapolated far outside the validity box), "
                f"first indices {idx[:10].tolist()}", idx)
        return lon.reshape(shape), lat.reshape(shape)

    def _solve(self, r, c, H, L, P, use_numba: bool):
        """Newton from (L, P); returns (L, P, reprojection error [px]) of the results."""
        if use_numba:
            coef = np.stack([self.line_num, self.line_den, self.samp_num, self.samp_den])
            L, P, _ = newton_kernel(
                coef, r, c, H, L, P, abs(self.line_scale), abs(self.samp_scale),
                LOCALIZE_STOP_PX, LOCALIZE_MAX_ITER,
            )
        else:
            L, P = self._newton(r, c, H, L, P)
        rn, cn = self._project_normalised(L, P, H)
        return L, P, np.hypot((rn - r) * self.line_scale, (cn - c) * self.samp_scale)

    def _newton(self, r, c, H, L, P):
        """Newton iterations on flat normalised arrays; returns the updated (L, P)."""
        L, P = L.copy(), P.copy()
        active = np.ones(r.shape, dtype=bool)
        for _ in range(LOCALIZE_MAX_ITER):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            Li, Pi, Hi = L[idx], P[idx], H[idx]
            m = monomials(Li, Pi, Hi)
            dL, dP = monomial_derivatives(Li, Pi, Hi)
            nl, dl = rpc_poly(self.line_num, m), rpc_poly(self.line_den, m)
            ns, ds = rpc_poly(self.samp_num, m), rpc_poly(self.samp_den, m)
            fr, fc = nl / dl - r[idx], ns / ds - c[idx]
            # Jacobian of (Num/Den) by the quotient rule
            j11 = (rpc_poly(self.line_num, dL) * dl - nl * rpc_poly(self.line_den, dL)) / dl**2
            j12 = (rpc_poly(self.line_num, dP) * dl - nl * rpc_poly(self.line_den, dP)) / dl**2
            j21 = (rpc_poly(self.samp_num, dL) * ds - ns * rpc_poly(self.samp_den, dL)) / ds**2
            j22 = (rpc_poly(self.samp_num, dP) * ds - ns * rpc_poly(self.samp_den, dP)) / ds**2
            det = j11 * j22 - j12 * j21
            dLs = (j22 * fr - j12 * fc) / det
            dPs = (-j21 * fr + j11 * fc) / det
            L[idx] = Li - dLs
            P[idx] = Pi - dPs
            # image residual before this step [px]: below the tolerance, the point is done
            res_px = np.hypot(fr * self.line_scale, fc * self.samp_scale)
            done = ~np.isfinite(res_px) | (res_px < LOCALIZE_STOP_PX)
            active[idx[done]] = False
        return L, P

    # ------------------------------------------------------------------ helpers
    def image_box(self, margin: float = 0.0):
        """(row_min, row_max, col_min, col_max) [px]: the image of the ground validity cube.

        ``margin`` widens it by that fraction of its half sizes. This is the box
        :meth:`localize` checks (with :data:`VALIDITY_MARGIN`).
        """
        _, (r0, r1, c0, c1) = self._cube()
        dr, dc = 0.5 * (r1 - r0) * margin, 0.5 * (c1 - c0) * margin
        return (r0 - dr, r1 + dr, c0 - dc, c1 + dc)

    def shifted(self, drow: float, dcol: float) -> "RPCModel":
        """The same RPC with the image shifted: new row = old row + drow (exact)."""
        return self.copy(LINE_OFF=self.line_off + drow, SAMP_OFF=self.samp_off + dcol)

