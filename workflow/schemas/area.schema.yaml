$schema: "http://json-schema.org/draft-07/schema#"
title: saropt study area
description: >-
  One study area (config/areas/{name}.yaml). kind synthetic: a recipe from which the
  workflow generates the city, both images and the reference data (Table 1 geometry);
  kind real: paths to the user's products. Unknown keys are errors.
type: object
additionalProperties: false
required: [kind, centre, mean_height_m]
properties:
  name:
    type: string
    description: area name (default the file stem)
  description:
    type: string
    description: free text
  kind:
    type: string
    enum: [synthetic, real]
    description: synthetic (generated from the recipe) or real (products given)
  centre:
    type: object
    additionalProperties: false
    required: [lon, lat]
    description: centre of the study sub-scene (WGS84)
    properties:
      lon: {type: number, minimum: -180, maximum: 180, description: "longitude [deg]"}
      lat: {type: number, minimum: -80, maximum: 84, description: "latitude [deg] (UTM range)"}
  mean_height_m:
    type: number
    minimum: -500
    maximum: 9000
    description: mean terrain height of the area [m above the WGS84 ellipsoid]
  utm_epsg:
    type: integer
    minimum: 32601
    maximum: 32760
    description: UTM EPSG code of outputs (default the zone of the centre)
  lidar_crs:
    type: [string, integer, "null"]
    default: null
    description: CRS of the LiDAR file when it declares none (real areas), else null
  study:
    type: object
    additionalProperties: false
    default: {}
    description: the preprocessed study sub-scene cropped from both images
    properties:
      rows: {type: integer, minimum: 16, maximum: 20000, default: 1000, description: "rows (azimuth / along-track) [px] (paper: 1000)"}
      cols: {type: integer, minimum: 16, maximum: 20000, default: 1500, description: "columns (range / across-track) [px] (paper: 1500)"}
      image_margin_m:
        type: number
        minimum: 0
        maximum: 1000
        default: 60.0
        description: synthetic areas - raw images extend this far beyond the sub-scene [m]
  products:
    type: object
    additionalProperties: false
    description: real areas - the user's product files (paths relative to the working directory)
    # SAR + optical + DEM (srtm, or its alias dem) is a complete area; lidar, tie_points and
    # check_points are optional, each with its fallback (saropt.area_products)
    required: [sar_annotation, optical]
    anyOf:
      - required: [srtm]
      - required: [dem]
    properties:
      sar:
        type: string
        description: >-
          SAR image in slant-range geometry: the amplitude or complex GeoTIFF of a TerraSAR-X
          annotation; the complex GeoTIFF beside a SICD XML (NumRows x NumCols, rows along
          range); for a SICD NITF or an ICEYE SLC HDF5 the product itself (may be omitted:
          it holds the pixels). Complex pixels become |s|.
      sar_annotation:
        type: string
        description: >-
          the SAR geometry, told apart by content: a TerraSAR-X / TanDEM-X / PAZ L1B main
          annotation XML (level1Product), or a SICD (Capella, Umbra, ...: NITF, or the SICD
          XML) formed by RMA on the INCA grid (ImageFormAlgo RMA, RMA.ImageType INCA,
          Grid.Type RGZERO): a zero-Doppler image; or a Sentinel-1 StripMap SLC annotation
          (annotation/s1?-s[1-6]-slc-*.xml, the measurement GeoTIFF in sar; IW / EW bursts and
          GRD are refused); or an ICEYE SLC HDF5 (s_i / s_q pixels inside; the ICEYE GRD
          GeoTIFF is refused: its ground-range columns cannot be carried by the preprocessing's
          slant-range model). Polar-format (PFA / RGAZIM) and other
          SICD grids are refused naming what was found; an extension that disagrees with the
          content (.xml holding a NITF, .ntf holding XML) is refused.
      sar_format:
        type: string
        enum: [terrasarx, sicd, sentinel1, iceye]
        description: >-
          optional - the format sar_annotation must be (terrasarx, sicd, sentinel1 or iceye); when given, a
          product whose detected format differs is refused naming the format detected
      optical: {type: string, description: "optical image with RPC metadata (GeoTIFF / NITF)"}
      lidar:
        type: string
        description: >-
          optional - LiDAR point cloud (LAS / LAZ) with its CRS (or lidar_crs). Without it the
          tie- and check-point heights come from the DEM (adjustment.height_source lidar
          falls back to srtm for this area) and there is no evaluation stage: Tables 5-6
          say "not measured (no LiDAR)"
      srtm:
        type: string
        description: >-
          the DEM (give this or dem): SRTM-like GeoTIFF / .hgt, or any GeoTIFF DEM
          (Copernicus GLO-30 ...); its vertical datum from dem_vertical_datum, else from the
          file (compound CRS, EPSG:4979, a VERTICAL_DATUM tag), else EGM96
      dem:
        type: string
        description: alias of srtm (give one of them)
      dem_vertical_datum:
        type: string
        enum: [egm96, egm2008, ellipsoid]
        description: >-
          optional - the vertical datum of the DEM's heights, overriding what the file says:
          egm96 (SRTM; the shipped grid), egm2008 (Copernicus DEM; needs PROJ's grid
          us_nga_egm08_25.tif installed offline, else refused at start-up) or ellipsoid
          (WGS84 ellipsoidal heights). Absent: the file's declaration, else egm96
      tie_points:
        type: string
        description: >-
          optional - tie point CSV (id,sar_row,sar_col,opt_row,opt_col). Without it the
          automatic tie points alone (adjustment.auto_tie_points must be true); too few
          reliable ones stop the adjustment naming the number found and needed
      check_points:
        type: string
        description: >-
          optional - check point CSV (same columns, height_m optional). Without it Table 4
          (check-point accuracy) is not measured for this area
  seed:
    type: integer
    minimum: 0
    description: synthetic areas - seed of the city, speckle, noise and point measurements
  city:
    type: object
    additionalProperties: false
    default: {}
    description: synthetic areas - the procedural city
    properties:
      posting_m: {type: number, minimum: 0.2, maximum: 2.0, default: 0.5, description: "DSM posting [m] (0.25-0.5 m realistic)"}
      margin_m: {type: number, minimum: 0, maximum: 500, default: 60.0, description: "DSM margin beyond both image footprints (sun shadows cast from outside) [m]"}
      terrain_std_m: {type: number, minimum: 0, maximum: 50, default: 2.0, description: "std of the terrain undulation [m]"}
      terrain_tilt_m_per_km: {type: number, minimum: 0, maximum: 100, default: 3.0, description: "regional terrain slope [m/km]"}
      grid_rotation_deg: {type: number, minimum: 0, maximum: 45, default: 20.0, description: "largest rotation of the street grid from north [deg]"}
      block_size_m:
        type: array
        items: {type: number, minimum: 20, maximum: 500}
        minItems: 2
        maxItems: 2
        default: [70.0, 140.0]
        description: block side length range [m]
      street_width_m:
        type: array
        items: {type: number, minimum: 5, maximum: 100}
        minItems: 2
        maxItems: 2
        default: [14.0, 26.0]
        description: street width range [m]
      building_height_m:
        type: array
        items: {type: number, minimum: 2, maximum: 300}
        minItems: 2
        maxItems: 2
        default: [6.0, 60.0]
        description: building height range above ground [m]
      perimeter_fraction: {type: number, minimum: 0, maximum: 1, default: 0.5, description: "share of perimeter blocks with courtyards"}
      detached_fraction: {type: number, minimum: 0, maximum: 1, default: 0.15, description: "share of blocks of detached houses"}
      commercial_fraction: {type: number, minimum: 0, maximum: 1, default: 0.2, description: "share of blocks of large flat-roofed buildings"}
      park_fraction: {type: number, minimum: 0, maximum: 1, default: 0.15, description: "share of parks"}
      gable_fraction: {type: number, minimum: 0, maximum: 1, default: 0.6, description: "share of gabled roofs in perimeter blocks"}
      tower_count: {type: integer, minimum: 0, maximum: 50, default: 4, description: "towers near the centre"}
      hall: {type: boolean, default: true, description: "one large station hall at the centre"}
      water: {type: boolean, default: true, description: "ponds in some parks"}
      street_tree_spacing_m: {type: number, minimum: 0, maximum: 100, default: 12.0, description: "spacing of street trees [m] (0 none)"}
  sar:
    type: object
    additionalProperties: false
    default: {}
    description: synthetic areas - the TerraSAR-X-like SAR (paper Table 1)
    properties:
      mode: {type: string, enum: [spotlight, staring_spotlight, stripmap], default: spotlight, description: "imaging mode (annotation only)"}
      off_nadir_deg: {type: number, minimum: 10, maximum: 60, default: 22.99, description: "off-nadir angle at the scene centre [deg]"}
      pass: {type: string, enum: [ascending, descending], default: descending, description: "orbit direction (right-looking - ascending looks east, descending west)"}
      altitude_m: {type: number, minimum: 300000, maximum: 1000000, default: 514000.0, description: "orbit altitude [m]"}
      frequency_hz: {type: number, minimum: 1.0e+9, maximum: 40.0e+9, default: 9.65e+9, description: "centre frequency [Hz] (X band)"}
      range_spacing_m: {type: number, minimum: 0.1, maximum: 5, default: 0.45, description: "slant-range pixel spacing [m]"}
      azimuth_spacing_m: {type: number, minimum: 0.1, maximum: 5, default: 0.85, description: "azimuth pixel spacing on the ground [m]"}
      acquisition: {type: string, default: "2015-03-22T05:25:00Z", description: "acquisition time (UTC ISO 8601)"}
      aim_offset_m:
        type: array
        items: {type: number}
        minItems: 2
        maxItems: 2
        default: [0.0, 0.0]
        description: image centre offset from the study centre (east, north) [m]
      calibration: {type: number, exclusiveMinimum: 0, default: 100.0, description: "amplitude of sigma0 = 1 over 1 m^2 [DN]"}
  optical:
    type: object
    additionalProperties: false
    default: {}
    description: synthetic areas - the WorldView-2-like pushbroom camera (paper Table 1)
    properties:
      off_nadir_deg: {type: number, minimum: 0, maximum: 60, default: 5.2, description: "off-nadir angle at the scene centre [deg]"}
      look_azimuth_deg: {type: number, minimum: 0, maximum: 360, default: 100.0, description: "horizontal look direction, satellite towards scene, clockwise from north [deg]"}
      pass: {type: string, enum: [ascending, descending], default: descending, description: "orbit direction"}
      altitude_m: {type: number, minimum: 300000, maximum: 1000000, default: 770000.0, description: "orbit altitude [m]"}
      gsd_m: {type: number, minimum: 0.2, maximum: 5, default: 0.5, description: "ground sample distance at the scene centre [m]"}
      acquisition: {type: string, default: "2012-07-12T09:45:00Z", description: "acquisition time (UTC), sets the sun"}
      attitude_drift_urad_s:
        type: array
        items: {type: number, minimum: -100, maximum: 100}
        minItems: 3
        maxItems: 3
        default: [3.0, -2.0, 1.0]
        description: attitude drift rates about the camera x, y, z axes [urad/s]
      blur_sigma_px: {type: number, minimum: 0, maximum: 5, default: 0.6, description: "Gaussian MTF blur [px]"}
      gain_dn: {type: number, exclusiveMinimum: 0, default: 2500.0, description: "DN of unit radiance (full sun on albedo 1)"}
      read_noise_dn: {type: number, minimum: 0, default: 3.0, description: "read noise [DN]"}
      rpc_height_min_m: {type: number, default: -200.0, description: "vendor RPC height range, relative to mean_height_m [m]"}
      rpc_height_max_m: {type: number, default: 1300.0, description: "vendor RPC height range, relative to mean_height_m [m]"}
      rpc_bias_px:
        type: object
        additionalProperties: false
        default: {row: -0.5, col: -2.5}
        description: known RPC bias in preprocessed pixels, row_true = row_rpc + bias (paper Table 3)
        properties:
          row: {type: number, minimum: -100, maximum: 100}
          col: {type: number, minimum: -100, maximum: 100}
      aim_offset_m:
        type: array
        items: {type: number}
        minItems: 2
        maxItems: 2
        default: [0.0, 0.0]
        description: image centre offset from the study centre (east, north) [m]
  reference:
    type: object
    additionalProperties: false
    default: {}
    description: synthetic areas - LiDAR, SRTM, tie and check points
    properties:
      lidar_density_per_m2: {type: number, exclusiveMinimum: 0, maximum: 50, default: 6.25, description: "LiDAR point density [1/m^2] (paper: 6-6.5)"}
      lidar_noise_m: {type: number, minimum: 0, maximum: 1, default: 0.03, description: "LiDAR height noise std [m]"}
      lidar_margin_m: {type: number, minimum: 0, maximum: 500, default: 20.0, description: "LiDAR extent beyond the study box [m]"}
      srtm_bias_m: {type: number, minimum: -50, maximum: 50, default: 1.5, description: "SRTM height bias [m]"}
      srtm_noise_m: {type: number, minimum: 0, maximum: 50, default: 2.5, description: "SRTM noise std [m]"}
      tie_points: {type: integer, minimum: 3, maximum: 200, default: 7, description: "tie points (paper: 6-8)"}
      check_points: {type: integer, minimum: 1, maximum: 500, default: 30, description: "independent check points (paper: about 30; Table 4 needs at least one)"}
      point_noise_px: {type: number, minimum: 0, maximum: 5, default: 0.3, description: "measurement noise of the points [px]"}
allOf:
  - if:
      properties: {kind: {const: synthetic}}
    then:
      required: [seed]
      not: {required: [products]}
    else:
      required: [products]
