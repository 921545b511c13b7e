"""Optical-optical RPC stereo around the dense matcher: sparse matches, pointing correction,
height range, gridding onto a given map grid, and the real-data validation against a peer's
DSM (target ``validation``). The dense matching itself is
:func:`saropt.matching.epipolar_volume.match_epipolar` (the paper's epipolar-curve matching
in the reference geometry); :mod:`saropt.stereo.rectified` is a cross-check through a local
rectification and :func:`saropt.matching.match_rectified`.
"""
