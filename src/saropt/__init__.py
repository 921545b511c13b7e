"""saropt: SAR-optical stereogrammetry over urban areas.

Implements the framework of Bagheri, Schmitt, d'Angelo and Zhu, "A framework for
SAR-optical stereogrammetry over urban areas", ISPRS J. Photogramm. Remote Sens. 146 (2018):
RPCs fitted to the SAR range-Doppler model, RPC block adjustment of the optical image to the
SAR, SAR-optical epipolar curves, semi-global matching with Mutual Information and Census,
triangulation and evaluation against LiDAR.
"""

__version__ = "0.1.0"
