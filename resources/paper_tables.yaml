# Layout of results/tables.md and the paper's own numbers to show beside ours.
# Paper: Bagheri, Schmitt, d'Angelo, Zhu (2018), ISPRS J. Photogramm. Remote Sens. 146.
# Only numbers quoted in the project's issues are filled in; the rest stay empty rather
# than guessed. "munich"/"berlin" are the paper's study areas.
paper:
  table2_check_max_px: {munich: 1.2e-3, berlin: 1.2e-3}
  table2_check_std_min_px: {munich: 2.4e-4, berlin: 2.4e-4}
  table3_bias_col_px: {munich: -2.5}
  table3_bias_row_px: {munich: -0.5}
  table4_rmse_before_m: {munich: 1.36, berlin: 0.87}
  table4_rmse_after_m: {munich: 0.92, berlin: 0.75}
  epipolar_linear_max_abs_px: {munich: 0.25, berlin: 0.25}
  table6_q50_original_m: {munich: 1.89, berlin: 2.01}
  table6_q25_original_m: {munich: 0.77, berlin: 0.89}

# The project's figures before issue 26 (no cost filter, p1 0.3 / p2 2.0, every consistent
# match kept): the default run at commit f7f5492, reproduced in a fresh checkout
# (issue 26's table; docs/results.md keeps the earlier history, before issue 13 included).
previous:
  label: "before #26"
  values:
    matching.census.valid_fraction: {munich: 0.380, berlin: 0.425}
    matching.mi.valid_fraction: {munich: 0.259, berlin: 0.320}
    matching.mi_census.valid_fraction: {munich: 0.356, berlin: 0.416}
    matching.census.median_abs_height_error_m: {munich: 8.7, berlin: 8.6}
    matching.mi.median_abs_height_error_m: {munich: 9.6, berlin: 9.3}
    matching.mi_census.median_abs_height_error_m: {munich: 7.7, berlin: 8.0}
    matching.census.within_1m: {munich: 0.13, berlin: 0.13}
    matching.mi.within_1m: {munich: 0.14, berlin: 0.08}
    matching.mi_census.within_1m: {munich: 0.15, berlin: 0.12}
    accuracy.census.points: {munich: 546180, berlin: 608640}
    accuracy.mi.points: {munich: 372654, berlin: 458224}
    accuracy.mi_census.points: {munich: 511107, berlin: 595343}
    accuracy.census.original.q25: {munich: 1.400, berlin: 1.345}
    accuracy.mi.original.q25: {munich: 1.385, berlin: 1.774}
    accuracy.mi_census.original.q25: {munich: 1.202, berlin: 1.359}
    accuracy.census.original.q50: {munich: 4.517, berlin: 3.431}
    accuracy.mi.original.q50: {munich: 4.873, berlin: 4.261}
    accuracy.mi_census.original.q50: {munich: 3.821, berlin: 3.292}
    accuracy.census.filtered.q50: {munich: 2.03, berlin: 2.21}
    accuracy.mi.filtered.q50: {munich: 1.67, berlin: 2.62}
    accuracy.mi_census.filtered.q50: {munich: 1.72, berlin: 2.29}

notes:
  - >-
    Since issue 13 the synthetic study areas are as hard to match as real SAR-optical pairs:
    the two renderers share the scene (geometry, materials, objects) but no texture, each
    image shows the city at its own date (cars, roof objects, trees in or out of leaf, some
    buildings built, demolished or re-roofed), and one set of renderer laws serves every area.
    Before, a random texture that both images multiplied in let census find the true offset
    in 98 % of 48 px windows on Munich (real pairs: 0-29 %); the accuracy figures measured on
    those scenes said more about the scene than about the method. The figures below are
    measured on the new scenes, whatever they give. Where our median distance (Table 6) is
    above the paper's, the method falls behind the paper on pairs this hard: that is the state
    of the method and the starting point of a SAR-optical similarity (docs/realism.md).

