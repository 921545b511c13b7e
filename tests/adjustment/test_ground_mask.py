"""Which SAR pixels the automatic registration may use (saropt.adjustment.ground_mask): one
20 m box on flat ground, a SAR looking along +x at 23 deg incidence (its ground point moves
2.36 m toward the sensor per metre of height), a nadir optical sensor."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.adjustment.ground_mask import clean_ground, surface_grid
from saropt.adjustment.optical_in_sar import SarGround

#: horizontal displacement of a SAR pixel's ground point per metre of height [m / m]
COT_INCIDENCE = 2.36
BOX_M = 20.0


class _Nadir:
    """An optical model that looks straight down (its ground point does not move with h)."""

    def localize(self, row, col, h):
        return np.asarray(col, float) * 0 + 11.0, np.asarray(row, float) * 0 + 48.0


def test_layover_and_shadow_in_front_of_and_behind_a_box():
    # ground grid 0..200 m in x, 0..20 m in y, every 0.25 m; a box x 100..120 m of 20 m
    gx, gy = np.meshgrid(np.arange(0, 200, 0.25), np.arange(0, 20, 0.25))
    gz = np.where((gx >= 100) & (gx < 120), BOX_M, 0.0)
    crs = "EPSG:32632"
    surface = surface_grid(np.c_[gx.ravel(), gy.ravel(), gz.ravel()], crs)
    # SAR pixels on the ground along x (y = 10 m), the sensor toward +x
    x = np.arange(0.5, 100.0, 1.0)[None, :]
    shape = x.shape
    ground = SarGround(height=np.zeros(shape), x=x, y=np.full(shape, 10.0),
                       bx=np.full(shape, COT_INCIDENCE), by=np.zeros(shape),
                       settled=np.ones(shape, bool), opt_row=np.zeros(shape),
                       opt_col=np.zeros(shape), crs=crs)
    m = clean_ground(ground, surface, _Nadir())
    d = 100.0 - x[0]  # distance to the box toward the sensor [m]
    # a roof point at height 20 m lies on the iso-range circle of ground at up to 47 m
    assert m["layover"][0, d < 45].all() and not m["layover"][0, d > 50].any()
    # the box stands between these points and the sensor: it hides them from the SAR up to
    # 20 m x tan(incidence) = 8.5 m from its wall (SAR shadow)
    assert m["sar_shadow"][0, d < 8].all() and not m["sar_shadow"][0, d > 10].any()
    assert not m["optical_hidden"].any()
    assert m["clean"][0, d > 50].all() and not m["clean"][0, d < 45].any()
    assert 0 < m["shares"]["clean"] < 1


class _Sar:
    """A SAR model whose ground points sit near 11 E, 48 N whatever the height."""

    def localize(self, row, col, h):
        return 11.0 + np.asarray(col, float) * 1e-5, 48.0 + np.asarray(row, float) * 1e-5


def test_a_surface_of_another_place_is_refused_naming_the_file():
    from saropt.adjustment.optical_in_sar import HeightGrid, sar_ground
    from saropt.errors import InputError

    elsewhere = HeightGrid(np.zeros((10, 10)), 0.0, 10.0, 1.0, "EPSG:32632")  # x 0..10 m
    with pytest.raises(InputError, match="no height under the SAR image") as err:
        sar_ground(_Sar(), _Nadir(), (20, 30), elsewhere, 500.0, source="lidar.laz")
    assert err.value.path == "lidar.laz"
