$schema: "http://json-schema.org/draft-07/schema#"
description: saropt workflow configuration (config/config.yaml)
type: object
additionalProperties: false
required: [areas]
properties:
  areas:
    type: array
    description: "study areas to run (names of config/areas/NAME.yaml)"
    items: {type: string, pattern: "^[A-Za-z0-9_]+$"}
    minItems: 1
    uniqueItems: true
  area_dir:
    type: string
    default: config/areas
    description: folder of the study-area files

  scene:
    type: object
    default: {}
    additionalProperties: false
    description: synthetic study-area generation
    properties:
      render_threads: {type: integer, minimum: 0, default: 0, description: "rendering threads, 0 = the rule's threads"}

  preprocess:
    type: object
    default: {}
    additionalProperties: false
    description: paper 3.1 preprocessing (resampling, speckle filter, crop)
    properties:
      pixel_spacing_m: {type: number, exclusiveMinimum: 0, maximum: 10, default: 1.0, description: "output pixel spacing of both images [m]"}
      speckle_filter: {type: string, enum: [nlmeans, none], default: nlmeans, description: "SAR speckle filter"}
      nlmeans_h: {type: number, exclusiveMinimum: 0, maximum: 10, default: 0.3, description: "non-local means strength on log amplitude"}
      nlmeans_patch_px: {type: integer, minimum: 3, maximum: 15, default: 5, description: "non-local means patch size [px]"}
      nlmeans_search_px: {type: integer, minimum: 5, maximum: 41, default: 15, description: "non-local means search window [px]"}

  sar_rpc:
    type: object
    default: {}
    additionalProperties: false
    description: paper 2.1, 3.2 (Table 2) terrain-independent SAR RPC fit
    properties:
      grid_size: {type: integer, minimum: 5, maximum: 200, default: 20, description: "virtual GCPs per image side"}
      layers: {type: integer, minimum: 4, maximum: 100, default: 10, description: "height layers of the VGCP cube (>= 4 for a cubic fit)"}
      height_min_m: {type: number, minimum: -5000, maximum: 5000, default: -200.0, description: "lowest fitted height relative to the area mean [m]"}
      height_max_m: {type: number, minimum: -5000, maximum: 10000, default: 1300.0, description: "highest fitted height relative to the area mean [m]"}
      regularization:
        description: Tikhonov weight, gcv, lcurve or a fixed non-negative number
        default: gcv
        oneOf:
          - {type: string, enum: [gcv, lcurve]}
          - {type: number, minimum: 0}

  adjustment:
    type: object
    default: {}
    additionalProperties: false
    description: paper 2.3, 3.4 (Tables 3-4) optical RPC block adjustment
    properties:
      model: {type: string, enum: [shift, affine], default: shift, description: "image-space bias model"}
      height_source: {type: string, enum: [mean, srtm, lidar, column], default: lidar, description: "height of the SAR tie points (column: the CSV's height_m; lidar in an area without a LiDAR: srtm)"}
      outlier_threshold_px: {type: number, exclusiveMinimum: 0, maximum: 100, default: 3.0, description: "tie-point rejection threshold [px]"}
      max_iterations: {type: integer, minimum: 1, maximum: 1000, default: 20, description: "least-squares iterations"}
      tolerance_px: {type: number, exclusiveMinimum: 0, maximum: 1, default: 1.0e-6, description: "convergence threshold on the update [px]"}
      auto_tie_points: {type: boolean, default: true, description: "also find tie points automatically"}
      auto_method: {type: string, enum: [registration, corners], default: registration, description: "automatic tie points: registration (the optical image resampled into the SAR geometry through the LiDAR or the DEM, CFOG templates; saropt.adjustment.registration_pair) or corners (templates at SAR corners, auto_similarity)"}
      registration_template_px: {type: integer, minimum: 8, maximum: 1000, default: 64, description: "registration: half size of a template [px]"}
      registration_spacing_px: {type: integer, minimum: 4, maximum: 2000, default: 64, description: "registration: distance of template centres [px]"}
      registration_search_px: {type: integer, minimum: 2, maximum: 500, default: 24, description: "registration: half size of the whole-image search [SAR px] (it must cover the optical RPC's bias)"}
      registration_sigma_px: {type: number, exclusiveMinimum: 0, maximum: 20, default: 2.0, description: "registration: spatial smoothing of the CFOG channels [px]"}
      registration_min_valid: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.2, description: "registration: a template needs this share of usable pixels [-]"}
      registration_max_ambiguity: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.9, description: "registration: a correlation whose second peak reaches this share of its first is ambiguous [-]"}
      auto_candidates: {type: integer, minimum: 1, maximum: 100000, default: 200, description: "corners: SAR corner candidates for automatic tie points"}
      auto_similarity: {type: string, enum: [census, mi, orientation, structural], default: census, description: "similarity of automatic tie points (structural: the CFOG descriptor of saropt.matching.structural)"}
      auto_template_px: {type: integer, minimum: 3, maximum: 200, default: 20, description: "half size of the SAR template [px]"}
      auto_search_px: {type: integer, minimum: 1, maximum: 500, default: 12, description: "half size of the search around the RPC prediction [px]"}
      auto_threshold_px: {type: number, exclusiveMinimum: 0, maximum: 100, default: 1.0, description: "rejection threshold of automatic tie points [px]"}
      auto_sar_smoothing_px: {type: number, minimum: 0, maximum: 20, default: 0.0, description: "Gaussian sigma on the SAR log amplitude before the tie-point similarity [px]"}
      auto_plane_tol_m: {type: number, minimum: 0, maximum: 100, default: 2.0, description: "census: template pixels within this of the hypothesis plane are compared [m] (0 off)"}
      auto_min_score: {type: number, minimum: -1, maximum: 100, default: 0.2, description: "lowest similarity score of an automatic tie point's peak"}
      auto_combine: {type: boolean, default: true, description: "estimate from manual and reliable automatic tie points together"}
      vendor_rpc_fallback: {type: boolean, default: false, description: "an area with no manual tie points and too few reliable automatic ones keeps the vendor RPC unadjusted (Table 3 'not adjusted'), with a warning; false stops with an error naming the numbers"}

  epipolar:
    type: object
    default: {}
    additionalProperties: false
    description: paper 2.2, 3.3 epipolar-curve analyses
    properties:
      height_min_m: {type: number, minimum: -2000, maximum: 9000, default: 0.0, description: "lowest traced height relative to the area mean [m]"}
      height_max_m: {type: number, minimum: -2000, maximum: 9000, default: 1200.0, description: "highest traced height relative to the area mean [m]"}
      height_step_m: {type: number, exclusiveMinimum: 0, maximum: 1000, default: 10.0, description: "height step [m]"}

  matching:
    type: object
    default: {}
    additionalProperties: false
    description: paper 2.4 semi-global matching along epipolar curves
    properties:
      costs:
        type: array
        default: [census, mi, mi_census]
        minItems: 1
        uniqueItems: true
        items: {type: string, enum: [mi, census, mi_census, structural, structural_census]}
        description: cost functions, one match job each
      alpha: {type: number, minimum: 0, maximum: 1, default: 0.5, description: "weight of MI in mi_census (Eq. 43)"}
      structural_weight: {type: number, minimum: 0, maximum: 1, default: 0.5, description: "weight of the structural (CFOG) cost in structural_census (Eq. 43 extended)"}
      structural_sigma_px: {type: number, exclusiveMinimum: 0, maximum: 16, default: 1.0, description: "sigma of the structural descriptor's spatial Gaussian [px]"}
      structural_roewa_alpha_px: {type: number, exclusiveMinimum: 0, maximum: 16, default: 2.0, description: "ROEWA scale alpha of the structural descriptor's SAR gradient [px]"}
      structural_dog_sigma_px: {type: number, exclusiveMinimum: 0, maximum: 16, default: 1.0, description: "sigma of the structural descriptor's optical derivative of Gaussian [px]"}
      height_source: {type: string, enum: [mean, srtm], default: srtm, description: "centre of the height search range"}
      height_halfrange_m: {type: number, exclusiveMinimum: 0, maximum: 2000, default: 20.0, description: "half-width of the height search range [m]"}
      census_window:
        type: array
        default: [7, 9]
        items: [{type: integer, minimum: 1, maximum: 7}, {type: integer, minimum: 1, maximum: 9}]
        minItems: 2
        maxItems: 2
        description: census window (rows, cols) [px], odd, up to 7 rows x 9 cols
      paths: {type: integer, enum: [8, 16], default: 16, description: "SGM aggregation paths"}
      levels: {type: integer, minimum: 1, maximum: 4, default: 4, description: "hierarchy levels"}
      p1: {type: number, minimum: 0, default: 0.6, description: "SGM small-jump penalty (normalised cost)"}
      p2: {type: number, minimum: 0, default: 2.8, description: "SGM large-jump penalty (normalised cost)"}
      p2_adaptive: {type: boolean, default: false, description: "adapt P2 to the intensity gradient"}
      lr_check: {type: boolean, default: true, description: "left-right consistency check"}
      lr_threshold: {type: number, minimum: 0, maximum: 10, default: 1.0, description: "left-right threshold [steps]"}
      subpixel: {type: boolean, default: true, description: "quadratic subpixel refinement"}
      min_region_px: {type: integer, minimum: 0, default: 0, description: "minimum region size filter, 0 = off"}
      cost_filter_px: {type: integer, minimum: 0, maximum: 63, default: 21, description: "box mean of every cost slice before SGM [px], odd, 0 = off"}
      confidence_min: {type: number, minimum: 0, maximum: 1, default: 0.75, description: "lowest combined confidence of a kept match [-], 0 = keep every consistent match"}
      seed: {type: integer, minimum: 0, default: 2018, description: "seed of the coarsest-level MI initialisation"}

  tiling:
    type: object
    default: {}
    additionalProperties: false
    description: per-tile matching and reconstruction (saropt.tiling.layout)
    properties:
      enabled: {type: boolean, default: true, description: "one match / reconstruct job per tile"}
      tile_size_px: {type: integer, minimum: 64, maximum: 16384, default: 1024, description: "largest tile core in SAR geometry [px]"}
      overlap_px: {type: integer, minimum: 0, maximum: 4096, default: 0, description: "overlap on every side [px], 0 = from search range + SGM context"}
      sgm_context_px: {type: integer, minimum: 0, maximum: 4096, default: 48, description: "SGM path context in the automatic overlap [px]"}
      crop_optical: {type: boolean, default: true, description: "give each tile only the optical window it can see"}

  reconstruction:
    type: object
    default: {}
    additionalProperties: false
    description: paper 3.5 point cloud and DSM
    properties:
      dsm_resolution_m: {type: number, exclusiveMinimum: 0, maximum: 100, default: 1.0, description: "DSM grid spacing [m]"}
      intersection_tolerance_m: {type: number, exclusiveMinimum: 0, default: 1.0, description: "two-ray check tolerance [m]"}
      fill_max_distance_m: {type: number, minimum: 0, maximum: 1000, default: 10.0, description: "filled DSM: inverse-distance fill from measured cells within this distance, SRTM beyond [m]"}
      ply: {type: boolean, default: false, description: "also write each point cloud as binary PLY (points.ply) for CloudCompare"}

  evaluation:
    type: object
    default: {}
    additionalProperties: false
    description: paper 3.5 accuracy against LiDAR (Tables 5-6)
    properties:
      knn: {type: integer, minimum: 3, maximum: 100, default: 6, description: "LiDAR neighbours of the local plane"}
      srtm_threshold_m: {type: number, exclusiveMinimum: 0, maximum: 1000, default: 5.0, description: "SRTM filter threshold [m]"}
      near_threshold_m: {type: number, exclusiveMinimum: 0, maximum: 100, default: 1.0, description: "distance counted as good in Figs 20-21 [m]"}
      block_size_m: {type: number, minimum: 10, maximum: 100000, default: 250.0, description: "side of the square ground blocks the evaluation runs through, one at a time; memory per block, results independent of it [m]"}

  validation:
    type: object
    default: {}
    additionalProperties: false
    description: real-data validation target
    properties:
      s2p_pair_dir: {type: string, default: ../shared/data/stereo/s2p, description: "folder of the s2p Pleiades test data"}
      s2p_cases:
        type: array
        items: {type: string, pattern: "^[A-Za-z0-9_]+$"}
        default: [pair, triplet]
        description: "s2p cases expected in s2p_pair_dir (input_<case>/, expected_output/<case>/dsm.tif); absent ones are reported as data_absent, other cases found there run too"
      s2p_pair_matching:
        type: object
        additionalProperties: false
        default: {method: epipolar, correct_pointing: true, cost: census, paths: 8, levels: 1, p1: 0.5, p2: 3.0, lr_threshold: 1.5, cost_filter_px: 0}
        description: "dense matching of every pair of the s2p cases: keys of `matching` that differ for this optical pair, plus the method; a key left out takes its default here, census_window and alpha (no default) the matching section's"
        properties:
          method: {type: string, enum: [epipolar, rectified], default: epipolar, description: "epipolar curves in the reference geometry (the paper) or a local rectification (cross-check)"}
          correct_pointing: {type: boolean, default: true, description: "remove the relative pointing error across the epipolar curves (median of SIFT matches) before matching"}
          cost: {type: string, enum: [mi, census, mi_census], default: census, description: "cost function"}
          census_window:
            type: array
            items: [{type: integer, minimum: 1, maximum: 7}, {type: integer, minimum: 1, maximum: 9}]
            minItems: 2
            maxItems: 2
            description: "census window (rows, cols) [px]; absent: matching.census_window"
          paths: {type: integer, enum: [8, 16], default: 8, description: "SGM aggregation paths"}
          levels: {type: integer, minimum: 1, maximum: 4, default: 1, description: "hierarchy levels"}
          p1: {type: number, minimum: 0, default: 0.5, description: "SGM small-jump penalty (normalised cost)"}
          p2: {type: number, minimum: 0, default: 3.0, description: "SGM large-jump penalty (normalised cost)"}
          lr_threshold: {type: number, minimum: 0, maximum: 10, default: 1.5, description: "left-right threshold [steps]"}
          cost_filter_px: {type: integer, minimum: 0, maximum: 63, default: 0, description: "box mean of the cost slices [px], 0 = off (an optical pair's per-pixel cost needs none)"}
          alpha: {type: number, minimum: 0, maximum: 1, description: "weight of MI in mi_census; absent: matching.alpha"}
