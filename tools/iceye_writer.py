"""Write a saropt zero-Doppler SAR image as an ICEYE SLC-like HDF5 product.

A test and tooling helper, not part of the pipeline: it turns the synthetic scene's SAR
(``results/{area}/scene/sar.xml`` + ``sar.tif``) into the product an ICEYE user brings
(``tests/workflow/test_product_areas.py``). The structure is the real product's (ICEYE SAR
Product Format v2.x: flat HDF5 datasets, names, types and shapes as in the real SLC of
shared/data/sar/iceye, which the tests compare it with); the content is the scene's:

- geometry: ``zerodoppler_start_utc`` / ``_end_utc``, ``azimuth_time_interval``,
  ``first_pixel_time``, ``slant_range_to_first_pixel``, ``range_sampling_rate``,
  ``slant_range_spacing``, ``carrier_frequency``, ``look_side``, the corner / centre
  ``coord_*`` (1-based column, line, lat, lon at ``avg_scene_height``);
- orbit: state vectors every :data:`STATE_VECTOR_STEP_S` over the image +-
  :data:`ORBIT_PAD_S` (ICEYE's 0.1 s over about 8 s), sampled from the scene's orbit; the
  reader fits them with its degree-5 polynomial (:mod:`saropt.io.iceye`), so the written
  orbit is the scene's to that fit's residual (logged);
- pixels ``s_i`` / ``s_q``: float32 (``sample_precision`` float32, one of the two values
  ICEYE uses; the real file's are float32 too), the scene's amplitude with a seeded
  random phase;
- zero Doppler centroid estimates and the Doppler rate of the orbit, so that sarpy's
  ICEYE reader (an independent one) can form its SICD from the file.

Not written (no reader here uses them): the vendor RPC group, attitude (``angX`` ...),
antenna pattern, beam angles, range spreading loss and local incidence vectors. Times are
written to the microsecond, as ICEYE writes them: the first line moves by up to 0.5 us.

Usage::

    python3 tools/iceye_writer.py results/tiny/scene/sar.xml results/tiny/scene/sar.tif out.h5
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import numpy as np

from saropt.geodesy import SPEED_OF_LIGHT
from saropt.io.atomic import atomic_path
from saropt.io.raster import read_raster
from saropt.io.terrasarx import read_tsx_annotation
from saropt.sensors.range_doppler import RangeDopplerModel

try:
    from tools.s1_writer import s1_time
except ModuleNotFoundError:  # run as its docstring says: python3 tools/iceye_writer.py ...
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tools.s1_writer import s1_time

log = logging.getLogger(__name__)

#: state vector spacing [s] (ICEYE precise orbits: 0.1 s)
STATE_VECTOR_STEP_S = 0.1
#: orbit span written beyond the image's first and last line [s]
ORBIT_PAD_S = 4.0
#: degree of the Doppler-rate polynomial of range time [-] (ICEYE: 3)
DOPPLER_RATE_ORDER = 3
#: the ICEYE Product Format version the fields follow
SPEC_VERSION = 2.2


def _s(text: str) -> np.bytes_:
    return np.bytes_(text.encode())


def _doppler_rate(model: RangeDopplerModel, t_mid: float, height_m: float, tau_ref: float):
    """Doppler rate [Hz/s] as a polynomial of two-way range time - ``tau_ref`` [s]: the
    zero-Doppler -(2 / lambda) (|V|^2 + (S - T).A) / R at the middle line."""
    rows, cols = model.shape
    c = np.linspace(0, cols - 1, 16)
    r = np.full(c.shape, 0.5 * (rows - 1))
    geo = model.look_geometry(r, c, np.full(c.shape, height_m))
    acc = np.asarray(model.orbit.state(t_mid).acceleration, float).ravel()
    vel = np.asarray(model.orbit.state(t_mid).velocity, float).ravel()
    rng = geo.slant_range
    rate = -(2.0 / model.wavelength_m) * (vel @ vel - rng * (geo.look @ acc)) / rng
    tau = 2.0 * rng / SPEED_OF_LIGHT - tau_ref
    return np.polynomial.polynomial.polyfit(tau, rate, DOPPLER_RATE_ORDER)


def iceye_datasets(model: RangeDopplerModel, amplitude: np.ndarray, *, height_m: float,
                   seed: int = 0, polarisation: str = "VV", orbit_direction: str = "DESCENDING",
                   name: str = "ICEYE_SAROPT_SLC_SM") -> dict[str, np.ndarray]:
    """The HDF5 datasets (name -> value) of the product (see module doc)."""
    from tools.sicd_writer import complex_pixels

    if model.ground_range is not None or model.doppler_centroid is not None:
        raise ValueError("only a zero-Doppler slant-range model maps to an ICEYE SLC")
    if model.line_interval <= 0:
        raise ValueError("ICEYE SLC rows go forward in time from zerodoppler_start_utc")
    if tuple(amplitude.shape) != tuple(model.shape):
        raise ValueError(f"image {amplitude.shape} px, model {model.shape} px")
    rows, cols = model.shape
    assert model.near_range_m is not None and model.range_pixel_spacing_m is not None
    epoch = model.orbit.epoch
    t0, t1 = model.first_line_time, float(model.azimuth_time(rows - 1))
    k0 = np.floor((t0 - ORBIT_PAD_S) / STATE_VECTOR_STEP_S)
    k1 = np.ceil((t1 + ORBIT_PAD_S) / STATE_VECTOR_STEP_S)
    tv = np.arange(k0, k1 + 1) * STATE_VECTOR_STEP_S
    state = model.orbit.state(tv)
    pos, vel = np.asarray(state.position, float), np.asarray(state.velocity, float)
    fs = 0.5 * SPEED_OF_LIGHT / model.range_pixel_spacing_m
    tau0 = 2.0 * model.near_range_m / SPEED_OF_LIGHT
    tau_ref = tau0 + cols / (2.0 * fs)  # sarpy's zd_ref_time: the middle of the swath
    corners = {"coord_first_near": (0, 0), "coord_first_far": (0, cols - 1),
               "coord_last_near": (rows - 1, 0), "coord_last_far": (rows - 1, cols - 1),
               "coord_center": (rows // 2, cols // 2)}
    pixels = complex_pixels(np.asarray(amplitude, np.float64), seed)
    inc = [float(model.incidence_angle(rows // 2, c, height_m)) for c in (0, cols // 2, cols - 1)]
    n_dc = 3
    dc_times = np.linspace(t0, t1, n_dc)
    ds: dict[str, np.ndarray] = {
        "acquisition_end_utc": _s(s1_time(t1, epoch)),
        "acquisition_mode": _s("stripmap"),
        "acquisition_prf": np.float64(1.0 / model.line_interval),
        "acquisition_start_utc": _s(s1_time(t0, epoch)),
        "avg_scene_height": np.float32(height_m),
        "azimuth_looks": np.int64(1),
        "azimuth_time_interval": np.float64(model.line_interval),
        "calibration_factor": np.float64(1.0),
        "carrier_frequency": np.float64(SPEED_OF_LIGHT / model.wavelength_m),
        "chirp_bandwidth": np.int64(round(fs)),
        "chirp_duration": np.float64(cols / fs),
        "data_orientation": _s("native"),
        "dc_estimate_coeffs": np.zeros((n_dc, DOPPLER_RATE_ORDER + 1)),
        "dc_estimate_poly_order": np.int64(DOPPLER_RATE_ORDER),
        "dc_estimate_time_utc": np.array([[s1_time(t, epoch).encode()] for t in dc_times],
                                         dtype="S26"),
        "doppler_rate_coeffs": _doppler_rate(model, 0.5 * (t0 + t1), height_m, tau_ref),
        "doppler_rate_poly_order": np.int64(DOPPLER_RATE_ORDER),
        "first_pixel_time": np.float64(tau0),
        "geo_ref_system": _s("WGS84"),
        "incidence_center": np.float64(inc[1]),
        "incidence_far": np.float64(inc[2]),
        "incidence_near": np.float64(inc[0]),
        "look_side": _s(model.look_side),
        "number_of_azimuth_samples": np.int64(rows),
        "number_of_dc_estimations": np.int64(n_dc),
        "number_of_range_samples": np.int64(cols),
        "number_of_state_vectors": np.int64(tv.size),
        "orbit_direction": _s(orbit_direction.upper()),
        "orbit_processing_level": _s("precise"),
        "polarization": _s(polarisation.upper()),
        "posX": pos[:, 0], "posY": pos[:, 1], "posZ": pos[:, 2],
        "processing_time": _s(s1_time(t1, epoch)[:19]),
        "processor_version": np.float64(0.0),
        "product_level": _s("SLC"),
        "product_name": _s(name),
        "product_type": _s("StripmapHigh"),
        "range_looks": np.int64(1),
        "range_sampling_rate": np.float64(fs),
        "s_i": pixels.real.astype(np.float32),
        "s_q": pixels.imag.astype(np.float32),
        "sample_precision": _s("float32"),
        "satellite_name": _s("ICEYE-SAROPT"),
        "slant_range_spacing": np.float64(model.range_pixel_spacing_m),
        "slant_range_to_first_pixel": np.float64(model.near_range_m),
        "spec_version": np.float64(SPEC_VERSION),
        "state_vector_time_utc": np.array([[s1_time(t, epoch).encode()] for t in tv],
                                          dtype="S26"),
        "total_processed_bandwidth_azimuth": np.float64(1.0 / model.line_interval),
        "tropo_range_delay": np.float64(0.0),
        "velX": vel[:, 0], "velY": vel[:, 1], "velZ": vel[:, 2],
        "window_function_azimuth": _s("NONE"),
        "window_function_range": _s("NONE"),
        "zerodoppler_end_utc": _s(s1_time(t1, epoch)),
        "zerodoppler_start_utc": _s(s1_time(t0, epoch)),
    }
    for key, (r, c) in corners.items():
        lon, lat = model.localize(float(r), float(c), height_m)
        ds[key] = np.array([c + 1.0, r + 1.0, float(lat), float(lon)])
    return ds


def write_iceye_product(path, model: RangeDopplerModel, amplitude: np.ndarray, *,
                        height_m: float, seed: int = 0, polarisation: str = "VV",
                        orbit_direction: str = "DESCENDING") -> Path:
    """Write ``amplitude`` ((rows, cols): azimuth, range) with ``model`` as an ICEYE SLC-like
    HDF5 at ``path``, atomically."""
    import h5py

    datasets = iceye_datasets(model, amplitude, height_m=height_m, seed=seed,
                              polarisation=polarisation, orbit_direction=orbit_direction)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as h5:
            for key, value in datasets.items():
                h5.create_dataset(key, data=value)
            h5["product_file"] = _s(path.name)
    log.info("wrote ICEYE SLC-like %s (%d x %d px, %d state vectors)", path, *model.shape,
             datasets["posX"].size)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("annotation", help="TerraSAR-X annotation of the model (scene/sar.xml)")
    ap.add_argument("image", help="the SAR amplitude GeoTIFF (scene/sar.tif)")
    ap.add_argument("output", help="the HDF5 file to write")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random phase")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    model, meta = read_tsx_annotation(args.annotation)
    amplitude, _ = read_raster(args.image)
    write_iceye_product(args.output, model, amplitude,
                        height_m=float(meta["scene_average_height_m"]), seed=args.seed,
                        polarisation=str(meta["polarisation"] or "VV"),
                        orbit_direction=str(meta["orbit_direction"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
