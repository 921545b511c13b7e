"""saropt: SAR-optical stereogrammetry over urban areas.

Implements the framework of Bagheri, Schmitt, d'Angelo and Zhu, "A framework for
SAR-optical stereogrammetry over urban areas", ISPRS J. Photogramm. Remote Sens. 146 (2018):
RPCs fitted to the SAR range-Doppler model, RPC block adjustment of the optical image to the
SAR, SAR-optical epipolar curves, semi-global matching with Mutual Information and Census,
triangulation and evaluation against LiDAR.
"""

from saropt.lazy import lazy_api
from saropt.numba_cache import install as _install_numba_cache

# numba's cache keyed on each kernel's library code, when SAROPT_NUMBA_CACHE_DIR is set
# (saropt.numba_cache): before any kernel module is imported
_install_numba_cache()

__version__ = "0.1.0"

#: the public API: name -> module (imported on first use, so ``import saropt`` stays light)
_API = {
    "SensorModel": "saropt.sensors.base",
    "RPCModel": "saropt.sensors.rpc",
    "RangeDopplerModel": "saropt.sensors.range_doppler",
    "BiasCorrectedModel": "saropt.sensors.bias",
    "ImageBias": "saropt.sensors.bias",
    "read_rpc": "saropt.io.rpc_readers",
    "write_rpc_json": "saropt.io.rpc_writers",
    "write_rpb": "saropt.io.rpc_writers",
    "read_tsx_annotation": "saropt.io.terrasarx",
    "fit_rpc": "saropt.rpcfit",
    "triangulate": "saropt.triangulate",
    "trace_epipolar_curve": "saropt.epipolar",
    "estimate_bias": "saropt.adjustment.estimate",
    "adjust_optical_rpc": "saropt.adjustment.estimate",
    "SGMParams": "saropt.matching.hierarchy",
    "match_epipolar": "saropt.matching.epipolar_volume",
    "points_from_height_map": "saropt.reconstruction.points",
    "grid_dsm": "saropt.reconstruction.points",
    "fill_dsm": "saropt.reconstruction.fill",
    "orthorectify": "saropt.reconstruction.ortho",
    "write_rpc_vrt": "saropt.io.vrt",
    "write_ply": "saropt.io.ply",
    "accuracy_report": "saropt.evaluation.api",
}

__all__ = sorted(_API)


__getattr__, __dir__ = lazy_api("saropt", _API, globals())
