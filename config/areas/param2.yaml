# Second parameter area (issue 26): with config/areas/param.yaml, the areas on which the
# matching parameters and the confidence threshold are chosen, so that no figure reported on
# Munich or Berlin was tuned on itself. Its own seed and a steeper geometry than param's (SAR
# 40 deg looking west, optical 20 deg looking south-west); a Stuttgart-like city. Not in the
# default run: snakemake --cores 2 --config 'areas=[param2]'.
kind: synthetic
description: second parameter area, Stuttgart-like city, spotlight SAR (40 deg) + optical (20 deg)
seed: 5521
centre: {lon: 9.1800, lat: 48.7800}
mean_height_m: 300.0          # ellipsoidal (Stuttgart-like basin)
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
  off_nadir_deg: 40.0
  pass: descending
  range_spacing_m: 0.45
  azimuth_spacing_m: 0.75
  acquisition: "2016-06-02T05:40:00Z"
optical:
  off_nadir_deg: 20.0
  look_azimuth_deg: 220.0
  pass: descending
  gsd_m: 0.5
  acquisition: "2015-09-14T10:30:00Z"
  rpc_bias_px: {row: -1.5, col: 1.0}
reference:
  lidar_density_per_m2: 6.25
  tie_points: 7
  check_points: 20
