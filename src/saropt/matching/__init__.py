"""Dense matching: Census, hierarchical Mutual Information, their weighted sum, and
semi-global matching (Hirschmueller 2008; paper section 2.4).

All kernels work on a GENERIC cost volume of shape (H, W, D): H, W the reference image's
rows and columns, D the hypothesis index. For rectified pairs hypothesis k is the
disparity ``min_disp + k`` (left column x matches right column x - d); for SAR-optical
matching (`saropt.matching.epipolar_volume`) it is a height step along the epipolar curve.
Costs are uint16 on a normalised scale: 0 is a perfect match, `COST_SCALE` the worst (and
the cost given to hypotheses whose sample falls outside the other image or on nodata).
"""

from saropt.lazy import lazy_api

#: the package's names -> their modules, imported on first use (PEP 562), so that reading
#: a constant of :mod:`saropt.matching.scale` does not compile the kernels
_API = {
    "COST_SCALE": "saropt.matching.scale",
    "EpipolarMatch": "saropt.matching.epipolar_volume",
    "match_epipolar": "saropt.matching.epipolar_volume",
    "SGMParams": "saropt.matching.hierarchy",
    "MatchParams": "saropt.matching.rectified",
    "match_rectified": "saropt.matching.rectified",
}

__all__ = sorted(_API)


__getattr__, __dir__ = lazy_api("saropt.matching", _API, globals())
