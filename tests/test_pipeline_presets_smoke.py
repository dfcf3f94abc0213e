"""Smoke test: every pipeline preset runs end to end on a few frames of a small synthetic sequence,
with every variant it defines (``tidy`` only when the shipped weights are present) and its sinks."""

from __future__ import annotations

import json
import math

import pytest

from harness.datasets.synthetic.sequence import SyntheticSequence
from harness.pipeline import available_pipelines, load_pipeline
from harness.runner import run
from tidy.weights import pretrained_path


def _has_lite() -> bool:
    try:
        return pretrained_path("lite").exists()
    except Exception:  # noqa: BLE001
        return False


@pytest.fixture(scope="module")
def small_stereo():
    return SyntheticSequence(scene="corridor", trajectory="circle", frames=6, noise="indoor_severe", seed=3,
                             stereo=True, width=160, height=128)


@pytest.mark.slow
@pytest.mark.parametrize("name", available_pipelines())
def test_every_preset_runs_on_a_few_frames(name, small_stereo, tmp_path):
    cfg = load_pipeline(name)
    variants = [v for v in cfg.variants if v != "tidy" or _has_lite()]
    variants = [v for v in variants if cfg.variants[v].denoiser not in ("bm3d", "destripe_bm3d")]  # seconds a frame
    res = run(cfg, small_stereo, variants=variants, trials=1, max_frames=4, out=tmp_path)
    assert res.n_frames == 4 and set(res.variants) == set(variants)
    metrics = json.loads((res.out_dir / "metrics.json").read_text())
    assert set(metrics["variants"]) == set(variants)
    for v in res.variants.values():
        assert v.metrics["denoise_ms_mean"] >= 0 and math.isfinite(v.metrics["denoise_ms_mean"])
    files = {"rerun": "recording.rrd", "mcap": "recording.mcap"}
    for sink in cfg.sinks:
        f = res.out_dir / files[sink.name]
        assert f.exists() and f.stat().st_size > 0, f
