"""Reconstruction (paper 3.5, Fig 17): ground points from the matched SAR pixels and their
heights, checked by intersecting the two rays (:mod:`.points`), and the DSM by ground blocks
(:mod:`.dsm`)."""

from saropt.reconstruction.points import (
    PointCloud,
    compare_dsms,
    grid_dsm,
    points_from_height_map,
    two_ray_check,
)

__all__ = ["PointCloud", "compare_dsms", "grid_dsm", "points_from_height_map", "two_ray_check"]
