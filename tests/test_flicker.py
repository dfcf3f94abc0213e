"""The flicker metric (harness.eval.temporal): its definition on arrays, through the runner in the tio
and depth pipelines (tables, metrics.json), the recording sinks' per-frame stats and the regress rules."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from conftest import missing_data

from harness.core.run_types import FrameData
from harness.core.sequence import Frame
from harness.datasets.synthetic.sequence import SyntheticSequence
from harness.errors import HarnessError
from harness.eval.temporal import FlickerAccumulator
from harness.pipeline import VariantSpec, load_pipeline
from harness.regress import DEFAULT_TOLERANCES, SuiteResult, compare, compare_row, load_baseline
from harness.regress.suite import load_suite
from harness.runner import run
from harness.sinks.frame_stats import VariantLogState
from harness.core.run_table import DEPTH_COLUMNS, TIO_COLUMNS

SIGMA = 4.0
N_FRAMES = 6


def cells(line: str) -> list[str]:
    """A table line's cells (columns are two or more spaces apart; titles hold single spaces)."""
    return re.split(r"\s{2,}", line.strip())


def expected_noise_flicker(sigma: float) -> float:
    """E|X| for X = n_t - n_(t-1) ~ N(0, 2 sigma^2): sqrt(2) sigma sqrt(2 / pi) = 2 sigma / sqrt(pi)."""
    return math.sqrt(2.0) * sigma * math.sqrt(2.0 / math.pi)


# --------------------------------------------------------------------------- the accumulator

def test_independent_noise_matches_the_analytic_value():
    rng = np.random.default_rng(0)
    clean = np.full((256, 256), 128, np.uint8)  # far from 0 and 255: no clipping
    acc = FlickerAccumulator()
    vals = []
    for _ in range(8):
        out = np.clip(np.rint(clean + rng.normal(0.0, 10.0, clean.shape)), 0, 255).astype(np.uint8)
        vals.append(acc.update(out, clean))
    assert math.isnan(vals[0]) and acc.n == 7
    # 8-bit rounding adds a variance of 2/12 to the difference's 2 sigma^2: 0.04 % here
    assert acc.result() == pytest.approx(expected_noise_flicker(10.0), rel=0.01)
    assert acc.result() == pytest.approx(np.mean(vals[1:]))
    assert acc.last == vals[-1]


def test_static_pattern_and_oracle_give_zero():
    rng = np.random.default_rng(1)
    pattern = rng.integers(-20, 21, (64, 80))
    acc, oracle = FlickerAccumulator(), FlickerAccumulator()
    for t in range(5):
        clean = (60 + rng.integers(0, 100, (64, 80))).astype(np.uint8)  # the scene changes every frame
        acc.update((clean + pattern).astype(np.uint8), clean)
        oracle.update(clean, clean)
    assert acc.result() == 0.0 and acc.n == 4
    assert oracle.result() == 0.0


def test_no_clean_frames_gives_nan_and_a_gap_breaks_the_chain():
    img = np.zeros((8, 8), np.uint8)
    acc = FlickerAccumulator()
    assert math.isnan(acc.update(img, None)) and math.isnan(acc.update(img, None))
    assert math.isnan(acc.result()) and acc.n == 0
    acc.update(img, img)
    assert acc.update(img + 2, img) == 2.0
    assert math.isnan(acc.update(img, None))
    assert math.isnan(acc.update(img + 9, img))  # no predecessor after a frame without a clean image
    assert acc.update(img + 9, img) == 0.0
    assert acc.result() == 1.0
    with pytest.raises(ValueError, match="flicker"):
        acc.update(img, np.zeros((4, 4), np.uint8))


def test_variant_log_state_flicker_per_frame():
    st = VariantLogState()
    clean = np.full((8, 8), 100, np.uint8)
    frame = Frame(index=0, t_ns=0, image=clean)
    got = [st.update(None, FrameData(frame=frame, input8=clean, image8=clean + k, clean8=clean), metrics=False)
           for k in (0, 3, 3, 1)]  # fmt: skip
    assert [g.flicker for g in got] == [None, 3.0, 0.0, 2.0]
    assert [g.as_dict()["flicker"] for g in got] == [None, 3.0, 0.0, 2.0]
    none = VariantLogState().update(None, FrameData(frame=frame, input8=clean, image8=clean), metrics=False)
    assert none.flicker is None and none.as_dict()["flicker"] is None


# --------------------------------------------------------------------------- through the runner

@pytest.fixture(scope="module")
def clean_camera():
    """noise "clean": the input is the clean frame, so ``none`` reproduces it exactly."""
    return SyntheticSequence(scene="corridor", trajectory="circle", frames=N_FRAMES, width=160, height=128,
                             noise="clean")  # fmt: skip


def _tio_with_test_variants():
    cfg = load_pipeline("tio")
    cfg.variants["noisy"] = VariantSpec(denoiser="add_noise", params={"sigma": SIGMA, "stripe_sigma": 0.0, "seed": 3})
    cfg.variants["stripes"] = VariantSpec(denoiser="add_noise", params={"sigma": 0.0, "stripe_sigma": SIGMA, "seed": 3})
    return cfg


