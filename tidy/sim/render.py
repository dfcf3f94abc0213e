"""Ray casting a :class:`tidy.sim.scene.Scene` into a thermal camera's image and depth.

The :class:`Renderer` is vectorised numpy ray casting: per-pixel ray directions are
precomputed in the camera frame (with z = 1, so the ray parameter *is* the z-depth, and the
distorted pixel grid is handled by undistorting the pixel coordinates once); per frame they are
rotated into the world, the shell is hit in closed form, and each solid box is slab-tested only
inside its projected bounding rectangle. The texture is then sampled bilinearly from a mipmap
chosen by the pixel's footprint on the surface (trilinear between two levels), which keeps far
surfaces from aliasing into flicker. Everything is float32.

World frame: z up, metres. Temperatures: degrees Celsius.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tidy.errors import TidyError
from tidy.sim.scene import MIP_LEVELS, TEXEL_M, Scene

_NEAR = 1e-3  # metres: the plane the projected bounding rectangles are clipped at
# The 12 edges of a box as pairs of Box.corners() indices (corners differing in one coordinate).
_EDGES = np.array([(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1])


@dataclass
class RenderResult:
    celsius: np.ndarray  # [H, W] float32
    depth: np.ndarray  # [H, W] float32 z-depth (metres)


class Renderer:
    """Ray caster for one camera (intrinsics fixed): ``render(R_world_cam, p_world_cam)``.

    Args:
        scene: a :class:`Scene`.
        K: [3, 3] intrinsics; dist: OpenCV ``(k1, k2, p1, p2, k3)`` or ``None``; the rendered image
            is the *distorted* image when ``dist`` is given.
        width, height: image size.
        supersample: 1 (no anti-aliasing) or 2 (2x2 rays per pixel, averaged; depth from the
            pixel-centre ray).
        psf_sigma_px: Gaussian blur of the optics (thermal lenses are soft), 0 to disable.
        trilinear: blend two mip levels (smooth in time); ``False`` takes the nearest level
            (one texture lookup a ray instead of two; slight popping where the level changes).
    """

    def __init__(self, scene: Scene, K: np.ndarray, width: int, height: int, dist=None,
                 supersample: int = 1, psf_sigma_px: float = 0.5, trilinear: bool = True):  # fmt: skip
        if supersample not in (1, 2):
            raise TidyError(f"synthetic: supersample must be 1 or 2, got {supersample}")
        self.scene = scene
        self.K = np.asarray(K, np.float64)
        self.width, self.height = int(width), int(height)
        self.dist = None if dist is None or not np.any(dist) else np.asarray(dist, np.float64)
        self.supersample = supersample
        self.psf_sigma_px = float(psf_sigma_px)
        self.trilinear = bool(trilinear)
        self.fx = float(self.K[0, 0])
        self.rays = self._rays(1)
        self.rays_ss = self._rays(2) if supersample == 2 else None

    def _rays(self, ss: int):
        """Normalised camera-frame directions ``(xn, yn)`` for every (sub)pixel, [h, w] float32 each."""
        off = (np.arange(ss) + 0.5) / ss - 0.5
        us = (np.arange(self.width)[:, None] + off[None, :]).reshape(-1)
        vs = (np.arange(self.height)[:, None] + off[None, :]).reshape(-1)
        uu, vv = np.meshgrid(us, vs)
        return self._rays_at(uu, vv)

    def _rays_at(self, uu: np.ndarray, vv: np.ndarray) -> dict:
        h, w = uu.shape
        if self.dist is None:
            xn = (uu - self.K[0, 2]) / self.K[0, 0]
            yn = (vv - self.K[1, 2]) / self.K[1, 1]
        else:
            import cv2

            pts = np.stack([uu, vv], axis=-1).reshape(-1, 1, 2).astype(np.float64)
            crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-10)
            und = cv2.undistortPoints(pts, self.K, self.dist, R=None, P=None, criteria=crit).reshape(h, w, 2)
            xn, yn = und[..., 0], und[..., 1]
        xn, yn = xn.astype(np.float32), yn.astype(np.float32)
        return {
            "xn": xn, "yn": yn, "norm": np.sqrt(xn * xn + yn * yn + 1).astype(np.float32),
            "colmin": xn.min(axis=0), "colmax": xn.max(axis=0), "rowmin": yn.min(axis=1), "rowmax": yn.max(axis=1),
        }  # fmt: skip

    @staticmethod
    def _rect(corners: np.ndarray, z: np.ndarray, rays: dict):
        """Pixel rectangle (row, col slices) holding a box's projection, or None when off-screen."""
        if not np.all(z > _NEAR):
            # Straddles the camera plane: the part in front is bounded by the corners in front
            # and the points where the box's edges cross z = near.
            za, zb = z[_EDGES[:, 0]], z[_EDGES[:, 1]]
            cross = (za - _NEAR) * (zb - _NEAR) < 0
            s_ = (_NEAR - za[cross]) / (zb[cross] - za[cross])
            ca, cb = corners[_EDGES[cross, 0]], corners[_EDGES[cross, 1]]
            corners = np.concatenate([corners[z > _NEAR], ca + s_[:, None] * (cb - ca)])
        xs, ys = corners[:, 0] / corners[:, 2], corners[:, 1] / corners[:, 2]
        cols = np.nonzero((rays["colmax"] >= xs.min()) & (rays["colmin"] <= xs.max()))[0]
        rows = np.nonzero((rays["rowmax"] >= ys.min()) & (rays["rowmin"] <= ys.max()))[0]
        if len(cols) == 0 or len(rows) == 0:
            return None
        return (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))

    # -- casting ----------------------------------------------------------------------------------
    def cast(self, R: np.ndarray, p: np.ndarray, rays: dict, cull: bool = True) -> tuple[np.ndarray, np.ndarray, list]:
        """Nearest hit per ray: z-depth [h, w] float32, global face id [h, w] int32, world dirs.

        ``cull=False`` tests every box against every ray (slow; for checking the culling).
        """
        sc = self.scene
        xn, yn = rays["xn"], rays["yn"]
        R32 = R.astype(np.float32)
        d = [R32[i, 0] * xn + R32[i, 1] * yn + R32[i, 2] for i in range(3)]
        for i in range(3):
            tiny = np.abs(d[i]) < 1e-9
            if tiny.any():
                d[i][tiny] = 1e-9
        inv = [np.float32(1.0) / di for di in d]
        o = p.astype(np.float64)
        # Shell (box 0): the far hit, per axis the wall the ray points at.
        lo, hi = sc.lo[0], sc.hi[0]
        if np.any(o <= lo) or np.any(o >= hi):
            raise TidyError(f"synthetic: camera at {np.round(o, 3).tolist()} is outside the {sc.name} scene")
        # Arithmetic selects throughout (mask * difference): np.where is dear on noisy masks.
        ts, poss = [], []
        for i in range(3):
            pos = d[i] > 0
            ts.append((np.float32(lo[i] - o[i]) + pos * np.float32(hi[i] - lo[i])) * inv[i])
            poss.append(pos)
        t01 = np.minimum(ts[0], ts[1])
        t = np.minimum(t01, ts[2])
        a1 = ts[1] < ts[0]
        a2 = ts[2] < t01
        axis = (a1 & ~a2).astype(np.int32) + 2 * a2
        side = np.where(a2, poss[2], np.where(a1, poss[1], poss[0]))
        face = (2 * axis + side).astype(np.int32)
        # Solids: slab test inside each box's projected rectangle.
        h, w = xn.shape
        Rt = R.T
        for b in range(1, len(sc.boxes)):
            corners = (sc.boxes[b].corners() - o) @ Rt.T  # camera frame, [8, 3]
            z = corners[:, 2]
            if not cull:
                sl = (slice(0, h), slice(0, w))
            elif np.all(z <= _NEAR):
                continue  # entirely behind the camera
            else:
                sl = self._rect(corners, z, rays)
                if sl is None:
                    continue
            tn = None
            tf = None
            ax_n = None
            for i in range(3):
                ii = inv[i][sl]
                t1 = np.float32(sc.lo[b, i] - o[i]) * ii
                t2 = np.float32(sc.hi[b, i] - o[i]) * ii
                tmin = np.minimum(t1, t2)
                tmax = np.maximum(t1, t2)
                if tn is None:
                    tn, tf, ax_n = tmin, tmax, np.zeros(tmin.shape, np.int32)
                else:
                    bigger = tmin > tn
                    tn = np.where(bigger, tmin, tn)
                    ax_n = np.where(bigger, np.int32(i), ax_n)
                    tf = np.minimum(tf, tmax)
            tsub = t[sl]
            hit = (tn <= tf) & (tn > 1e-4) & (tn < tsub)
            if not hit.any():
                continue
            # Entering face: the low side when the ray goes up that axis.
            dsel = np.where(ax_n == 0, d[0][sl], np.where(ax_n == 1, d[1][sl], d[2][sl]))
            fsub = (6 * b + 2 * ax_n + (dsel < 0)).astype(np.int32)
            t[sl] = np.where(hit, tn, tsub)
            face[sl] = np.where(hit, fsub, face[sl])
        return t, face, d

    # -- shading ----------------------------------------------------------------------------------
    def shade(self, t, face, d, p, rays) -> np.ndarray:
        """Temperature (Celsius) [h, w] float32 at the hits, mipmapped by pixel footprint."""
        sc = self.scene
        o = p.astype(np.float32)
        P = [o[i] + t * d[i] for i in range(3)]
        ax = np.take(sc.normal_axis, face)
        is0, is1, is2 = ax == 0, ax == 1, ax == 2
        # Arithmetic selects (mask * difference), as above: cheaper than np.where on frame-sized arrays.
        u = P[0] + is0 * (P[1] - P[0]) - np.take(sc.u0, face)
        v = P[2] + is2 * (P[1] - P[2]) - np.take(sc.v0, face)
        # Footprint of a pixel on the surface (metres): ray length / f, stretched by obliquity.
        dn = np.abs(d[0] * is0 + d[1] * is1 + d[2] * is2)
        norm = rays["norm"]
        ss = 2 if rays is self.rays_ss else 1
        foot = (t * norm) * np.sqrt(norm / np.maximum(dn, np.float32(1e-3))) * np.float32(1.0 / (self.fx * ss * TEXEL_M))
        lvl = np.clip(np.log2(np.maximum(foot, np.float32(1.0))), np.float32(0.0), np.float32(MIP_LEVELS - 1))
        nu0 = np.take(sc.nu0, face)
        nv0 = np.take(sc.nv0, face)
        if not self.trilinear:
            return self._lookup((lvl + np.float32(0.5)).astype(np.int32), face, u, v, nu0, nv0)
        lf = np.floor(lvl)
        fr = lvl - lf
        l0 = lf.astype(np.int32)
        l1 = np.minimum(l0 + 1, MIP_LEVELS - 1)
        a = self._lookup(l0, face, u, v, nu0, nv0)
        b = self._lookup(l1, face, u, v, nu0, nv0)
        return a + fr * (b - a)

    def _lookup(self, lvl, face, u, v, nu0, nv0) -> np.ndarray:
        """Bilinear sample of mip level ``lvl`` [h, w] of face ``face`` at face coords ``(u, v)`` m."""
        sc = self.scene
        scale = np.take(sc.level_scale, lvl)
        nu = nu0 >> lvl
        nv = nv0 >> lvl
        # (int32 - float32 would promote to float64: convert first.)
        fu = np.minimum(np.maximum(u * scale - np.float32(0.5), np.float32(0.0)), (nu - 1).astype(np.float32) - np.float32(1e-3))
        fv = np.minimum(np.maximum(v * scale - np.float32(0.5), np.float32(0.0)), (nv - 1).astype(np.float32) - np.float32(1e-3))
        fu0 = np.floor(fu)
        fv0 = np.floor(fv)
        au = fu - fu0  # float32 - float32: an int array here would promote everything to float64
        av = fv - fv0
        idx = np.take(sc.offset_flat, lvl * sc.n_faces + face) + fv0.astype(np.int32) * nu + fu0.astype(np.int32)
        A = sc.atlas
        a00 = np.take(A, idx)
        top = a00 + au * (np.take(A, idx + 1) - a00)
        idx += nu
        a10 = np.take(A, idx)
        bot = a10 + au * (np.take(A, idx + 1) - a10)
        return top + av * (bot - top)

    def depth_at(self, R_world_cam: np.ndarray, p_world_cam: np.ndarray, uv: np.ndarray) -> np.ndarray:
        """z-depth (metres) [N] of the rays through arbitrary sub-pixel points ``uv`` [N, 2]."""
        uv = np.asarray(uv, np.float64).reshape(-1, 2)
        rays = self._rays_at(uv[None, :, 0], uv[None, :, 1])
        t, _, _ = self.cast(np.asarray(R_world_cam, np.float64), np.asarray(p_world_cam, np.float64), rays)
        return t[0]

    def render(self, R_world_cam: np.ndarray, p_world_cam: np.ndarray) -> RenderResult:
        """Temperature image (Celsius) and z-depth (metres) for camera pose ``(R, p)``."""
        import cv2

        R = np.asarray(R_world_cam, np.float64)
        p = np.asarray(p_world_cam, np.float64)
        t, face, d = self.cast(R, p, self.rays)
        if self.supersample == 2:
            t2, face2, d2 = self.cast(R, p, self.rays_ss)
            img = self.shade(t2, face2, d2, p, self.rays_ss)
            img = img.reshape(self.height, 2, self.width, 2).mean(axis=(1, 3))
        else:
            img = self.shade(t, face, d, p, self.rays)
        if self.psf_sigma_px > 0:
            img = cv2.GaussianBlur(img, (0, 0), self.psf_sigma_px, borderType=cv2.BORDER_REFLECT)
        return RenderResult(img.astype(np.float32, copy=False), t.astype(np.float32, copy=False))
