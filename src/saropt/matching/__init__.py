"""Dense matching: Census, hierarchical Mutual Information, their weighted sum, and
semi-global matching (Hirschmueller 2008; paper section 2.4).

All kernels work on a GENERIC cost volume of shape (H, W, D): H, W the reference image's
rows and columns, D the hypothesis index. For rectified pairs hypothesis k is the
disparity ``min_disp + k`` (left column x matches right column x - d); for SAR-optical
matching (`saropt.matching.epipolar_volume`) it is a height step along the epipolar curve.
Costs are uint16 on a normalised scale: 0 is a perfect match, `COST_SCALE` the worst (and
the cost given to hypotheses whose sample falls outside the other image or on nodata).
"""

from saropt.matching.costs import COST_SCALE
from saropt.matching.epipolar_volume import EpipolarMatch, match_epipolar
from saropt.matching.hierarchy import SGMParams
from saropt.matching.rectified import MatchParams, match_rectified

__all__ = ["COST_SCALE", "EpipolarMatch", "MatchParams", "SGMParams", "match_epipolar",
           "match_rectified"]
