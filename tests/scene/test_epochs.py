"""The city at each acquisition date (issue 13): cars anew, roof objects mostly kept,
buildings built / demolished / re-roofed, leaf state from the date."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.config import load_area
from saropt.scene import city as C
from saropt.scene import epochs as E
from saropt.scene.geometry import GridSpec

from tests.conftest import REPO_ROOT

SCHEMA = REPO_ROOT / "workflow" / "schemas" / "area.schema.yaml"
GRID = GridSpec(691000.0, 5334000.0, 0.5, (500, 700), 32632)
#: Munich's dates (area file): SAR 2015-03-22 (leaf-off), optical 2012-07-12 (leaf-on)
SAR_DATE, OPT_DATE = "2015-03-22T05:25:00Z", "2012-07-12T09:45:00Z"
#: two independent car draws cover about 3 % of the asphalt each, so by chance about 3 % of
#: one date's car cells hold a car at the other date too; far below a kept share
CARS_SHARED_MAX = 0.15
#: roof objects survive 2.7 years with probability exp(-2.7 / 15) = 0.84
ROOF_KEPT_MIN = 0.7


@pytest.fixture(scope="module")
def base():
    recipe = load_area(REPO_ROOT / "config" / "areas" / "tiny.yaml", SCHEMA)["city"]
    return C.generate_city(recipe, GRID, 570.0, 11)


def _both(base, sar_date=SAR_DATE, opt_date=OPT_DATE, seed=11):
    eps = E.epochs(sar_date, opt_date, 48.14)
    plan = E.plan_changes(base, eps, seed)
    return plan, {k: E.city_at(base, plan, eps[k], seed)[0] for k in E.EPOCHS}


def test_leaf_state_from_date_and_hemisphere():
    assert not E.leaf_on("2015-03-22T05:25:00", 48.1)
    assert E.leaf_on("2012-07-12T09:45:00", 48.1)
    assert E.leaf_on("2013-10-19T05:17:00", 52.5) and not E.leaf_on("2013-04-20T10:05:00", 52.5)
    # the seasons turn south of the equator
    assert not E.leaf_on("2012-07-12T09:45:00", -33.9) and E.leaf_on("2015-01-10T00:00:00", -33.9)


def test_cars_of_the_two_dates_do_not_coincide_roof_objects_mostly_stay(base):
    _, cities = _both(base)
    a, b = cities["sar"].clutter, cities["optical"].clutter
    cars_a, cars_b = a.kind == E.CAR, b.kind == E.CAR
    assert cars_a.sum() > 1000 and cars_b.sum() > 1000
    assert (cars_a & cars_b).sum() / cars_a.sum() < CARS_SHARED_MAX
    roof_a = a.centre & (a.kind == E.ROOF_OBJECT)
    roof_b = b.centre & (b.kind == E.ROOF_OBJECT)
    kept = (roof_a & roof_b).sum() / roof_a.sum()
    assert kept > ROOF_KEPT_MIN and kept < 1.0


def test_a_changed_building_is_at_one_date_only(base):
    plan, cities = _both(base)
    assert plan.years_apart == pytest.approx(2.69, abs=0.01) and plan.later == "sar"
    n_absent = sum(len(v) for v in plan.absent.values())
    assert n_absent >= 1 and plan.reroofed
    for epoch, ids in plan.absent.items():
        other = "optical" if epoch == "sar" else "sar"
        for bid in ids:
            assert not (cities[epoch].building == bid).any()
            assert (cities[other].building == bid).any()
            # where it stood: bare ground at its absent date
            cells = cities[other].building == bid
            assert np.abs(cities[epoch].dsm[cells] - base.ground[cells]).max() < 3.0
    # a re-roofed building has its new roof at the later date only
    bid, code = next(iter(plan.reroofed.items()))
    sel = base.building == bid
    sel &= cities["sar"].building == bid
    assert (cities["sar"].material[sel] == code).all()
    assert (cities["optical"].material[sel] == base.material[sel]).all()


def test_same_date_same_city(base):
    plan, cities = _both(base, SAR_DATE, SAR_DATE)
    assert plan.years_apart == 0 and not plan.changed_buildings
    assert np.array_equal(cities["sar"].dsm, cities["optical"].dsm)
    assert np.array_equal(cities["sar"].clutter.key, cities["optical"].clutter.key)


def test_city_at_leaves_the_base_city_alone_unless_told(base):
    dsm, mat = base.dsm.copy(), base.material.copy()
    plan, _ = _both(base)
    assert np.array_equal(base.dsm, dsm) and np.array_equal(base.material, mat)
    assert base.clutter is None and base.epoch is None
