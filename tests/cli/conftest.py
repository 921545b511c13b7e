"""Builders of the command-line tests: a small TerraSAR-X annotation to fit."""

from __future__ import annotations

from pathlib import Path

#: the fit's smallest VGCP cube the schema allows (grid_size >= 5, layers >= 4): seconds
SMALL_FIT = ["--set", "grid_size=5", "--set", "layers=4"]


def write_small_annotation(path: Path) -> Path:
    """A TerraSAR-X L1B annotation of a 120 x 90 px slant-range image over Munich (the
    paper's 22.99 deg off-nadir), scene average height 520 m."""
    from saropt.geodesy import SPEED_OF_LIGHT
    from saropt.io.terrasarx import write_tsx_annotation
    from saropt.sensors.sar_synthetic import synthetic_model

    model = synthetic_model(11.57, 48.14, 520.0, off_nadir_deg=22.99, rows=120, cols=90,
                            line_interval=1.2e-3, range_pixel_spacing_m=1.0,
                            wavelength_m=SPEED_OF_LIGHT / 9.65e9, height_range=(300., 1800.))
    write_tsx_annotation(path, model, {"mission": "TDX-1", "scene_average_height_m": 520.0})
    return path
