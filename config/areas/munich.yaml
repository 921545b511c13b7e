# Synthetic Munich study area (paper Table 1, Fig 7): TerraSAR-X high-resolution spotlight
# at 22.99 deg off-nadir and WorldView-2 at 5.2 deg over a procedural city around the main
# station. Keys and defaults: workflow/schemas/area.schema.yaml.
kind: synthetic
description: Munich-like city, TerraSAR-X spotlight (22.99 deg) + WorldView-2 (5.2 deg)
seed: 20150322
centre: {lon: 11.5600, lat: 48.1400}
mean_height_m: 570.0          # ellipsoidal (about 523 m above EGM96 + 47 m undulation)
utm_epsg: 32632              # WGS 84 / UTM zone 32N
study: {rows: 1000, cols: 1500, image_margin_m: 60.0}
city:
  posting_m: 0.5
  terrain_std_m: 1.5          # Munich gravel plain: nearly flat, tilted to the north
  terrain_tilt_m_per_km: 3.0
  building_height_m: [6.0, 60.0]
  gable_fraction: 0.6
  tower_count: 4
sar:
  mode: spotlight
  off_nadir_deg: 22.99
  pass: descending            # right-looking: looks west (same track direction as WorldView-2)
  range_spacing_m: 0.45
  azimuth_spacing_m: 0.85
  acquisition: "2015-03-22T05:25:00Z"
optical:
  off_nadir_deg: 5.2
  look_azimuth_deg: 100.0     # nearly nadir, across-track
  pass: descending
  gsd_m: 0.5
  acquisition: "2012-07-12T10:15:00Z"
  rpc_bias_px: {row: -0.5, col: -2.5}   # paper Table 3
reference:
  lidar_density_per_m2: 6.25
  tie_points: 7
  check_points: 30
