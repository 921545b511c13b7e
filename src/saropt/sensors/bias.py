"""Image-space bias correction of a sensor model (paper 2.3, Eq. 33).

The corrected image coordinate is the base model's plus an affine function of it::

    dcol = m0 + m1 * col + m2 * row        (paper: dx = m0 + m1 x + m2 y)
    drow = n0 + n1 * col + n2 * row        (paper: dy = n0 + n1 x + n2 y)
    (row', col') = (row + drow, col + dcol),  (row, col) = base.project(lon, lat, h)

i.e. **x is the column (sample), y is the row (line)**, both zero-based pixel centres. A
shift is the case m1 = m2 = n1 = n2 = 0. Corrections compose (:meth:`ImageBias.compose`)
and a corrected RPC exports as a plain RPC (:meth:`BiasCorrectedModel.to_rpc`): a shift
folds into LINE_OFF / SAMP_OFF exactly; an affine one refits the numerators (see there for
the measured accuracy cost).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from saropt.sensors.base import SensorModel

logger = logging.getLogger(__name__)

#: grid nodes per horizontal axis of the normalised cube used to refit an affine export
EXPORT_GRID_N = 21
#: height layers of that cube
EXPORT_GRID_NH = 9


@dataclass(frozen=True)
class ImageBias:
    """Affine image-space correction, paper Eq. 33 (x = col, y = row, pixels).

    Attributes
    ----------
    m : (m0 [px], m1 [-], m2 [-]): dcol = m0 + m1 * col + m2 * row.
    n : (n0 [px], n1 [-], n2 [-]): drow = n0 + n1 * col + n2 * row.
    """

    m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    n: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def shift(cls, drow: float, dcol: float) -> "ImageBias":
        """A constant shift: row' = row + drow, col' = col + dcol [px]."""
        return cls((float(dcol), 0.0, 0.0), (float(drow), 0.0, 0.0))

    @classmethod
    def affine(cls, m0, m1, m2, n0, n1, n2) -> "ImageBias":
        """Eq. 33: dcol = m0 + m1 col + m2 row, drow = n0 + n1 col + n2 row."""
        return cls((float(m0), float(m1), float(m2)), (float(n0), float(n1), float(n2)))

    @classmethod
    def identity(cls) -> "ImageBias":
        return cls()

    @classmethod
    def from_vector(cls, v) -> "ImageBias":
        """From (m0, m1, m2, n0, n1, n2) or, with 2 numbers, a shift (drow, dcol)."""
        v = [float(x) for x in np.ravel(v)]
        if len(v) == 2:
            return cls.shift(v[0], v[1])
        if len(v) != 6:
            raise ValueError(f"expected 2 (drow, dcol) or 6 (m0, m1, m2, n0, n1, n2) numbers, got {len(v)}")
        return cls.affine(*v)

    def as_vector(self) -> np.ndarray:
        """(m0, m1, m2, n0, n1, n2)."""
        return np.array(self.m + self.n, dtype=np.float64)

    @property
    def is_shift(self) -> bool:
        return self.m[1:] == (0.0, 0.0) and self.n[1:] == (0.0, 0.0)

    def _matrix(self):
        """(A, t) with [col', row'] = A @ [col, row] + t."""
        A = np.array([[1.0 + self.m[1], self.m[2]], [self.n[1], 1.0 + self.n[2]]])
        return A, np.array([self.m[0], self.n[0]])

    @classmethod
    def _from_matrix(cls, A, t) -> "ImageBias":
        return cls.affine(t[0], A[0, 0] - 1.0, A[0, 1], t[1], A[1, 0], A[1, 1] - 1.0)

    def delta(self, row, col):
        """(drow, dcol) [px] at base image coordinates (row, col)."""
        row, col = np.asarray(row, dtype=np.float64), np.asarray(col, dtype=np.float64)
        drow = self.n[0] + self.n[1] * col + self.n[2] * row
        dcol = self.m[0] + self.m[1] * col + self.m[2] * row
        return drow, dcol

    def apply(self, row, col):
        """Base (row, col) -> corrected (row + drow, col + dcol) [px]."""
        drow, dcol = self.delta(row, col)
        return np.asarray(row, dtype=np.float64) + drow, np.asarray(col, dtype=np.float64) + dcol

    def invert(self, row, col):
        """Corrected (row', col') -> base (row, col), exactly (a 2x2 linear solve)."""
        A, t = self._matrix()
        Ai = np.linalg.inv(A)
        c = np.asarray(col, dtype=np.float64) - t[0]
        r = np.asarray(row, dtype=np.float64) - t[1]
        return Ai[1, 0] * c + Ai[1, 1] * r, Ai[0, 0] * c + Ai[0, 1] * r

    def compose(self, then: "ImageBias") -> "ImageBias":
        """The single correction equal to applying ``self`` first, then ``then``.

        ``then.apply(*self.apply(row, col)) == self.compose(then).apply(row, col)``.
        """
        A1, t1 = self._matrix()
        A2, t2 = then._matrix()
        return ImageBias._from_matrix(A2 @ A1, A2 @ t1 + t2)


class BiasCorrectedModel(SensorModel):
    """A sensor model whose image coordinates are corrected by an :class:`ImageBias`.

    ``project`` = ``bias.apply(base.project(...))``; ``localize`` inverts the bias
    exactly, then localizes with the base. Keyword arguments (e.g. ``check_validity``)
    are passed on to the base. Nested corrections flatten into one composed bias.
    """

    base: SensorModel
    bias: ImageBias

    def __init__(self, base: SensorModel, bias: ImageBias):
        if isinstance(base, BiasCorrectedModel):
            bias = base.bias.compose(bias)
            base = base.base
        self.base = base
        self.bias = bias
        self.shape = base.shape
        self.height_range = base.height_range

    def project(self, lon, lat, h, **kwargs):
        """Ground (lon, lat [deg], h [m]) -> corrected (row, col) [px]."""
        row, col = self.base.project(lon, lat, h, **kwargs)
        return self.bias.apply(row, col)

    def localize(self, row, col, h, **kwargs):
        """Corrected (row, col) [px] at height h [m] -> ground (lon, lat) [deg]."""
        rb, cb = self.bias.invert(row, col)
        return self.base.localize(rb, cb, h, **kwargs)

    def compose(self, then: ImageBias) -> "BiasCorrectedModel":
        """This model with a further correction ``then`` applied after the current one."""
        return BiasCorrectedModel(self.base, self.bias.compose(then))

    def to_rpc(self):
        """Export as a plain :class:`~saropt.sensors.rpc.RPCModel` (base must be an RPC).

        - A shift folds into the offsets exactly: LINE_OFF += drow, SAMP_OFF += dcol.
        - An affine correction mixes row and col: row' = (1+n2) row + n1 col + n0, and
          row, col are rationals with *different* denominators in general, so the sum is
          not an RPC00B term for term. The export keeps both denominators, moves the
          offsets to the corrected image of the old offsets, and refits the numerators by
          linear least squares (N' = target * D, exact when it is representable, e.g. equal
          denominators or m2 = n1 = 0) on 21 x 21 x 9 nodes over the image and its height
          range (the normalised validity cube when the image size is unknown).

        Measured cost (``tests/sensors/test_bias.py::test_affine_export_cost_on_real_rpcs``,
        on nodes between the fitting nodes): with cross terms |m2| = |n1| = 1e-4 (plus a
        few-pixel shift and |m1| = |n2| = 1e-4) the export differs from the corrected
        model by at most 4.6e-5 px (WorldView-1), 1.4e-5 px (WorldView-3), below 6e-6 px
        for the WorldView-2, Pleiades, SPOT6, SkySat, Planet, IKONOS RPCs in
        ../shared/data/rpc. The error grows linearly with the cross terms (4.6e-4 px at
        1e-3 for WorldView-1). :data:`AFFINE_EXPORT_MAX_ERR_PX` is the bound tested.
        """
        from saropt.sensors.rpc import RPCModel

        rpc = self.base
        if not isinstance(rpc, RPCModel):
            raise TypeError(f"to_rpc needs an RPCModel base, got {type(rpc).__name__}")
        b = self.bias
        if b.is_shift:
            return rpc.copy(LINE_OFF=rpc.line_off + b.n[0], SAMP_OFF=rpc.samp_off + b.m[0])
        new_lo, new_so = (float(x) for x in b.apply(rpc.line_off, rpc.samp_off))
        L, P, H = _export_grid(rpc)
        from saropt.sensors.rpc_kernels import monomials, rpc_poly

        mons = monomials(L, P, H)
        rn, cn = rpc._project_normalised(L, P, H)
        row = rpc.line_off + rpc.line_scale * rn
        col = rpc.samp_off + rpc.samp_scale * cn
        row2, col2 = b.apply(row, col)
        M = np.column_stack(mons)
        out = {}
        for key, den_key, target, den in (
            ("LINE_NUM_COEFF", "LINE_DEN_COEFF", (row2 - new_lo) / rpc.line_scale, rpc.line_den),
            ("SAMP_NUM_COEFF", "SAMP_DEN_COEFF", (col2 - new_so) / rpc.samp_scale, rpc.samp_den),
        ):
            num, *_ = np.linalg.lstsq(M, target * rpc_poly(den, mons), rcond=None)
            out[key] = num.tolist()
            out[den_key] = den.tolist()
        return rpc.copy(LINE_OFF=new_lo, SAMP_OFF=new_so, **out)


def _export_grid(rpc):
    """Normalised (L, P, H) fitting nodes of an affine export, flat arrays.

    Where the image size is known: a 21 x 21 grid over the image (pixel centres 0 ..
    rows-1, cols-1) at 9 heights over ``height_range``, localized with the RPC: the
    domain the model is used on. Otherwise the normalised validity cube [-1, 1]^3. (For
    RPCs whose ground box is far larger than the image, e.g. SkySat's 1 degree scales,
    a fit over the whole cube would trade image accuracy for the empty extrapolation.)
    """
    g = np.linspace(-1.0, 1.0, EXPORT_GRID_N)
    gh = np.linspace(-1.0, 1.0, EXPORT_GRID_NH)
    if rpc.shape is not None and rpc.height_range is not None:
        rows = np.linspace(0.0, rpc.shape[0] - 1.0, EXPORT_GRID_N)
        cols = np.linspace(0.0, rpc.shape[1] - 1.0, EXPORT_GRID_N)
        hs = np.linspace(rpc.height_range[0], rpc.height_range[1], EXPORT_GRID_NH)
        r, c, h = (a.ravel() for a in np.meshgrid(rows, cols, hs, indexing="ij"))
        try:
            lon, lat = rpc.localize(r, c, h, check_validity=False)
        except Exception:  # fall back to the cube where the image is not invertible
            logger.debug("affine export: image grid not localizable, fitting on the cube")
        else:
            L, P, H = rpc._norm_ground(lon, lat, h)
            return L.ravel(), P.ravel(), H.ravel()
    L, P, H = (a.ravel() for a in np.meshgrid(g, g, gh, indexing="ij"))
    return L, P, H


#: bound [px] on the difference between an affine-bias RPC export and the corrected model
#: for cross terms up to 1e-4 (measured worst 4.6e-5 px, WorldView-1; see
#: :meth:`BiasCorrectedModel.to_rpc`), asserted by tests/sensors/test_bias.py
AFFINE_EXPORT_MAX_ERR_PX = 1e-4
