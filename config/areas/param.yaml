# Parameter area (issue 26): the area on which matching parameters and confidence thresholds
# are chosen, so that no figure reported on Munich or Berlin was tuned on itself. Its own seed
# and a geometry between the two study areas' (SAR 30 deg looking west, optical 15 deg looking
# south-east); a Hamburg-like city. Not in the default run: snakemake --cores 2 --config
# 'areas=[param]'.
kind: synthetic
description: parameter area, Hamburg-like city, spotlight SAR (30 deg) + optical (15 deg)
seed: 1189
centre: {lon: 10.0000, lat: 53.5500}
mean_height_m: 45.0           # ellipsoidal (about 6 m above EGM96 + 39 m undulation)
utm_epsg: 32632              # WGS 84 / UTM zone 32N
study: {rows: 600, cols: 800, image_margin_m: 60.0}
city:
  posting_m: 0.5
  terrain_std_m: 1.5
  terrain_tilt_m_per_km: 2.0
  building_height_m: [7.0, 45.0]
  perimeter_fraction: 0.45
  gable_fraction: 0.5
  tower_count: 2
sar:
  mode: spotlight
  off_nadir_deg: 30.0
  pass: descending
  range_spacing_m: 0.45
  azimuth_spacing_m: 0.75
  acquisition: "2016-06-02T05:40:00Z"
optical:
  off_nadir_deg: 15.0
  look_azimuth_deg: 140.0
  pass: descending
  gsd_m: 0.5
  acquisition: "2015-09-14T10:30:00Z"
  rpc_bias_px: {row: 1.0, col: -2.0}
reference:
  lidar_density_per_m2: 6.25
  tie_points: 7
  check_points: 20
