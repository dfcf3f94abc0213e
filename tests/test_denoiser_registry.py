"""The denoiser registry: built-in names, a plug-in found through the ``harness.denoisers`` entry
point (a throw-away ``*.dist-info`` on ``sys.path``, no edit to the registry) run as a pipeline
variant, and one-line errors naming the valid denoisers."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from harness.errors import HarnessError
from harness.pipeline import load_pipeline
from harness.stages import denoiser_registry as R
from tidy import classical

CALLS: list[tuple[int, int]] = []


def make_invert(offset: int = 0):
    """The plug-in's factory: ``255 - img + offset`` (clipped), counting the frames it sees."""

    def fn(img: np.ndarray) -> np.ndarray:
        CALLS.append(img.shape)
        return np.clip(255 - img.astype(np.int16) + offset, 0, 255).astype(np.uint8)

    return fn


@pytest.fixture
def invert_plugin(tmp_path, monkeypatch):
    """An installed distribution declaring ``invert = <this module>:make_invert``."""
    dist = tmp_path / "invert_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: invert-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[{R.ENTRY_POINT_GROUP}]\ninvert = {__name__}:make_invert\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    CALLS.clear()
    return "invert"


def test_builtins_are_tidys_classical_filters_and_the_harness_own():
    names = R.available_denoisers()
    assert list(R.classical_denoisers()) == list(classical.CLASSICAL)
    assert set(names) == set(classical.CLASSICAL) | {"tidy", "tidy_video", "fpn_video", "destripe_tidy", "add_noise", "oracle_clean"}
    assert names["wavelet"] == "tidy.classical:wavelet_bayes"


def test_a_classical_filter_is_tidys_function_with_its_params():
    img = (np.arange(64 * 48) % 251).astype(np.uint8).reshape(48, 64)
    assert np.array_equal(R.make_denoiser("median", {"ksize": 3})(img), classical.median(img, ksize=3))
    assert R.make_denoiser("none") is classical.none


def test_plugin_from_entry_point_runs_as_a_pipeline_variant(invert_plugin, tmp_path):
    from harness.datasets.synthetic.sequence import SyntheticSequence
    from harness.runner import run

    assert R.plugin_denoisers() == {"invert": f"{__name__}:make_invert"}
    img = np.array([[0, 10], [200, 255]], np.uint8)
    assert R.make_denoiser("invert", {"offset": 5})(img).tolist() == [[255, 250], [60, 5]]

    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump({
        "name": "plug", "variants_file": "variants.yaml", "drop_variants": ["nlm"],
        "variants": {"inv": {"denoiser": "invert", "params": {"offset": 0}}},
        "default_variants": ["none", "inv"], "trials": 1,
    }))
    cfg = load_pipeline(path)
    assert list(cfg.variants)[-1] == "inv" and "nlm" not in cfg.variants and "median" in cfg.variants
    seq = SyntheticSequence(scene="corridor", trajectory="circle", frames=3, noise="indoor_severe", seed=1,
                            width=64, height=48)
    CALLS.clear()
    res = run(cfg, seq, out=tmp_path / "runs", max_frames=3)
    assert set(res.variants) == {"none", "inv"}
    assert CALLS == [(48, 64)] * 3  # one instance, every frame through it


def test_plugins_cannot_shadow_builtins(tmp_path, monkeypatch):
    dist = tmp_path / "shadow-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: shadow\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[{R.ENTRY_POINT_GROUP}]\nmedian = {__name__}:make_invert\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert R.available_denoisers()["median"] == "tidy.classical:median"


def test_unknown_denoiser_in_a_variant_is_one_line_listing_valid_names(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump({"name": "x", "variants": {"a": {"denoiser": "medain"}}, "default_variants": ["a"]}))
    with pytest.raises(HarnessError) as exc:
        load_pipeline(path)
    msg = str(exc.value)
    assert "\n" not in msg
    assert "variant 'a': unknown denoiser 'medain'; valid denoisers: " in msg
    assert all(n in msg for n in ("median", "destripe", "tidy_video", "oracle_clean"))


def test_bad_parameters_fail_when_the_denoiser_is_made():
    with pytest.raises(HarnessError, match=r"denoiser 'median': bad parameters .*'k'"):
        R.make_denoiser("median", {"k": 3})
    with pytest.raises(HarnessError, match=r"denoiser 'add_noise': bad parameters"):
        R.make_denoiser("add_noise", {"sigmaa": 1.0})


def test_variants_file_errors_name_the_problem(tmp_path):
    def load(d):
        p = tmp_path / "p.yaml"
        p.write_text(yaml.safe_dump({"name": "x", "default_variants": ["none"], **d}))
        return load_pipeline(p)

    with pytest.raises(HarnessError, match=r"drop_variants names 'nlmm', not in variants.yaml; its variants: none"):
        load({"variants_file": "variants.yaml", "drop_variants": ["nlmm"]})
    with pytest.raises(HarnessError, match=r"variants_file 'nope.yaml' not found"):
        load({"variants_file": "nope.yaml"})
    with pytest.raises(HarnessError, match=r"drop_variants without a variants_file"):
        load({"variants": {"none": {"denoiser": "none"}}, "drop_variants": ["nlm"]})
    with pytest.raises(HarnessError, match=r"unknown pipeline 'variants'"):
        load_pipeline("variants")


def test_presets_share_one_variant_set():
    tio, depth = load_pipeline("tio"), load_pipeline("depth")
    assert list(tio.variants) == ["none", "tidy", "tidy_raw", "tidy_lines32", "tidy_video", "fpn_video", "tidy_video_hp",
                                  "fpn_video_hp", "tidy_v1", "tidy_video_v1", "destripe_tidy", "median",
                                  "bilateral", "gaussian", "nlm", "destripe", "bm3d", "destripe_bm3d", "clean", "worse"]
    assert list(depth.variants) == [v for v in tio.variants if v != "nlm"]
    assert all(depth.variants[k] == tio.variants[k] for k in depth.variants)
    assert tio.variants["tidy"].params == {"model": "lite2", "backend": "onnx", "spin": False}
