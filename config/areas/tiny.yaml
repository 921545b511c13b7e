# Tiny synthetic area for tests and CI: Munich geometry, a 200 x 300 px sub-scene at 1 m,
# generated in seconds.
kind: synthetic
description: small Munich-like tile for tests and CI
seed: 7
centre: {lon: 11.5600, lat: 48.1400}
mean_height_m: 570.0
utm_epsg: 32632              # WGS 84 / UTM zone 32N
study: {rows: 200, cols: 300, image_margin_m: 30.0}
city:
  posting_m: 0.5
  margin_m: 40.0
  terrain_std_m: 1.0
  block_size_m: [50.0, 90.0]
  building_height_m: [6.0, 30.0]
  tower_count: 1
sar:
  off_nadir_deg: 22.99
  pass: descending
  range_spacing_m: 0.45
  azimuth_spacing_m: 0.85
optical:
  off_nadir_deg: 5.2
  look_azimuth_deg: 100.0
  gsd_m: 0.5
  rpc_bias_px: {row: -0.5, col: -2.5}
reference:
  lidar_density_per_m2: 2.0
  tie_points: 6
  check_points: 5             # all the distinct visible corners this small tile has
