"""In-memory TerraSAR-X-like SAR geometries for synthetic scenes and tests.

:func:`synthetic_model` places a circular Keplerian orbit (no perturbations; see
:func:`saropt.sensors.orbit.circular_orbit_states`) so that a given ground point is seen
at a given off-nadir angle and look side at zero Doppler, and returns the slant-range
:class:`~saropt.sensors.range_doppler.RangeDopplerModel` whose centre pixel images it.
"""

from __future__ import annotations

import numpy as np

from saropt.errors import InputError
from saropt.geodesy import geodetic_to_ecef
from saropt.sensors.orbit import Orbit, circular_orbit_states
from saropt.sensors.range_doppler import MAX_ITER, RangeDopplerModel


def synthetic_model(lon: float, lat: float, h: float, *, off_nadir_deg: float, rows: int,
                    cols: int, line_interval: float, range_pixel_spacing_m: float,
                    wavelength_m: float, look_side: str = "right", ascending: bool = True,
                    altitude_m: float = 514e3, inclination_deg: float = 97.44,
                    epoch="2015-06-01T05:00:00", state_vector_spacing_s: float = 10.0,
                    n_state_vectors: int = 16, **kwargs) -> RangeDopplerModel:
    """A slant-range model of a circular orbit whose centre pixel sees (lon, lat, h).

    Builds a TerraSAR-X-like geometry in memory (defaults: 514 km, 97.44 deg): the ascending
    node is found (Brent) so that the ground point is seen at ``off_nadir_deg`` on
    ``look_side`` at zero Doppler; row 0 / col 0 are then placed so that pixel
    ((rows-1)/2, (cols-1)/2) images the point. ``kwargs`` go to :class:`RangeDopplerModel`
    (e.g. ``height_range``). The state vectors span ``n_state_vectors`` *
    ``state_vector_spacing_s`` seconds centred on the scene.
    """
    from scipy.optimize import brentq

    tgt = np.array(geodetic_to_ecef(lon, lat, h), dtype=np.float64)
    sin_u = np.sin(np.radians(lat)) / np.sin(np.radians(inclination_deg))
    if abs(sin_u) > 1:
        raise InputError(f"latitude {lat} deg is never overflown at inclination "
                         f"{inclination_deg} deg", field="lat")
    u0 = np.degrees(np.arcsin(sin_u)) if ascending else 180.0 - np.degrees(np.arcsin(sin_u))
    half = 0.5 * (n_state_vectors - 1) * state_vector_spacing_s
    times = np.linspace(-half, half, n_state_vectors)
    sign = 1.0 if look_side == "right" else -1.0

    def orbit_for(raan):
        p, v = circular_orbit_states(times, altitude_m=altitude_m,
                                     inclination_deg=inclination_deg, raan_deg=raan,
                                     arg_latitude0_deg=u0)
        return Orbit(times, p, v, epoch)

    def zero_doppler(orb):
        t = 0.0
        for _ in range(MAX_ITER):
            st = orb.state(t)
            d = tgt - st.position
            step = -(st.velocity @ d) / (st.acceleration @ d - st.velocity @ st.velocity)
            t += step
            if abs(step) < 1e-12:
                break
        return t, orb.state(t)

    def signed_off_nadir(raan):
        orb = orbit_for(raan)
        _, st = zero_doppler(orb)
        d = tgt - st.position
        ang = np.degrees(np.arccos(-st.position @ d / np.linalg.norm(st.position)
                                   / np.linalg.norm(d)))
        side = np.sign(d @ RangeDopplerModel._right(st.position, st.velocity))
        return sign * side * ang - off_nadir_deg

    p0, _ = circular_orbit_states(np.zeros(1), altitude_m=altitude_m,
                                  inclination_deg=inclination_deg, raan_deg=0.0,
                                  arg_latitude0_deg=u0)
    raan0 = lon - np.degrees(np.arctan2(p0[0, 1], p0[0, 0]))
    grid = raan0 + np.linspace(-15.0, 15.0, 61)
    vals = np.array([signed_off_nadir(r) for r in grid])
    cross = np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))
    # keep the crossing nearest the guess (the other one is beyond the horizon)
    if cross.size == 0:
        raise InputError(f"off-nadir angle {off_nadir_deg} deg not reachable", field="off_nadir")
    k = cross[np.argmin(np.abs(grid[cross] - raan0))]
    raan = brentq(signed_off_nadir, grid[k], grid[k + 1], xtol=1e-12)
    orb = orbit_for(raan)
    tz, st = zero_doppler(orb)
    rng = float(np.linalg.norm(tgt - st.position))
    return RangeDopplerModel(
        orb, first_line_time=tz - 0.5 * (rows - 1) * line_interval, line_interval=line_interval,
        rows=rows, cols=cols, wavelength_m=wavelength_m,
        near_range_m=rng - 0.5 * (cols - 1) * range_pixel_spacing_m,
        range_pixel_spacing_m=range_pixel_spacing_m, look_side=look_side, **kwargs)
