"""Monocular adapters (ONNX, TorchScript) with tiny models exported here, Depth Anything's guards, the registry."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pytest
import torch

from harness.depth.base import DepthEstimator, available_estimators, get_estimator_class, make_estimator
from harness.depth.mono_io import MonoIOConfig, input_size, postprocess, preprocess
import harness.plugins
from harness.errors import HarnessError


class InverseOfInput(torch.nn.Module):
    """y = k * mean_c(x): read as inverse depth, depth = 1 / (k * x)."""

    def __init__(self, k: float = 2.0) -> None:
        super().__init__()
        self.k = k

    def forward(self, x):
        return self.k * x.mean(dim=1, keepdim=True)


@pytest.fixture
def image(rng):
    return rng.integers(30, 250, size=(24, 40), dtype=np.uint8)


def _export_onnx(module, path, channels=1, h=16, w=32):
    x = torch.rand(1, channels, h, w)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(module, (x,), str(path), input_names=["image"], output_names=["inv_depth"],
                          dynamic_axes={"image": {2: "h", 3: "w"}, "inv_depth": {2: "h", 3: "w"}},
                          opset_version=17, dynamo=False)  # fmt: skip
    return path


def _save_torchscript(module, path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.jit.save(torch.jit.trace(module, torch.rand(1, 1, 8, 8)), str(path))
    return path


def test_onnx_adapter_inverse_depth(tmp_path, image):
    path = _export_onnx(InverseOfInput(2.0), tmp_path / "inv.onnx")
    est = make_estimator("onnx-mono", {"path": str(path), "output": "inverse_depth"})
    depth = est.estimate(image, None, None, None)
    assert depth.shape == image.shape and depth.dtype == np.float32
    np.testing.assert_allclose(depth, 1.0 / (2.0 * image / 255.0), rtol=1e-5)
    assert not est.is_metric and not est.needs_stereo


def test_onnx_adapter_resize_channels_and_depth_output(tmp_path):
    path = _export_onnx(InverseOfInput(0.5), tmp_path / "inv3.onnx", channels=3)
    img = np.full((30, 50), 102, np.uint8)
    est = make_estimator("onnx-mono", {"path": str(path), "channels": 3, "input_width": 32, "input_height": 16,
                                       "output": "depth", "output_scale": 10.0, "is_metric": True})  # fmt: skip
    depth = est.estimate(img, None, None, None)
    assert depth.shape == (30, 50)  # resized back to the frame
    np.testing.assert_allclose(depth, 10.0 * 0.5 * 102 / 255.0, rtol=1e-5)
    assert est.is_metric


def test_onnx_adapter_errors(tmp_path, image):
    with pytest.raises(HarnessError, match="give the model file"):
        make_estimator("onnx-mono", {})
    with pytest.raises(HarnessError, match="no such ONNX model file"):
        make_estimator("onnx-mono", {"path": str(tmp_path / "missing.onnx")})
    (tmp_path / "junk.onnx").write_bytes(b"not a model")
    with pytest.raises(HarnessError, match="onnxruntime cannot load the model"):
        make_estimator("onnx-mono", {"path": str(tmp_path / "junk.onnx")})
    path = _export_onnx(InverseOfInput(), tmp_path / "inv.onnx", channels=1)
    est = make_estimator("onnx-mono", {"path": str(path), "channels": 3})  # model wants 1 channel
    with pytest.raises(HarnessError, match="inference failed on input \\[1, 3, 24, 40\\]"):
        est.estimate(image, None, None, None)


def test_torchscript_adapter(tmp_path, image):
    path = _save_torchscript(InverseOfInput(4.0), tmp_path / "inv.pt")
    est = make_estimator("torchscript-mono", {"path": str(path), "output": "disparity", "output_scale": 2.0})
    depth = est.estimate(image, None, None, None)
    np.testing.assert_allclose(depth, 2.0 / (4.0 * image / 255.0), rtol=1e-5)
    with pytest.raises(HarnessError, match="no such TorchScript file"):
        make_estimator("torchscript-mono", {"path": str(tmp_path / "nope.pt")})
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(HarnessError, match="cannot load as TorchScript"):
        make_estimator("torchscript-mono", {"path": str(tmp_path / "junk.pt")})


def test_io_conventions(image):
    cfg = MonoIOConfig(channels=3, mean=[0.5, 0.5, 0.5], std=[0.25], layout="nhwc", size_multiple=16)
    assert input_size(cfg, 24, 40) == (16, 32)
    x = preprocess(np.full((24, 40), 255, np.uint8), cfg)
    assert x.shape == (1, 16, 32, 3) and np.allclose(x, 2.0)
    # inverse depth: non-positive output is invalid (0), never inf
    d = postprocess(np.array([[[[0.5, 0.0], [-1.0, 2.0]]]]), MonoIOConfig(), 2, 2)
    np.testing.assert_array_equal(d, [[2.0, 0.0], [0.0, 0.5]])
    with pytest.raises(HarnessError, match="expected one depth map"):
        postprocess(np.zeros((1, 2, 4, 4)), MonoIOConfig(), 4, 4)
    with pytest.raises(ValueError, match="channels must be 1 or 3"):
        MonoIOConfig(channels=2)
    with pytest.raises(ValueError, match="mean needs 1 or 3 values"):
        MonoIOConfig(channels=3, mean=[0.1, 0.2])


def test_depth_anything_needs_transformers_and_a_local_checkpoint(tmp_path, monkeypatch):
    import importlib.util

    from harness.depth import depth_anything

    real = importlib.util.find_spec
    monkeypatch.setattr(depth_anything.importlib.util, "find_spec",
                        lambda name, *a: None if name == "transformers" else real(name, *a))  # fmt: skip
    with pytest.raises(HarnessError, match="needs the 'transformers' package"):
        make_estimator("depth-anything", {"checkpoint": str(tmp_path)})
    monkeypatch.setattr(depth_anything, "_require_transformers", lambda: None)  # pretend it is installed
    with pytest.raises(HarnessError, match="give a local checkpoint folder"):
        make_estimator("depth-anything", {})
    with pytest.raises(HarnessError, match="no config.json\\); nothing is downloaded"):
        make_estimator("depth-anything", {"checkpoint": str(tmp_path / "LiheYoung/depth-anything-small-hf")})


# --- registry ---------------------------------------------------------------------------------


@dataclass
class ToyConfig:
    value: float = 3.0


class ToyEstimator(DepthEstimator):
    name = "toy-depth"
    Config = ToyConfig

    def estimate(self, left, right, camera, stereo):
        return np.full(left.shape, self.config.value, np.float32)


class NotAnEstimator:
    pass


def test_builtins_listed():
    assert {"stereo-sgbm", "onnx-mono", "torchscript-mono", "depth-anything"} <= set(available_estimators())


def test_entry_point_estimator_is_found(monkeypatch, image):
    class EP:
        def __init__(self, name, value):
            self.name, self.value = name, value

    eps = [EP("toy-depth", f"{__name__}:ToyEstimator"), EP("stereo-sgbm", f"{__name__}:ToyEstimator"),
           EP("broken", f"{__name__}:NotAnEstimator")]  # fmt: skip
    monkeypatch.setattr(harness.plugins, "entry_points", lambda group: eps if group == "harness.depth" else [])
    assert get_estimator_class("toy-depth") is ToyEstimator
    est = make_estimator("toy-depth", {"value": 7.0})
    assert est.estimate(image, None, None, None)[0, 0] == 7.0 and not est.is_metric
    # plug-ins cannot shadow built-ins
    assert get_estimator_class("stereo-sgbm").__name__ == "StereoSGBM"
    with pytest.raises(HarnessError, match="is not a harness.depth.base.DepthEstimator"):
        get_estimator_class("broken")
    with pytest.raises(HarnessError, match="unknown depth estimator 'nosuch'; valid depth estimators: .*toy-depth"):
        get_estimator_class("nosuch")
