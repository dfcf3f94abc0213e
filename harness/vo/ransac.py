"""Seeded robust estimation for the tracker and the odometry.

OpenCV 5.1 routes ``findFundamentalMat(FM_RANSAC)``, ``findEssentialMat(RANSAC/USAC_*)`` and
``solvePnPRansac`` through its USAC framework, whose random generator is **not** reset by
``cv2.setRNGSeed``, so seeding through it alone leaves trials with different seeds bit-identical. Passing
``cv2.UsacParams`` with ``randomGeneratorState`` set makes a seed select the RANSAC samples, so
trials differ (and a given seed still reproduces exactly).

The classic ``solvePnPRansac`` (EPnP / iterative minimal solvers) draws its samples from a
generator with a fixed internal seed that ``cv2.setRNGSeed`` does not reach either.
:func:`pnp_ransac` feeds it the correspondences in a seed-dependent order, so the same sample
indices pick different points, and maps the inliers back to the caller's order.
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


def pnp_ransac(obj: np.ndarray, img: np.ndarray, K: np.ndarray, seed: int, *, iterations: int,
               reproj_px: float, confidence: float = 0.99, prior: tuple[np.ndarray, np.ndarray] | None = None):
    """Seeded ``cv2.solvePnPRansac``: ``(ok, rvec, tvec, inlier indices [M] into obj/img or None)``.

    ``prior`` = ``(rvec0, tvec0)`` starts the iterative solver from a guess; without it EPnP is used.
    """
    import cv2

    obj = np.ascontiguousarray(obj, np.float64)
    img = np.ascontiguousarray(img, np.float64)
    perm = np.random.default_rng(int(seed) % (2**63)).permutation(len(obj))
    o, i = np.ascontiguousarray(obj[perm]), np.ascontiguousarray(img[perm])
    K = np.asarray(K, np.float64)
    try:
        if prior is not None:
            rvec0, tvec0 = (np.array(a, np.float64).reshape(3, 1) for a in prior)
            ok, rvec, tvec, inl = cv2.solvePnPRansac(o, i, K, None, rvec0, tvec0, True, int(iterations),
                                                     float(reproj_px), float(confidence), None, cv2.SOLVEPNP_ITERATIVE)
        else:
            ok, rvec, tvec, inl = cv2.solvePnPRansac(o, i, K, None, iterationsCount=int(iterations),
                                                     reprojectionError=float(reproj_px), confidence=float(confidence),
                                                     flags=cv2.SOLVEPNP_EPNP)
    except cv2.error:
        return False, None, None, None
    if not ok or inl is None:
        return bool(ok), rvec, tvec, None
    return True, rvec, tvec, perm[np.asarray(inl).reshape(-1)]
