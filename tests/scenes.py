"""A tiny test-only renderer: a textured box (a short corridor) seen from inside by a pinhole camera.

Ray-box intersection per pixel; each of the six faces carries its own smooth random texture
(blurred noise, ``PX_PER_M`` texels per metre, wrapped). Camera frame is OpenCV's (x right, y
down, z forward), poses are ``T_world_cam``. Small and deterministic: a 320x256 frame is cheap to render.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np
from scipy.ndimage import gaussian_filter
from scipy.spatial.transform import Rotation

from harness.core.sequence import CameraModel, ImuBatch, Trajectory

W, H = 320, 256
BOX_LO = np.array([-2.0, -1.2, -3.0])
BOX_HI = np.array([2.0, 1.2, 10.0])
PX_PER_M = 100.0


def camera(width: int = W, height: int = H, dist=None) -> CameraModel:
    f = 0.78 * width
    K = np.array([[f, 0, width / 2 - 0.5], [0, f, height / 2 - 0.5], [0, 0, 1]])
    return CameraModel(width, height, K, np.zeros(5) if dist is None else np.asarray(dist, float))


def textures(seed: int = 0, size: int = 512) -> list[np.ndarray]:
    """Six float32 textures in [40, 215]: blurred noise at two scales."""
    r = np.random.default_rng(seed)
    out = []
    for _ in range(6):
        a = gaussian_filter(r.normal(size=(size, size)), 3, mode="wrap")
        b = gaussian_filter(r.normal(size=(size, size)), 10, mode="wrap")
        t = a / a.std() + 1.5 * b / b.std()
        t = (t - t.min()) / (t.max() - t.min())
        out.append((40 + 175 * t).astype(np.float32))
    return out


@functools.lru_cache(maxsize=4)
def _rays(w: int, h: int, K: tuple, dist: tuple) -> np.ndarray:
    """Camera-frame rays ``[H, W, 3]`` with z = 1; each (distorted) pixel looks along its undistorted ray."""
    K, dist = np.array(K).reshape(3, 3), np.array(dist)
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    if np.any(dist != 0):
        n = cv2.undistortPoints(np.stack([u, v], -1).reshape(-1, 1, 2), K, dist).reshape(h, w, 2)
        return np.concatenate([n, np.ones((h, w, 1))], -1)
    return np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)


def render(T_world_cam: np.ndarray, cam: CameraModel, tex: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Image ``[H, W]`` float32 (0-255) and z-depth ``[H, W]`` float32 metres of the box interior.

    With a distorted camera the image is distorted as that camera would record it.
    """
    h, w = cam.height, cam.width
    d_cam = _rays(w, h, tuple(cam.K.ravel()), tuple(cam.dist))
    R, o = T_world_cam[:3, :3], T_world_cam[:3, 3]
    dc = d_cam.reshape(-1, 3).astype(np.float32)
    Rf = R.astype(np.float32)
    # three axpys rather than a [N,3]x[3,3] matmul: BLAS threading makes that slow on busy machines
    d = dc[:, :1] * Rf[:, 0] + dc[:, 1:2] * Rf[:, 1] + dc[:, 2:3] * Rf[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        tb = np.where(d > 0, (BOX_HI - o).astype(np.float32) / d, (BOX_LO - o).astype(np.float32) / d)
    tb[~(np.isfinite(tb) & (tb > 0))] = np.inf
    axis = np.argmin(tb, axis=1)
    rows = np.arange(len(axis))
    t = tb[rows, axis]
    p = o.astype(np.float32) + t[:, None] * d
    face = 2 * axis + (d[rows, axis] > 0)
    img = np.zeros(h * w, np.float32)
    uv_axes = {0: (2, 1), 1: (0, 2), 2: (0, 1)}
    for f in np.unique(face):
        sel = np.flatnonzero(face == f)
        ia, ib = uv_axes[int(f) // 2]
        pad = -len(sel) % 256  # remap wants maps under 32767 rows: sample as [n / 256, 256]
        mu = np.pad(p[sel, ia] * PX_PER_M, (0, pad)).reshape(-1, 256)
        mv = np.pad(p[sel, ib] * PX_PER_M, (0, pad)).reshape(-1, 256)
        out = cv2.remap(tex[int(f)], mu, mv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
        img[sel] = out.reshape(-1)[: len(sel)]
    img, t = img.reshape(h, w), t.reshape(h, w)
    return img, t.astype(np.float32)  # d_cam has z = 1, so the ray parameter is the z-depth


def to_u8(img: np.ndarray) -> np.ndarray:
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def fixed_pattern(h: int = H, w: int = W, seed: int = 7, strength: float = 1.0) -> np.ndarray:
    """A strong fixed pattern (column stripes plus hot-pixel blobs), float32 offsets in grey levels."""
    r = np.random.default_rng(seed)
    cols = r.normal(0, 12, size=w).astype(np.float32)
    pat = np.tile(cols, (h, 1))
    for _ in range(400):
        y, x = r.integers(2, h - 3), r.integers(2, w - 3)
        pat[y - 1 : y + 2, x - 1 : x + 2] += r.choice([-1, 1]) * r.uniform(60, 110)
    return strength * pat


def pose(position, yaw_deg: float = 0.0, pitch_deg: float = 0.0, roll_deg: float = 0.0) -> np.ndarray:
    """``T_world_cam`` from a position and yaw (about -y, i.e. turning right is positive), pitch, roll."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("YXZ", [yaw_deg, -pitch_deg, roll_deg], degrees=True).as_matrix()
    T[:3, 3] = position
    return T


def orbit(n: int = 80, fps: float = 30.0, radius: float = 0.6, yaw_amp_deg: float = 12.0) -> np.ndarray:
    """``[n, 4, 4]`` poses: one lap of a horizontal circle with a gentle yaw sweep, looking down the box."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    Ts = []
    for ai in a:
        pos = [radius * np.sin(ai), 0.15 * np.sin(2 * ai), radius * (1 - np.cos(ai))]
        Ts.append(pose(pos, yaw_deg=yaw_amp_deg * np.sin(ai), pitch_deg=3 * np.sin(2 * ai)))
    return np.array(Ts)


def stamps(n: int, fps: float = 30.0) -> np.ndarray:
    return np.round(np.arange(n) / fps * 1e9).astype(np.int64)


def gyro_between(T0: np.ndarray, T1: np.ndarray, t0_ns: int, t1_ns: int, n: int = 10) -> ImuBatch:
    """Constant-rate gyro samples in ``(t0, t1]`` reproducing the rotation ``T0 -> T1`` (IMU = camera)."""
    rv = Rotation.from_matrix(T0[:3, :3].T @ T1[:3, :3]).as_rotvec()
    dt = (t1_ns - t0_ns) * 1e-9
    t = np.linspace(t0_ns, t1_ns, n + 1)[1:].astype(np.int64)
    return ImuBatch(t, np.tile(rv / dt, (n, 1)), np.zeros((n, 3)))


def trajectory(Ts: np.ndarray, fps: float = 30.0) -> Trajectory:
    return Trajectory.from_matrices(stamps(len(Ts), fps), Ts)
