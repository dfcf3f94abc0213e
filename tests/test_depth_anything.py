"""depth-anything: loads a tiny, randomly initialised Depth Anything checkpoint written here (no download),
and turns a missing or broken checkpoint folder into a one-line HarnessError.

``transformers`` is in the ``dev`` extra, so ``make test`` runs these; they skip only where it is not
installed (outside dev it is the optional ``depth-anything`` extra).
"""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.slow

transformers = pytest.importorskip("transformers", reason="optional extra: pip install .[depth-anything] (or .[dev])")


def _tiny_checkpoint(folder, kind: str):
    from transformers import DepthAnythingConfig, DepthAnythingForDepthEstimation, Dinov2Config, DPTImageProcessor

    import torch

    torch.manual_seed(0)
    backbone = Dinov2Config(hidden_size=32, num_hidden_layers=4, num_attention_heads=2, intermediate_size=64,
                            image_size=56, patch_size=14, out_features=["stage1", "stage2", "stage3", "stage4"],
                            reshape_hidden_states=False)  # fmt: skip
    cfg = DepthAnythingConfig(backbone_config=backbone, neck_hidden_sizes=[16, 16, 16, 16], fusion_hidden_size=16,
                              head_hidden_size=8, reassemble_hidden_size=32, patch_size=14,
                              depth_estimation_type=kind, max_depth=10)  # fmt: skip
    DepthAnythingForDepthEstimation(cfg).save_pretrained(folder)
    DPTImageProcessor(size={"height": 56, "width": 56}, keep_aspect_ratio=True, ensure_multiple_of=14,
                      image_mean=[0.485, 0.456, 0.406], image_std=[0.229, 0.224, 0.225]).save_pretrained(folder)  # fmt: skip
    return folder


@pytest.mark.parametrize("kind, metric", [("relative", False), ("metric", True)])
def test_depth_anything_from_a_local_folder(tmp_path, kind, metric, monkeypatch):
    from harness.depth.base import make_estimator

    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    ckpt = _tiny_checkpoint(tmp_path / kind, kind)
    est = make_estimator("depth-anything", {"checkpoint": str(ckpt)})
    assert est.is_metric is metric
    img = np.random.default_rng(0).integers(0, 255, (40, 60)).astype(np.uint8)
    depth = est.estimate(img, None, None, None)
    assert depth.shape == (40, 60) and depth.dtype == np.float32
    assert np.all(np.isfinite(depth)) and np.all(depth >= 0)
    # the override wins over the checkpoint's own type
    other = make_estimator("depth-anything", {"checkpoint": str(ckpt), "output": "inverse_depth"})
    assert not other.is_metric


def _load_error(checkpoint: str) -> str:
    from harness.depth.base import make_estimator
    from harness.errors import HarnessError

    with pytest.raises(HarnessError) as info:
        make_estimator("depth-anything", {"checkpoint": checkpoint})
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def test_depth_anything_missing_folder_is_a_one_line_error(tmp_path, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    missing = tmp_path / "no-such-checkpoint"
    msg = _load_error(str(missing))
    assert str(missing) in msg and "config.json" in msg


def test_depth_anything_folder_without_config_is_a_one_line_error(tmp_path, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    (tmp_path / "model.safetensors").write_bytes(b"")
    msg = _load_error(str(tmp_path))
    assert str(tmp_path) in msg and "config.json" in msg


@pytest.mark.parametrize("damage", ["garbage_config", "no_weights", "no_processor"])
def test_depth_anything_bad_checkpoint_is_a_one_line_error(tmp_path, damage, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    ckpt = tmp_path / damage
    if damage == "garbage_config":
        ckpt.mkdir()
        (ckpt / "config.json").write_text("{ this is not json")
    else:
        _tiny_checkpoint(ckpt, "relative")
        if damage == "no_weights":
            for f in ckpt.glob("*.safetensors"):
                f.unlink()
            for f in ckpt.glob("*.bin"):
                f.unlink()
        else:
            (ckpt / "preprocessor_config.json").unlink()
    msg = _load_error(str(ckpt))
    assert str(ckpt) in msg and "cannot load" in msg

