"""What a depth estimator is, and where estimators are found (built-ins plus the ``harness.depth`` group).

An estimator turns one 8-bit thermal frame (and, for stereo, the rectified right frame denoised the
same way) into a depth map::

    est = make_estimator("stereo-sgbm", {"min_depth": 1.0})
    depth = est.estimate(left_u8, right_u8, camera, stereo)   # float32 [H, W], 0 = invalid

``is_metric`` says whether the numbers are metres (stereo, metric monocular models) or relative
depth known only up to scale (most monocular models), which evaluation median-scales.

A third party adds one by declaring, in its own package::

    [project.entry-points."harness.depth"]
    my-depth = "my_pkg.depth:MyEstimator"

where ``MyEstimator`` subclasses :class:`DepthEstimator` and has a ``Config`` dataclass (its YAML
``params`` are validated against it). Built-ins are listed by import path, so nothing heavy (cv2,
onnxruntime, torch, transformers) loads until an estimator is made.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from harness.core.sequence import CameraModel, StereoExtrinsics
from harness.errors import HarnessError
from harness.plugins import load_registered, registered

ENTRY_POINT_GROUP = "harness.depth"

BUILTIN_ESTIMATORS: dict[str, str] = {
    "stereo-sgbm": "harness.depth.stereo_sgbm:StereoSGBM",
    "onnx-mono": "harness.depth.onnx_mono:OnnxMonoDepth",
    "torchscript-mono": "harness.depth.torchscript_mono:TorchScriptMonoDepth",
    "depth-anything": "harness.depth.depth_anything:DepthAnything",
}


@dataclass
class NoConfig:
    """For estimators without parameters."""


class DepthEstimator(abc.ABC):
    """One depth estimator: ``estimate(left, right, camera, stereo) -> depth`` (see the module docstring)."""

    name: ClassVar[str]
    Config: ClassVar[type] = NoConfig
    needs_stereo: ClassVar[bool] = False
    """True when ``estimate`` needs the right image and the stereo extrinsics."""

    def __init__(self, config: Any) -> None:
        self.config = config

    @property
    def is_metric(self) -> bool:
        """Whether the output is in metres (else relative depth: evaluation median-scales it)."""
        return bool(getattr(self.config, "is_metric", self.needs_stereo))

    @abc.abstractmethod
    def estimate(self, left: np.ndarray, right: np.ndarray | None, camera: CameraModel,
                 stereo: StereoExtrinsics | None) -> np.ndarray:
        """``left`` (and ``right``) uint8 [H, W] -> depth float32 [H, W]; ``0`` or ``nan`` where invalid."""


def check_image(img: np.ndarray, what: str) -> np.ndarray:
    """An 8-bit single-channel frame [H, W] or a HarnessError naming the shape it got."""
    img = np.asarray(img)
    if img.ndim != 2 or img.dtype != np.uint8:
        raise HarnessError(f"{what}: expected a uint8 [H, W] image, got {img.dtype} {list(img.shape)}")
    return img


def available_estimators() -> dict[str, str]:
    """Name -> ``module:attr`` for built-ins and installed plug-ins (plug-ins cannot shadow built-ins)."""
    return registered(BUILTIN_ESTIMATORS, ENTRY_POINT_GROUP)


def get_estimator_class(name: str, where: str = "depth") -> type[DepthEstimator]:
    known = available_estimators()
    cls = load_registered(known, name, "depth estimator", where)
    if not (isinstance(cls, type) and issubclass(cls, DepthEstimator)):
        raise HarnessError(f"{where}: {known[name]} is not a harness.depth.base.DepthEstimator")
    return cls


def make_estimator(name: str, params: dict[str, Any] | None = None, where: str = "depth") -> DepthEstimator:
    """Build estimator ``name`` with ``params`` validated against its ``Config``."""
    from harness.config import from_dict

    cls = get_estimator_class(name, where)
    cfg = from_dict(cls.Config, params or {}, f"{where}: estimator {name!r} params")
    return cls(cfg)