def test_tio_flicker_of_noise_pattern_and_oracle(clean_camera, tmp_path):
    res = run(_tio_with_test_variants(), clean_camera, variants=["none", "noisy", "stripes", "clean"], trials=1,
              out=tmp_path, sinks=False)  # fmt: skip
    m = {k: v.metrics["flicker"] for k, v in res.variants.items()}
    # fresh noise every frame: E|N(0, 2 sigma^2)| (a few pixels near 0/255 clip: a little less)
    assert m["noisy"] == pytest.approx(expected_noise_flicker(SIGMA), rel=0.03)
    # a constant added pattern: 0 up to the few pixels where clipping makes it depend on the scene
    assert m["stripes"] < 0.05
    assert m["none"] == 0.0 and m["clean"] == 0.0
    for v in res.variants.values():
        series = v.artifacts["flicker_per_frame"]
        assert len(series) == N_FRAMES and math.isnan(series[0])
        assert np.nanmean(series) == pytest.approx(v.metrics["flicker"])
    saved = json.loads((res.out_dir / "metrics.json").read_text())
    assert saved["variants"]["noisy"]["flicker"] == pytest.approx(m["noisy"])
    header = cells(res.table().splitlines()[1])
    assert "flicker" in header and header.index("flicker") == header.index("static") + 1
    assert [c[0] for c in TIO_COLUMNS][-2:] == ["flicker", "denoise_ms_mean"]


def test_oracle_is_zero_and_the_noisy_input_flickers(tmp_path):
    seq = SyntheticSequence(scene="corridor", trajectory="circle", frames=4, width=160, height=128,
                            noise="indoor_severe")  # fmt: skip
    res = run("tio", seq, variants=["none", "clean"], trials=1, sinks=False)
    assert res.variants["clean"].metrics["flicker"] == 0.0
    assert res.variants["none"].metrics["flicker"] > 1.0  # the camera's temporal noise


class NoCleanSequence(SyntheticSequence):
    """A synthetic sequence that hides its clean frames, as a real recording has none."""

    def frames(self, max_frames=None):
        for f in super().frames(max_frames):
            f.clean = None
            f.clean_right = None
            yield f


def test_without_clean_frames_there_is_no_flicker(tmp_path):
    seq = NoCleanSequence(scene="corridor", trajectory="circle", frames=3, width=160, height=128)
    res = run("tio", seq, variants=["none"], trials=1, out=tmp_path, sinks=False)
    assert math.isnan(res.variants["none"].metrics["flicker"])
    assert np.isnan(res.variants["none"].artifacts["flicker_per_frame"]).all()
    lines = res.table().splitlines()
    col = cells(lines[1]).index("flicker")
    assert cells(lines[3])[col] == "-"
    assert json.loads((res.out_dir / "metrics.json").read_text())["variants"]["none"]["flicker"] is None
    with pytest.raises(HarnessError, match="oracle_clean needs clean frames"):
        run("tio", seq, variants=["clean"], trials=1, sinks=False)


def test_depth_flicker_on_every_frame(tmp_path):
    seq = SyntheticSequence(frames=4, stereo=True, width=160, height=128, seed=0)
    res = run("depth", seq, variants=["none", "clean"], trials=1, out=tmp_path, sinks=False)
    for v in res.variants.values():
        assert v.metrics["depth_frames"] == 1  # every_n = 5 ...
        assert len(v.artifacts["flicker_per_frame"]) == 4  # ... but the flicker sees every frame
    assert res.variants["clean"].metrics["flicker"] == 0.0
    assert res.variants["none"].metrics["flicker"] > 1.0
    header = cells(res.table().splitlines()[1])
    assert "flicker" in header and header.index("flicker") == header.index("density") + 1
    keys = [c[0] for c in DEPTH_COLUMNS]
    assert keys.index("flicker") == keys.index("depth_ms") - 1


# --------------------------------------------------------------------------- regress

def test_a_metric_missing_from_the_baseline_is_new_not_a_regression():
    tol = dict(DEFAULT_TOLERANCES)
    assert tol["flicker"].better == "lower"
    old = {"failed": False, "ate_rmse": 0.1, "static_ratio": 0.05}
    r = compare_row("tio/s/v", old, dict(old, flicker=3.2), tol)
    assert r.status == "ok"
    assert [(d.metric, d.status) for d in r.diffs if d.metric == "flicker"] == [("flicker", "new")]
    # no clean frames on either side (a recorded sequence): nothing to compare, fine
    assert compare_row("k", dict(old, flicker=None), dict(old, flicker=None), tol).status == "ok"
    # once recorded, it is compared like the others
    assert compare_row("k", dict(old, flicker=1.0), dict(old, flicker=1.15), tol).status == "ok"
    assert compare_row("k", dict(old, flicker=1.0), dict(old, flicker=1.25), tol).status == "regressed"


def test_a_baseline_written_before_flicker_still_passes():
    """A baseline without the flicker metric (the committed one with its flicker removed)."""
    path = load_suite("default").baseline_path()
    if not path.exists():
        missing_data("no committed baseline")
    base = load_baseline(path)
    base["rows"] = {k: {m: x for m, x in v.items() if m != "flicker"} for k, v in base["rows"].items()}
    rows = {k: dict(v, flicker=1.0) for k, v in base["rows"].items()}
    report = compare(SuiteResult(suite=base.get("suite") or "default", rows=rows), base, dict(DEFAULT_TOLERANCES))
    assert report.ok, report.regression_lines()
    flick = [d for r in report.rows for d in r.diffs if d.metric == "flicker"]
    assert flick and all(d.status == "new" for d in flick if "flicker" not in base["rows"][d.row])
