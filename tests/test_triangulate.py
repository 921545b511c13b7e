"""Layer 1, triangulation: least-squares ground point from >= 2 views of any SensorModel."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import shared_file
from saropt.geodesy import geodetic_to_ecef
from saropt.sensors.bias import BiasCorrectedModel, ImageBias
from saropt.sensors.rpc import N_TERMS, RPCModel
from saropt.triangulate import triangulate
from saropt.io.rpc_readers import read_rpc

#: VisSat's reported reprojection error of its answer [px] (task.txt line 2)
VISSAT_REPROJ_PX = 1.4167745503838418
#: VisSat's answer (task.txt line 1): lat, lon, alt [deg, deg, m]
VISSAT_LAT, VISSAT_LON, VISSAT_ALT = 30.325695774493152, -81.66478107361556, 38.195377069636535
#: our RPC evaluation vs VisSat's at its own answer [px] (same formula, double precision)
VISSAT_MODEL_PX = 1e-9
#: distance to VisSat's answer [m]. The issue asks 0.1 m, but VisSat's point is not the
#: least-squares minimum: our Gauss-Newton point (and scipy's least_squares started at
#: VisSat's point) has a lower RMS reprojection error (1.38994 px vs 1.41677 px) and lies
#: 0.219 m from VisSat's (mostly in height: 0.21 m; 0.06 m horizontally; measured). The
#: horizontal part is held to the issue's 0.1 m, the 3-D distance to 0.25 m.
VISSAT_HORIZONTAL_M = 0.1
VISSAT_3D_M = 0.25
#: shareloc's two-view ECEF answer (triangulation/README) and tolerance [m] (issue 2)
SHARELOC_ECEF = (4584341.53074182290583848953247, 572313.952956325956620275974274,
                 4382784.34315186273306608200073)  # fmt: skip
SHARELOC_TOL_M = 0.1
#: shareloc's line-of-sight points (README "WG84"), reproduced by localize [deg]
SHARELOC_LOS_DEG = 1e-9
#: synthetic exact intersection tolerance [m]
EXACT_M = 1e-4


def _vissat():
    d = "triangulation/vissat"
    models = [read_rpc(shared_file(*d.split("/"), f)) for f in
              ("000_20141005160138.json", "001_20141005160149.json", "002_20141011155720.json")]  # fmt: skip
    track = np.loadtxt(shared_file(*d.split("/"), "track.txt"))  # col row per view
    return models, track[:, 1], track[:, 0]


def _enu_dist(lon, lat, h, lon0, lat0, h0):
    a = np.array(geodetic_to_ecef(lon, lat, h))
    b = np.array(geodetic_to_ecef(lon0, lat0, h0))
    up = np.array(geodetic_to_ecef(lon0, lat0, h0 + 1.0)) - b
    d = a - b
    return np.linalg.norm(d), np.linalg.norm(d - np.dot(d, up) * up)


def test_vissat_three_views():
    models, rows, cols = _vissat()
    # 1. our projection reproduces VisSat's reprojection error at VisSat's own point
    err = [np.hypot(*(np.array(m.project(VISSAT_LON, VISSAT_LAT, VISSAT_ALT)) - (r, c)))
           for m, r, c in zip(models, rows, cols)]  # fmt: skip
    assert abs(np.sqrt(np.mean(np.square(err))) - VISSAT_REPROJ_PX) < VISSAT_MODEL_PX
    # 2. our least-squares point
    lon, lat, h, res = triangulate(models, list(rows), list(cols))
    assert res.shape == (3,)
    rms = float(np.sqrt(np.mean(res**2)))
    assert rms <= VISSAT_REPROJ_PX  # at least as good a fit as VisSat's ...
    assert rms == pytest.approx(VISSAT_REPROJ_PX, abs=0.05)  # ... and near it
    d3, dh = _enu_dist(lon, lat, h, VISSAT_LON, VISSAT_LAT, VISSAT_ALT)
    assert dh < VISSAT_HORIZONTAL_M and d3 < VISSAT_3D_M


def test_vissat_point_is_the_least_squares_minimum():
    """scipy's least_squares from VisSat's answer lands on our point."""
    from scipy.optimize import least_squares

    models, rows, cols = _vissat()

    def f(x):
        return np.concatenate([np.array(m.project(*x)) - (r, c) for m, r, c in zip(models, rows, cols)])

    s = least_squares(f, [VISSAT_LON, VISSAT_LAT, VISSAT_ALT], x_scale=[1e-5, 1e-5, 1.0],
                      xtol=1e-15, ftol=1e-15, gtol=1e-15)  # fmt: skip
    lon, lat, h, _ = triangulate(models, list(rows), list(cols))
    assert _enu_dist(lon, lat, h, *s.x)[0] < 1e-3


def test_shareloc_two_views():
    left = read_rpc(shared_file("rpc", "RPC_P1BP--2017092838284574CP.XML"))
    right = read_rpc(shared_file("rpc", "RPC_P1BP--2017092838319324CP.XML"))
    shared_file("triangulation", "shareloc_README")
    # README "3D low" sensor coordinates, printed (col, row); they are what shareloc
    # intersected (for the right view 0.5 px below its "right sensor" line)
    lc, lr = 10121.0657280102386721409857273, 10235.9310147135147417429834604
    rc, rr = 10472.1832935943566553760319948, 10018.4917330250955274095758796
    # its line-of-sight points at two heights, reproduced by our localization
    for m, r, c, h, lon, lat in [
        (left, lr, lc, 310.0, 7.11582885957905286744562545209, 43.6835627149440313132799929008),
        (left, lr, lc, 850.0, 7.11526088296757386331137240632, 43.684281179313565246502548689),
        (right, rr, rc, 355.0, 7.11549436551774139303461197414, 43.6828066638668275345480651595),
        (right, rr, rc, 985.0, 7.11407954217236504490529114264, 43.6815849651619245719302853104),
    ]:
        lo, la = m.localize(r, c, h)
        assert abs(lo - lon) < SHARELOC_LOS_DEG and abs(la - lat) < SHARELOC_LOS_DEG
    lon, lat, h, res = triangulate([left, right], [lr, rr], [lc, rc])
    x = np.array(geodetic_to_ecef(lon, lat, h))
    assert np.linalg.norm(x - SHARELOC_ECEF) < SHARELOC_TOL_M
    assert np.all(res < 1.0)  # the SIFT match is not exactly epipolar: ~0.8 px each


def _synthetic_pair():
    """Two synthetic RPCs looking at the same area from opposite sides (+-0.5 px/m)."""
    def rpc(k):
        ln = [0.0] * N_TERMS
        ln[2], ln[3] = -1.0, 0.0
        sn = [0.0] * N_TERMS
        sn[1], sn[3], sn[4] = 1.0, k, 1e-3
        den = [1.0, 1e-3] + [0.0] * (N_TERMS - 2)
        return RPCModel.from_gdal(dict(
            LINE_OFF=1000, SAMP_OFF=1000, LAT_OFF=48.1, LONG_OFF=11.5, HEIGHT_OFF=500,
            LINE_SCALE=1000, SAMP_SCALE=1000, LAT_SCALE=0.01, LONG_SCALE=0.015,
            HEIGHT_SCALE=500, LINE_NUM_COEFF=ln, LINE_DEN_COEFF=den, SAMP_NUM_COEFF=sn,
            SAMP_DEN_COEFF=den,
        ))  # fmt: skip

    return rpc(0.25), rpc(-0.3)


def test_synthetic_exact_vectorised_and_masked():
    a, b = _synthetic_pair()
    rng = np.random.default_rng(12)
    lon = rng.uniform(11.495, 11.505, (3, 4))
    lat = rng.uniform(48.095, 48.105, (3, 4))
    h = rng.uniform(100, 900, (3, 4))
    ra, ca = a.project(lon, lat, h)
    rb, cb = b.project(lon, lat, h)
    c = BiasCorrectedModel(a, ImageBias.affine(1.0, 1e-4, 0.0, -2.0, 0.0, 1e-4))  # any SensorModel
    rc, cc = c.project(lon, lat, h)
    ra_m = ra.copy()
    ra_m[0, 0] = np.nan  # not seen in view a (b and c still intersect well)
    lo, la, hh, res = triangulate([a, b, c], [ra_m, rb, rc], [ca, cb, cc], h0=0.0)
    assert lo.shape == (3, 4) and res.shape == (3, 3, 4)
    d = np.sqrt(sum((x - y) ** 2 for x, y in zip(geodetic_to_ecef(lo, la, hh), geodetic_to_ecef(lon, lat, h))))
    assert d.max() < EXACT_M
    assert np.isnan(res[0, 0, 0]) and np.nanmax(res) < 1e-6
    # a point seen by one view only has no intersection
    lo1, _, _, res1 = triangulate([a, b], [ra[0, 0], np.nan], [ca[0, 0], np.nan])
    assert np.isnan(lo1) and np.all(np.isnan(res1))


def test_noisy_residuals_are_per_view_reprojection_errors():
    a, b = _synthetic_pair()
    ra, ca = a.project(11.5, 48.1, 400.0)
    rb, cb = b.project(11.5, 48.1, 400.0)
    lon, lat, h, res = triangulate([a, b], [ra + 0.3, rb], [ca, cb - 0.2])
    for m, r, c, e in zip((a, b), (ra + 0.3, rb), (ca, cb - 0.2), res):
        pr, pc = m.project(lon, lat, h)
        assert e == pytest.approx(np.hypot(pr - r, pc - c), abs=1e-9)
    assert 0.0 < res.max() < 0.5


def test_needs_two_views():
    a, _ = _synthetic_pair()
    with pytest.raises(ValueError):
        triangulate([a], [1.0], [1.0])


def test_parallel_rays_are_flagged(caplog):
    """A view and a slightly scaled copy of it see along the same rays: logged as weak."""
    a, b = _synthetic_pair()
    c = BiasCorrectedModel(a, ImageBias.affine(1.0, 1e-4, 0.0, -2.0, 0.0, 1e-4))
    ra, ca = a.project(11.5, 48.1, 300.0)
    rc, cc = c.project(11.5, 48.1, 300.0)
    with caplog.at_level("WARNING", logger="saropt.triangulate"):
        triangulate([a, c], [ra, rc], [ca, cc])
    assert "near-parallel rays" in caplog.text
    caplog.clear()
    rb, cb = b.project(11.5, 48.1, 300.0)
    with caplog.at_level("WARNING", logger="saropt.triangulate"):
        triangulate([a, b], [ra, rb], [ca, cb])
    assert "near-parallel" not in caplog.text
