"""Pluggable depth estimators (stereo matching, monocular model adapters); see :mod:`harness.depth.base`."""

from harness.depth.base import (
    BUILTIN_ESTIMATORS,
    ENTRY_POINT_GROUP,
    DepthEstimator,
    available_estimators,
    get_estimator_class,
    make_estimator,
)

__all__ = [
    "BUILTIN_ESTIMATORS",
    "ENTRY_POINT_GROUP",
    "DepthEstimator",
    "available_estimators",
    "get_estimator_class",
    "make_estimator",
]
