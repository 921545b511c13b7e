"""The one sensor interface every stage projects through.

Conventions (stated once, tested once):

- Ground: longitude, latitude in degrees (WGS84), height in metres above the WGS84
  ellipsoid, in that order.
- Image: (row, col), zero-based, integer values at pixel centres, as RPC LINE/SAMP count
  them. Row 0, col 0 is the centre of the top-left pixel; its top-left corner is (-0.5, -0.5).
- Both methods are vectorised over numpy arrays with broadcasting and return float64
  arrays of the broadcast shape (0-d arrays for scalar input).

RPC, range-Doppler and pushbroom models implement this, so adjustment, epipolar curves,
matching and triangulation need no special case for SAR-optical, optical-optical or
SAR-SAR pairs.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class SensorModel(ABC):
    """Image <-> ground mapping of one image.

    Attributes
    ----------
    shape : (rows, cols) of the image, or None where unknown.
    height_range : (h_min, h_max) in metres where the model is valid, or None.
    """

    shape: tuple[int, int] | None = None
    height_range: tuple[float, float] | None = None

    @abstractmethod
    def project(self, lon, lat, h) -> tuple[np.ndarray, np.ndarray]:
        """Ground (lon [deg], lat [deg], h [m]) to image (row, col) [px]."""

    @abstractmethod
    def localize(self, row, col, h) -> tuple[np.ndarray, np.ndarray]:
        """Image (row, col) [px] at height h [m] to ground (lon [deg], lat [deg])."""

    def localize_ecef(self, row, col, h):
        """Image point at height h to ECEF (x, y, z) [m]; a convenience for triangulation."""
        from saropt.geodesy import geodetic_to_ecef

        lon, lat = self.localize(row, col, h)
        return geodetic_to_ecef(lon, lat, np.broadcast_to(h, np.shape(lon)))
