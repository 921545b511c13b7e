"""Orbit interpolation: physical sanity on real orbits, accuracy, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.errors import InputError, OutsideValidityError
from saropt.sensors.orbit import Orbit, circular_orbit_states, to_datetime64, to_seconds
from tests.conftest import shared_file

S1_S3 = ("sar", "sentinel1", "S1A_S3_SLC__1SDV_20210401T152855_20210401T152914_037258_04638E_6001.SAFE",
         "annotation", "s1a-s3-slc-vh-20210401t152855-20210401t152914-037258-04638e-001.xml")
ICEYE_GRD = ("sar", "iceye", "ICEYE_GRD_54549_20210427T215124_hollow_10x10pixels_fake_0.tif")

#: leave-one-out position error of 8-point Lagrange on 10 s Sentinel-1 vectors [m];
#: measured 0.9 mm, 1 cm is 1/200 of a range pixel
LOO_POS_TOL_M = 0.01
#: same for velocity [m/s] (measured 1.8e-6 m/s)
LOO_VEL_TOL_MS = 1e-4
#: Keplerian circle sampled at 10 s, interpolated at mid-nodes [m]
KEPLER_POS_TOL_M = 1e-3


def s1_orbit() -> Orbit:
    from saropt.io.sentinel1 import read_s1_annotation

    return read_s1_annotation(shared_file(*S1_S3))[0].orbit


def iceye_orbit() -> Orbit:
    from saropt.io.iceye import read_iceye_geotiff

    return read_iceye_geotiff(shared_file(*ICEYE_GRD))[0].orbit


@pytest.mark.realdata
@pytest.mark.parametrize("name, radius, speed", [
    ("s1", (7.05e6, 7.10e6), (7.55e3, 7.62e3)),      # Sentinel-1: 693 km altitude
    ("iceye", (6.85e6, 6.95e6), (7.5e3, 7.7e3)),     # ICEYE-X9: about 540 km
])
def test_real_orbits_are_physical(name, radius, speed):
    orbit = s1_orbit() if name == "s1" else iceye_orbit()
    t = np.linspace(*orbit.interval, 101)
    st = orbit.state(t)
    r = np.linalg.norm(st.position, axis=-1)
    v = np.linalg.norm(st.velocity, axis=-1)
    a = np.linalg.norm(st.acceleration, axis=-1)
    assert np.all((r > radius[0]) & (r < radius[1]))
    assert np.all((v > speed[0]) & (v < speed[1]))
    # gravity GM/r^2 (7.9-8.5 m/s^2) plus Earth-fixed-frame terms (< 1.2 m/s^2)
    assert np.all((a > 7.0) & (a < 10.0))
    # a near-circular orbit: velocity nearly perpendicular to the radius
    cos = np.einsum("ij,ij->i", st.position, st.velocity) / (r * v)
    assert np.all(np.abs(cos) < 0.01)


@pytest.mark.realdata
def test_lagrange_leave_one_out_on_sentinel1():
    o = s1_orbit()
    for k in range(3, o.times.size - 3):
        keep = np.arange(o.times.size) != k
        oo = Orbit(o.times[keep], o.positions[keep], o.velocities[keep], o.epoch)
        st = oo.state(o.times[k])
        assert np.linalg.norm(st.position - o.positions[k]) < LOO_POS_TOL_M
        assert np.linalg.norm(st.velocity - o.velocities[k]) < LOO_VEL_TOL_MS


@pytest.mark.parametrize("method", ["lagrange", "hermite"])
def test_kepler_circle_interpolation(method):
    times = np.arange(0.0, 160.0, 10.0)
    kw = {"altitude_m": 514e3, "inclination_deg": 97.44, "raan_deg": 30.0, "arg_latitude0_deg": 40.0}
    p, v = circular_orbit_states(times, **kw)
    orbit = Orbit(times, p, v, "2015-01-01T00:00:00", method=method)
    tq = times[3:-3] + 5.0
    pq, vq = circular_orbit_states(tq, **kw)
    st = orbit.state(tq)
    assert np.abs(st.position - pq).max() < KEPLER_POS_TOL_M
    assert np.abs(st.velocity - vq).max() < 1e-4
    # acceleration is the derivative of the velocity (central difference, 1 ms step)
    dv = (orbit.velocity(tq + 1e-3) - orbit.velocity(tq - 1e-3)) / 2e-3
    assert np.abs(dv - st.acceleration).max() < 1e-5


def test_shapes_scalar_and_array():
    times = np.arange(0.0, 100.0, 10.0)
    p, v = circular_orbit_states(times, altitude_m=5e5, inclination_deg=98, raan_deg=0,
                                 arg_latitude0_deg=0)
    o = Orbit(times, p, v, "2020-01-01")
    assert o.position(50.0).shape == (3,)
    assert o.state(np.zeros((2, 4)) + 50).acceleration.shape == (2, 4, 3)


def test_time_conversion_round_trip():
    epoch = np.datetime64("2021-04-01T15:27:54.000000", "ns")
    t = np.array(["2021-04-01T15:28:55.111501123", "2021-04-01T15:27:53.5"], "datetime64[ns]")
    s = to_seconds(t, epoch)
    assert s[0] == pytest.approx(61.111501123, abs=1e-9)
    assert s[1] == pytest.approx(-0.5, abs=1e-12)
    assert np.all(to_datetime64(s, epoch) == t)


def _vectors(n):
    times = np.arange(n) * 10.0
    p, v = circular_orbit_states(times, altitude_m=5e5, inclination_deg=98, raan_deg=0,
                                 arg_latitude0_deg=0)
    return times, p, v


def test_outside_interval_is_an_error():
    o = Orbit(*_vectors(10), "2020-01-01")
    with pytest.raises(OutsideValidityError) as err:
        o.state(np.array([10.0, 95.0, -1.0]))
    assert list(err.value.indices) == [1, 2]


def test_too_few_vectors_is_an_error():
    with pytest.raises(InputError, match="needs at least 8"):
        Orbit(*_vectors(7), "2020-01-01")
    Orbit(*_vectors(4), "2020-01-01", method="hermite")  # 4 is enough for Hermite
    with pytest.raises(InputError, match="at least 4"):
        Orbit(*_vectors(3), "2020-01-01", method="hermite")


def test_bad_vectors_are_errors():
    t, p, v = _vectors(10)
    t2 = t.copy()
    t2[5] = t2[4]
    with pytest.raises(InputError, match="strictly increasing"):
        Orbit(t2, p, v, "2020-01-01")
    with pytest.raises(InputError, match="below the Earth"):
        Orbit(t, p / 1000.0, v, "2020-01-01")  # kilometres instead of metres
    p2 = p.copy()
    p2[2, 1] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        Orbit(t, p2, v, "2020-01-01")
    with pytest.raises(InputError, match="method"):
        Orbit(t, p, v, "2020-01-01", method="spline")


def test_polyfit_smooths_noisy_vectors():
    """A least-squares orbit through noisy vectors stays within the noise of the truth."""
    times = np.arange(0.0, 8.05, 0.1)
    kw = {"altitude_m": 540e3, "inclination_deg": 97.7, "raan_deg": 10.0, "arg_latitude0_deg": 45.0}
    p, v = circular_orbit_states(times, **kw)
    rng = np.random.default_rng(5)
    noisy = Orbit(times, p + rng.normal(0, 3e-4, p.shape), v + rng.normal(0, 1.3e-5, v.shape),
                  "2021-04-27", method="polyfit")
    tq = np.linspace(0.05, 7.95, 50)
    pq, vq = circular_orbit_states(tq, **kw)
    st = noisy.state(tq)
    assert noisy.fit_residual_m < 6e-4
    assert np.abs(st.position - pq).max() < 3e-4      # below the 0.3 mm noise
    assert np.abs(st.velocity - vq).max() < 1.3e-5   # below the velocity noise
    with pytest.raises(InputError, match="needs at least 6"):
        Orbit(times[:5], p[:5], v[:5], "2021-04-27", method="polyfit")