# Each table: its title, an id (the report's results/report/{id}.html, captioned by
# workflow/report/table_{id}.rst) and its rows; "{cost}" in a row expands over the costs run.
tables:
  - title: "Scene realism (Table 1 geometry; synthetic areas only)"
    id: realism
    rows:
      - {label: "SAR-optical intensity correlation (real: 0.09-0.25)", key: scene.correlation}
      - {label: "SAR-optical mutual information [bits] (real: 0.05-0.16)", key: scene.mutual_information_bits}
      - {label: "census window matchability (real: 0.00-0.29; target <= 0.35)", key: scene.census_matchability}
      - {label: "MI window matchability (real: 0.11-0.71; target <= 0.60)", key: scene.mi_matchability}
      - {label: "share of SAR pixels seen by both", key: scene.both_visible_fraction}
      - {label: "all four in the band of real pairs", key: scene.realism.all_in_band}
      - {label: "DSM cells changed between the dates (> 0.5 m)", key: scene.change.dsm_changed_fraction}
  - title: "Table 2: SAR RPC fit residuals [px]"
    id: table2
    rows:
      - {label: "VGCP row STD", key: sar_rpc.vgcp_row_std_px}
      - {label: "VGCP col STD", key: sar_rpc.vgcp_col_std_px}
      - {label: "check row STD", key: sar_rpc.check_row_std_px, paper: table2_check_std_min_px}
      - {label: "check col STD", key: sar_rpc.check_col_std_px, paper: table2_check_std_min_px}
      - {label: "check max", key: sar_rpc.check_max_px, paper: table2_check_max_px}
  - title: "Table 3: block adjustment of the optical RPC"
    id: table3
    rows:
      - {label: "bias row [px]", key: adjustment.bias_row_px, paper: table3_bias_row_px}
      - {label: "bias col [px]", key: adjustment.bias_col_px, paper: table3_bias_col_px}
      - {label: "STD bias row [px]", key: adjustment.bias_row_std_px}
      - {label: "STD bias col [px]", key: adjustment.bias_col_std_px}
      - {label: "tie points used", key: adjustment.tie_points_used}
  - title: "Table 4: check points (Eq. 44) [m]"
    id: table4
    rows:
      - {label: "RMSE before", key: adjustment.check_rmse_before_m, paper: table4_rmse_before_m}
      - {label: "RMSE after", key: adjustment.check_rmse_after_m, paper: table4_rmse_after_m}
  - title: "Epipolar curves (Figs 11-14) [px]"
    id: epipolar
    rows:
      - {label: "linear fit max |residual|", key: epipolar.linear_max_abs_px, paper: epipolar_linear_max_abs_px}
      - {label: "quadratic fit max |residual|", key: epipolar.quadratic_max_abs_px}
      - {label: "conjugacy max", key: epipolar.conjugacy_max_px}
      - {label: "slope difference max", key: epipolar.slope_diff_max}
  - title: "Matching (against the truth DSM; synthetic areas)"
    id: matching
    rows:
      - {label: "{cost}: consistent fraction (left-right check)", key: "matching.{cost}.consistent_fraction"}
      - {label: "{cost}: kept fraction (confidence >= confidence_min)", key: "matching.{cost}.valid_fraction"}
      - {label: "{cost}: median |height error| of the kept [m]", key: "matching.{cost}.median_abs_height_error_m"}
      - {label: "{cost}: kept within 1 m of the truth", key: "matching.{cost}.within_1m"}
      - {label: "{cost}: oracle, raw cost (true height's hypothesis lowest, +-1)", key: "matching.{cost}.oracle.raw_cost"}
      - {label: "{cost}: oracle, filtered cost", key: "matching.{cost}.oracle.filtered_cost"}
      - {label: "{cost}: oracle, aggregated cost", key: "matching.{cost}.oracle.aggregated_cost"}
      - {label: "{cost}: oracle chance level", key: "matching.{cost}.oracle.chance"}
  - title: "Error budget of the kept points against the truth (issue 26; synthetic areas) [m]"
    id: error_budget
    rows:
      - {label: "{cost}: seen by both, median |error|", key: "error_budget.{cost}.kept.visibility.seen_by_both.median_abs_height_error_m"}
      - {label: "{cost}: seen by both, share of kept", key: "error_budget.{cost}.kept.visibility.seen_by_both.share_of_points"}
      - {label: "{cost}: layover, median |error|", key: "error_budget.{cost}.kept.visibility.layover.median_abs_height_error_m"}
      - {label: "{cost}: layover, share of kept", key: "error_budget.{cost}.kept.visibility.layover.share_of_points"}
      - {label: "{cost}: layover, share on any truth surface (1 m)", key: "error_budget.{cost}.kept.visibility.layover.on_surface_1m"}
      - {label: "{cost}: all kept, share on any truth surface (1 m)", key: "error_budget.{cost}.kept.on_surface_1m"}
      - {label: "{cost}: hidden from the optical, median |error|", key: "error_budget.{cost}.kept.visibility.hidden_from_optical.median_abs_height_error_m"}
      - {label: "{cost}: ground, median |error|", key: "error_budget.{cost}.kept.surface.ground.median_abs_height_error_m"}
      - {label: "{cost}: elevated (roofs, trees), median |error|", key: "error_budget.{cost}.kept.surface.elevated.median_abs_height_error_m"}
      - {label: "{cost}: elevated, share of kept", key: "error_budget.{cost}.kept.surface.elevated.share_of_points"}
      - {label: "{cost}: edges, median |error|", key: "error_budget.{cost}.kept.surface.edge.median_abs_height_error_m"}
      - {label: "{cost}: accuracy-completeness AUC (optimal / random beside)", key: "error_budget.{cost}.curve.auc"}
      - {label: "{cost}: optimal AUC", key: "error_budget.{cost}.curve.optimal_auc"}
      - {label: "{cost}: random AUC", key: "error_budget.{cost}.curve.random_auc"}
  - title: "Table 5: accuracy per axis, original cloud [m]"
    id: table5
    rows:
      - {label: "{cost}: RMSE X", key: "accuracy.{cost}.rmse_xyz_m.0"}
      - {label: "{cost}: RMSE Y", key: "accuracy.{cost}.rmse_xyz_m.1"}
      - {label: "{cost}: RMSE Z", key: "accuracy.{cost}.rmse_xyz_m.2"}
  - title: "Table 6: distance to the LiDAR planes [m]"
    id: table6
    rows:
      - {label: "{cost}: points", key: "accuracy.{cost}.points"}
      - {label: "{cost}: original q25", key: "accuracy.{cost}.original.q25", paper: table6_q25_original_m}
      - {label: "{cost}: original q50", key: "accuracy.{cost}.original.q50", paper: table6_q50_original_m}
      - {label: "{cost}: original q75", key: "accuracy.{cost}.original.q75"}
      - {label: "{cost}: original mean", key: "accuracy.{cost}.original.mean"}
      - {label: "{cost}: filtered q50", key: "accuracy.{cost}.filtered.q50"}
      - {label: "{cost}: filtered mean", key: "accuracy.{cost}.filtered.mean"}
      - {label: "{cost}: SRTM q50", key: "accuracy.{cost}.srtm.q50"}
      - {label: "{cost}: SRTM mean", key: "accuracy.{cost}.srtm.mean"}
