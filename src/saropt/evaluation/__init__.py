"""Evaluation against the LiDAR (paper 3.5, Tables 5-6, Figs 18-22): the distance of each
point to the plane of its k nearest LiDAR points (:mod:`.knn`), split into X, Y, Z, their
statistics (:mod:`.stats`), SRTM-based outlier removal, whole-cloud (:mod:`.api`), streamed
(:mod:`.stream`) and ground-block (:mod:`.blocks`) reports."""

from saropt.evaluation.api import (
    accuracy_report,
    axis_statistics,
    distance_quantiles,
    evaluate_cloud,
    srtm_filter_mask,
)
from saropt.evaluation.reference import blockwise_accuracy_report  # the in-memory oracle
from saropt.evaluation.stream import streamed_accuracy_report

__all__ = ["accuracy_report", "axis_statistics", "blockwise_accuracy_report",
           "distance_quantiles", "evaluate_cloud", "srtm_filter_mask",
           "streamed_accuracy_report"]
