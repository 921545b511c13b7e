# Synthetic Berlin study area (paper Table 1, Fig 8): TerraSAR-X staring spotlight at
# 36.11 deg off-nadir looking east-west, WorldView-2 at 29.1 deg looking about north-south.
kind: synthetic
description: Berlin-like city, TerraSAR-X staring spotlight (36.11 deg) + WorldView-2 (29.1 deg)
seed: 20131019
centre: {lon: 13.4000, lat: 52.5200}
mean_height_m: 75.0           # ellipsoidal (about 35 m above EGM96 + 40 m undulation)
utm_epsg: 32633              # WGS 84 / UTM zone 33N
study: {rows: 1000, cols: 1500, image_margin_m: 60.0}
city:
  posting_m: 0.5
  terrain_std_m: 2.0
  terrain_tilt_m_per_km: 1.0
  building_height_m: [8.0, 50.0]
  perimeter_fraction: 0.6     # Berlin: "Mietskasernen" perimeter blocks with courtyards
  detached_fraction: 0.05
  gable_fraction: 0.35
  tower_count: 3
sar:
  mode: staring_spotlight
  off_nadir_deg: 36.11
  pass: descending            # right-looking: looks west
  range_spacing_m: 0.45
  azimuth_spacing_m: 0.6
  acquisition: "2013-10-19T05:17:00Z"
optical:
  off_nadir_deg: 29.1
  look_azimuth_deg: 180.0     # looking south along the track: north-south view
  pass: descending
  gsd_m: 0.6
  acquisition: "2013-04-20T10:05:00Z"
  rpc_bias_px: {row: 1.5, col: -3.0}
reference:
  lidar_density_per_m2: 6.25
  tie_points: 8
  check_points: 30
