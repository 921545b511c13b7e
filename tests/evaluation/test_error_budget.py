"""Error budget and accuracy-completeness curve (saropt.evaluation.error_budget) on truths
whose classes and errors are known by construction."""

import numpy as np
import pytest

from saropt.evaluation.error_budget import (
    SURFACE,
    VISIBILITY,
    accuracy_completeness,
    class_table,
    error_budget,
    surface_classes,
    visibility_classes,
)


def _truth(shape=(80, 120)):
    h = np.full(shape, 100.0)
    h[20:50, 30:70] = 120.0                      # a 20 m building
    seen = np.ones(shape)
    seen[:, 100:] = 0.0                          # hidden from the optical camera
    cross = np.ones(shape)
    cross[60:, :20] = 2.0                        # layover
    h[:5, :5] = np.nan                           # radar shadow
    return np.stack([np.zeros(shape), seen, h, cross])


def test_classes():
    t = _truth()
    vis = visibility_classes(t[1], t[3], t[2])
    assert vis[0, 0] == VISIBILITY.index("no_truth")
    assert vis[70, 10] == VISIBILITY.index("layover")
    assert vis[10, 110] == VISIBILITY.index("hidden_from_optical")
    assert vis[10, 50] == VISIBILITY.index("seen_by_both")
    surf = surface_classes(t[2])
    assert surf[35, 50] == SURFACE.index("elevated")
    assert surf[10, 80] == SURFACE.index("ground")
    assert surf[20, 50] == SURFACE.index("edge") and surf[19, 50] == SURFACE.index("edge")
    assert surf[0, 0] == 255


def test_class_table_contributions_sum_to_one():
    err = np.array([0.1, 0.2, 5.0, 6.0, 7.0, 0.3])
    cls = np.array([0, 0, 1, 1, 1, 0])
    tab = class_table(err, cls, ("a", "b"))
    assert tab["a"]["median_abs_height_error_m"] == pytest.approx(0.2)
    assert tab["b"]["within_1m"] == 0.0
    assert tab["a"]["share_of_points_worse_than_median"] + \
        tab["b"]["share_of_points_worse_than_median"] == pytest.approx(1.0)
    assert tab["b"]["share_of_points_worse_than_median"] == 1.0


def test_a_perfect_ranking_beats_a_random_one():
    rng = np.random.default_rng(1)
    err = np.where(rng.random(5000) < 0.7, 5.0, 0.2)         # error rate 0.7
    perfect = accuracy_completeness(err, -err, 10000)
    shuffled = accuracy_completeness(err, rng.random(err.size), 10000)
    assert perfect["auc"] == pytest.approx(perfect["optimal_auc"], abs=0.01)
    assert shuffled["auc"] == pytest.approx(0.7, abs=0.02)
    assert perfect["points"][0]["within_1m"] == 1.0
    assert perfect["points"][-1]["share_of_sar_pixels"] == pytest.approx(0.5)


def test_budget_of_a_match_with_known_errors():
    t = _truth()
    height = t[2] + 0.5                                       # right everywhere ...
    height[20:50, 30:70] = 100.0                              # ... but the roof is ground
    conf = np.where(np.isfinite(height), 0.9, np.nan)
    conf[20:50, 30:70] = 0.1
    kept = conf >= 0.5
    b = error_budget(height, kept, conf, t)
    assert b["kept"]["surface"]["elevated"]["points"] == 0
    assert b["kept"]["within_1m"] == 1.0
    assert b["all_consistent"]["surface"]["elevated"]["median_abs_height_error_m"] == 20.0
    assert b["curve"]["auc"] < b["curve"]["random_auc"]


class _GridRPC:
    """A stand-in SAR model: pixel (r, c) looks straight down on (lon, lat), any height."""

    STEP_DEG = 1e-5

    def localize(self, row, col, h, *, check_validity=True):
        return 10.0 + col * self.STEP_DEG, 50.0 - row * self.STEP_DEG


def test_surface_distance_counts_any_surface_within_the_radius():
    import pyproj
    from affine import Affine

    from saropt.evaluation.error_budget import surface_distance, surface_span
    from saropt.io.dem import DEM

    step = _GridRPC.STEP_DEG  # about 1.1 m north-south: the radius reaches one post
    z = np.full((60, 60), 100.0)
    z[:, 30:] = 120.0                            # a roof east of column 30
    z[50:, :10] = np.nan                         # a void
    dsm = DEM(z, Affine(step, 0, 10.0 - step / 2, 0, -step, 50.0 + step / 2),
              pyproj.CRS.from_epsg(4326))
    h = np.full((4, 4), np.nan)
    h[0, 0] = 100.5                              # 0.5 m above flat ground: 0.5
    h[0, 1] = 103.0                              # 3 m above open ground: 3
    h[0, 2] = 110.0                              # ground beside the roof edge: facade span
    h[0, 3] = 119.0                              # 1 m below the roof: 1
    h[1, 0] = 100.0                              # on the void: no surface
    rows = np.array([[10, 10, 10, 10], [55, 0, 0, 0]] + [[0] * 4] * 2)
    cols = np.array([[5, 10, 29, 40], [5, 0, 0, 0]] + [[0] * 4] * 2)

    class _Placed(_GridRPC):
        def localize(self, row, col, hh, *, check_validity=True):
            r = rows[row.astype(int), col.astype(int)]
            c = cols[row.astype(int), col.astype(int)]
            return super().localize(r, c, hh)

    d = surface_distance(_Placed(), h, surface_span(dsm))
    assert d[0, 0] == pytest.approx(0.5)
    assert d[0, 1] == pytest.approx(3.0)
    assert d[0, 2] == pytest.approx(0.0)
    assert d[0, 3] == pytest.approx(1.0)
    assert np.isnan(d[1, 0]) and np.isnan(d[2, 2])
