"""Synthetic study areas: a procedural city seen through rigorous sensor models.

Modules: :mod:`~saropt.scene.city` and :mod:`~saropt.scene.terrain` (the seeded DSM and its
material map), :mod:`~saropt.scene.geometry` (grids, local polynomial mappings, sun),
:mod:`~saropt.scene.acquisition` (paper Table 1 orbits and attitudes),
:mod:`~saropt.scene.sar_render` and :mod:`~saropt.scene.optical_render` (the renderers, with
the shared numba kernels of :mod:`~saropt.scene.raycast`), :mod:`~saropt.scene.reference`
(LiDAR, SRTM-like DEM, tie / check points), :mod:`~saropt.scene.generate` (one area in
memory), :mod:`~saropt.scene.epochs` (the city at each acquisition date),
:mod:`~saropt.scene.truth` (the pair co-registered through the truth DSM; correlation, MI),
:mod:`~saropt.scene.realism` (the targets of a pair as hard as real ones)
and :mod:`~saropt.scene.recipe` (area-file consistency checks).
"""
