"""One synthetic world: a painted scene, a camera path through it and a pinhole camera.

``SimWorld("corridor", "circle").render_clean(*world.pose(t_s))`` gives the noise-free raw uint16
frame (and its z-depth) the camera sees ``t_s`` seconds into the path; ``clean_frames`` gives a
spread of them for training. Noise, timestamps, IMU and file formats belong to the caller
(``harness.datasets.synthetic`` streams frames; ``tidy.data`` makes training pairs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tidy.errors import TidyError
from tidy.sim.render import Renderer
from tidy.sim.scene import SCENES, Scene, build_scene
from tidy.sim.trajectories import TRAJECTORIES, CameraPath, make_path

# Milder than the OdomBeyondVision calibration (k1 -0.448, k2 0.280, k3 -0.106): that polynomial
# folds over (stops increasing with radius) before the corners of a 640x512 image with fx 418, so
# it cannot be inverted there. This one is strongly barrel (corners pulled in by ~25 %) and
# monotonic over the whole frame.
OBV_LIKE_DISTORTION = np.array([-0.30, 0.10, 0.0, 0.0, -0.01])


def pinhole_K(width: int = 640, height: int = 512) -> np.ndarray:
    """Intrinsics [3, 3] of the synthetic camera: fx = fy = 420 at 640x512, principal point at
    (320, 256), all scaled with the width (square pixels)."""
    s = width / 640.0
    return np.array([[420.0 * s, 0.0, 320.0 * s], [0.0, 420.0 * s, height / 2.0], [0.0, 0.0, 1.0]])


def frame_times_s(frames: int, fps: float) -> np.ndarray:
    """Path time [N] in seconds of frame ``i`` at ``fps``, rounded to whole nanoseconds (the
    camera clock of a recorded stream), so every reader of the world sees the same instants."""
    return np.round(np.arange(frames, dtype=np.float64) * 1e9 / fps).astype(np.int64).astype(np.float64) * 1e-9


@dataclass(frozen=True)
class WorldConfig:
    """A scene, a path and a camera (all plain values, so it can be saved)."""

    scene: str = "corridor"
    """Scene name: corridor, atrium or room."""
    trajectory: str = "circle"
    """Camera path: circle, linear, eight or static."""
    seed: int = 0
    """Seeds the scene's textures."""
    width: int = 640
    """Image width (pixels); intrinsics scale with it."""
    height: int = 512
    """Image height (pixels)."""
    distortion: bool = False
    """Render through :data:`OBV_LIKE_DISTORTION`."""
    speed_mps: float = 0.75
    """Mean walking speed (m/s)."""
    supersample: int = 1
    """1, or 2 for 2x2 anti-aliasing (four rays a pixel)."""
    psf_sigma_px: float = 0.5
    """Optical blur (Gaussian sigma, pixels)."""

    def __post_init__(self) -> None:
        if self.scene not in SCENES:
            raise TidyError(f"synthetic: unknown scene {self.scene!r}; choose one of {list(SCENES)}")
        if self.trajectory not in TRAJECTORIES:
            raise TidyError(f"synthetic: unknown trajectory {self.trajectory!r}; choose one of {list(TRAJECTORIES)}")
        if self.width < 8 or self.height < 8:
            raise TidyError(f"synthetic: image size {self.width}x{self.height} is too small")


class SimWorld:
    """A :class:`WorldConfig` made concrete: ``scene``, ``path``, ``K``, ``dist`` and a lazy renderer."""

    def __init__(self, config: WorldConfig | None = None, **kw) -> None:
        self.config = c = config if config is not None else WorldConfig(**kw)
        self.K = pinhole_K(c.width, c.height)
        self.dist = OBV_LIKE_DISTORTION.copy() if c.distortion else np.zeros(5)
        self.scene: Scene = build_scene(c.scene, c.seed)
        self.path: CameraPath = make_path(c.trajectory, self.scene.region, speed=c.speed_mps)
        self._renderer: Renderer | None = None

    @property
    def renderer(self) -> Renderer:
        if self._renderer is None:
            c = self.config
            self._renderer = Renderer(self.scene, self.K, c.width, c.height,
                                      dist=self.dist if c.distortion else None,
                                      supersample=c.supersample, psf_sigma_px=c.psf_sigma_px)  # fmt: skip
        return self._renderer

    def poses(self, t_s) -> tuple[np.ndarray, np.ndarray]:
        """``R_world_cam`` [N, 3, 3] and camera position [N, 3] at path times ``t_s`` [N] (s)."""
        s = self.path.state(np.asarray(t_s, dtype=np.float64))
        return s.R, s.p

    def render_clean(self, R: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clean raw uint16 [H, W] and z-depth float32 [H, W] (m) for camera pose ``(R_world_cam, p)``."""
        from tidy.radiometry import celsius_to_raw

        res = self.renderer.render(R, p)
        raw = np.clip(np.rint(celsius_to_raw(res.celsius)), 0, 65535).astype(np.uint16)
        return raw, res.depth

    def clean_frames(self, count: int, fps: float = 30.0, every: int = 10) -> list[np.ndarray]:
        """``count`` clean raw uint16 frames: frames 0, every, 2 every, ... of the path at ``fps``."""
        if count < 0 or every < 1 or fps <= 0:
            raise TidyError(f"synthetic: need count >= 0, every >= 1, fps > 0; got {count}, {every}, {fps}")
        out = []
        for t in frame_times_s(count * every, fps)[::every]:
            R, p = (a[0] for a in self.poses(np.array([t])))  # one pose at a time, as a stream reads them
            out.append(self.render_clean(R, p)[0])
        return out
