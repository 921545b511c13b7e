"""saropt: SAR-optical stereogrammetry over urban areas.

Implements the framework of Bagheri, Schmitt, d'Angelo and Zhu, "A framework for
SAR-optical stereogrammetry over urban areas", ISPRS J. Photogramm. Remote Sens. 146 (2018):
RPCs fitted to the SAR range-Doppler model, RPC block adjustment of the optical image to the
SAR, SAR-optical epipolar curves, semi-global matching with Mutual Information and Census,
triangulation and evaluation against LiDAR.
"""

from saropt.lazy import lazy_api


def _numba_cache_locator() -> None:
    """With SAROPT_NUMBA_CACHE_DIR set, numba caches saropt's kernels by their library code
    (:mod:`saropt.numba_cache`): named to numba before it is imported (its
    ``NUMBA_CACHE_LOCATOR_CLASSES`` setting, so ``import saropt`` does not import numba),
    or added to its locators if it is loaded already."""
    import os
    import sys

    if not os.environ.get("SAROPT_NUMBA_CACHE_DIR"):
        return
    if "numba" in sys.modules:
        from saropt.numba_cache import install

        install()
    elif not os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES"):
        # the one locator named: it hands any other function to numba's own
        os.environ["NUMBA_CACHE_LOCATOR_CLASSES"] = "saropt.numba_cache.LibraryCacheLocator"


_numba_cache_locator()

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
