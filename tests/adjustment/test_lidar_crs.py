"""The area's lidar_crs reaches the adjustment (issue 16 item 10): a LiDAR file without a
CRS is read in the CRS the area names, whole or near the SAR rays."""

import numpy as np

from tests.reliability.catalogue import _crs_less_laz


def test_lidar_without_crs_takes_the_area_lidar_crs(tmp_path):
    from saropt.adjustment.surfaces import load_surfaces

    surfaces = load_surfaces(_crs_less_laz(tmp_path), None, lidar_crs=32632)
    surface, (lo, hi) = surfaces["lidar"]
    assert surface._to.target_crs.to_epsg() == 32632
    assert 500.0 - 5.0 < lo < hi < 600.0 + 5.0 and np.isfinite([lo, hi]).all()
