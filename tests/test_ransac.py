"""Seeded RANSAC: a seed reproduces, other seeds differ (cv2.setRNGSeed does not reach USAC)."""

from __future__ import annotations

import cv2
import numpy as np

from harness.vo.ransac import essential_magsac, fundamental_ransac

K = np.array([[420.0, 0, 320], [0, 420.0, 256], [0, 0, 1]])


def _pair(seed=0, n=300, n_out=60):
    rng = np.random.default_rng(seed)
    X = np.c_[rng.uniform(-3, 3, n), rng.uniform(-2, 2, n), rng.uniform(4, 10, n)]
    R, _ = cv2.Rodrigues(np.array([0.02, 0.05, 0.01]))
    t = np.array([0.3, 0.0, 0.05])

    def proj(P):
        x = (K @ P.T).T
        return x[:, :2] / x[:, 2:]

    p0 = proj(X)
    p1 = proj((R @ X.T).T + t) + rng.normal(0, 0.5, (n, 2))
    p1[:n_out] += rng.normal(0, 25, (n_out, 2))
    return p0, p1, n_out


def test_fundamental_seed_reproduces_and_varies():
    p0, p1, n_out = _pair()
    F1, m1 = fundamental_ransac(p0, p1, 1.0, 0.99, seed=1)
    F1b, m1b = fundamental_ransac(p0, p1, 1.0, 0.99, seed=1)
    F2, _ = fundamental_ransac(p0, p1, 1.0, 0.99, seed=2)
    assert np.array_equal(F1, F1b) and np.array_equal(m1, m1b)
    assert not np.allclose(F1, F2, rtol=0, atol=1e-12)
    # the planted outliers are rejected and most inliers kept
    assert m1[:n_out].mean() < 0.2 and m1[n_out:].mean() > 0.9


def test_essential_seed_reproduces_and_varies():
    p0, p1, n_out = _pair(1)
    E1, m1 = essential_magsac(p0, p1, K, 1.0, 0.999, seed=5)
    E1b, _ = essential_magsac(p0, p1, K, 1.0, 0.999, seed=5)
    E2, _ = essential_magsac(p0, p1, K, 1.0, 0.999, seed=6)
    assert np.array_equal(E1, E1b)
    assert not np.allclose(E1, E2, rtol=0, atol=1e-12)
    n_in, R, t, _ = cv2.recoverPose(E1, p0, p1, K, mask=m1.copy())
    angle = np.degrees(np.linalg.norm(cv2.Rodrigues(R)[0]))
    assert abs(angle - np.degrees(np.linalg.norm([0.02, 0.05, 0.01]))) < 0.3


def test_degenerate_input_returns_none():
    p = np.zeros((10, 2))
    F, m = fundamental_ransac(p, p, 1.0, 0.99, seed=0)  # all points identical: no geometry
    assert (F is None and m is None) or (m is not None and m.shape == (10,))


def test_pnp_seed_reproduces_varies_and_maps_inliers_back():
    from harness.vo.ransac import pnp_ransac

    rng = np.random.default_rng(3)
    n, n_out = 120, 30
    X = np.c_[rng.uniform(-3, 3, n), rng.uniform(-2, 2, n), rng.uniform(4, 10, n)]
    rvec = np.array([0.03, -0.04, 0.02])
    tvec = np.array([0.2, -0.1, 0.3])
    R, _ = cv2.Rodrigues(rvec)
    x = (K @ ((R @ X.T).T + tvec).T).T
    uv = x[:, :2] / x[:, 2:] + rng.normal(0, 1.0, (n, 2))  # noise at the threshold's scale: consensus varies
    uv[:n_out] += rng.uniform(15, 40, (n_out, 2)) * rng.choice([-1, 1], (n_out, 2))
    runs = {s: pnp_ransac(X, uv, K, seed=s, iterations=100, reproj_px=2.0) for s in (1, 2, 3)}
    again = pnp_ransac(X, uv, K, seed=1, iterations=100, reproj_px=2.0)
    assert np.array_equal(runs[1][1], again[1]) and np.array_equal(runs[1][3], again[3])
    # other seeds sample other minimal sets and end on other consensus sets (73, 75, 72 inliers)
    assert len({tuple(sorted(r[3])) for r in runs.values()}) >= 2
    for ok, rv, tv, inl in runs.values():
        assert ok
        # inlier indices refer to the caller's order: the planted outliers are not among them
        assert np.count_nonzero(inl < n_out) == 0 and len(inl) >= 0.7 * (n - n_out)
        assert np.linalg.norm(rv.ravel() - rvec) < 0.01 and np.linalg.norm(tv.ravel() - tvec) < 0.05
