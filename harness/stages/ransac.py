"""Seeded robust estimation for the tracker and the odometry.

OpenCV 5.1 routes ``findFundamentalMat(FM_RANSAC)``, ``findEssentialMat(RANSAC/USAC_*)`` and
``solvePnPRansac`` through its USAC framework, whose random generator is **not** reset by
``cv2.setRNGSeed``: trials with different seeds gave bit-identical results. Passing
``cv2.UsacParams`` with ``randomGeneratorState`` set makes a seed select the RANSAC samples, so
trials differ (and a given seed still reproduces exactly).
"""

from __future__ import annotations

import numpy as np


def _params(seed: int, threshold: float, confidence: float, max_iters: int, magsac: bool):
    import cv2

    p = cv2.UsacParams()
    p.randomGeneratorState = int(seed) % 2_147_483_647  # a C int: keep it positive and in range
    p.threshold = float(threshold)
    p.confidence = float(confidence)
    p.maxIterations = int(max_iters)
    p.sampler = cv2.SAMPLING_UNIFORM
    if magsac:  # as cv2.USAC_MAGSAC
        p.score, p.loMethod, p.loIterations, p.loSampleSize = cv2.SCORE_METHOD_MAGSAC, cv2.LOCAL_OPTIM_SIGMA, 10, 20
        p.final_polisher, p.final_polisher_iterations = cv2.MAGSAC, 10
    else:  # RANSAC with MSAC scoring and inner local optimisation
        p.score, p.loMethod, p.loIterations, p.loSampleSize = cv2.SCORE_METHOD_MSAC, cv2.LOCAL_OPTIM_INNER_LO, 10, 14
        p.final_polisher, p.final_polisher_iterations = cv2.LSQ_POLISHER, 3
    return p


def fundamental_ransac(p0: np.ndarray, p1: np.ndarray, threshold: float, confidence: float, seed: int,
                       max_iters: int = 2000):
    """``(F, inlier mask [N] bool)`` or ``(None, None)``; plain RANSAC with MSAC scoring."""
    import cv2

    p = _params(seed, threshold, confidence, max_iters, magsac=False)
    try:
        F, mask = cv2.findFundamentalMat(np.ascontiguousarray(p0, np.float64), np.ascontiguousarray(p1, np.float64), p)
    except cv2.error:
        return None, None
    if F is None or mask is None:
        return None, None
    return F, mask.reshape(-1).astype(bool)


def essential_magsac(p0: np.ndarray, p1: np.ndarray, K: np.ndarray, threshold: float, confidence: float,
                     seed: int, max_iters: int = 1000):
    """``(E, mask [N, 1] uint8)`` with MAGSAC++ scoring (as ``cv2.USAC_MAGSAC``), seeded; or ``(None, None)``."""
    import cv2

    p = _params(seed, threshold, confidence, max_iters, magsac=True)
    K = np.asarray(K, np.float64)
    z = np.zeros(5)
    try:
        E, mask = cv2.findEssentialMat(np.ascontiguousarray(p0, np.float64), np.ascontiguousarray(p1, np.float64),
                                       K, K, z, z, p)
    except cv2.error:
        return None, None
    return E, mask
