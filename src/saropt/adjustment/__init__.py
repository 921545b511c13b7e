"""Multi-sensor block adjustment (paper 2.3, 3.4, Tables 3-4): the SAR stays fixed, the
optical RPC gets an image-space bias estimated from SAR-optical tie points.

- :mod:`saropt.adjustment.estimate`: the Gauss-Markov estimate of the bias, its check points;
- :mod:`saropt.adjustment.surface_heights`: tie-point heights where the SAR ray meets a surface;
- :mod:`saropt.adjustment.tiepoints`: automatic SAR-optical tie points.
"""

from saropt.adjustment.estimate import (
    AdjustmentResult,
    CheckResiduals,
    adjust_optical_rpc,
    check_point_residuals,
    combine_groups,
    estimate_bias,
    predict_in_optical,
    residual_stats,
    table3_rows,
    table4_rows,
)

__all__ = ["AdjustmentResult", "CheckResiduals", "adjust_optical_rpc", "check_point_residuals",
           "combine_groups", "estimate_bias", "predict_in_optical", "residual_stats",
           "table3_rows", "table4_rows"]
