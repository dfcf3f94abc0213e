"""Training pairs: the fixed held-out split, pair shapes/dtypes, determinism, validation set."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from conftest import missing_data, smooth_thermal_image
from tidy.data import (
    BENCHMARK_PRESETS,
    PairedFolderDataset,
    ValidationSet,
    benchmark_pair,
    build_training_pairs,
    committed_split,
    is_held_out,
    list_images,
    split_files,
    tonemap_pair,
)
from tidy.errors import TidyError


@pytest.fixture(scope="module")
def clean_dir(tmp_path_factory) -> Path:
    """40 small synthetic 8-bit images, img_000.png .. img_039.png."""
    d = tmp_path_factory.mktemp("clean")
    for i in range(40):
        cv2.imwrite(str(d / f"img_{i:03d}.png"), smooth_thermal_image(72, 80, seed=i))
    return d


def test_split_rule_pinned():
    # Pinned examples of the sha1(name) % 10 rule: changing the rule would silently leak test images.
    assert is_held_out("FLIR_00288.png") and is_held_out("/any/folder/FLIR_00288.png")
    assert not is_held_out("FLIR_00006.png")
    names = [f"img_{i:03d}.png" for i in range(40)]
    held = [n for n in names if is_held_out(n)]
    assert held == ["img_002.png", "img_004.png", "img_006.png", "img_031.png", "img_037.png"]


def test_split_disjoint_complete_order_free(clean_dir):
    files = list_images([clean_dir])
    train, held = split_files(files)
    assert len(train) + len(held) == 40 and not set(train) & set(held)
    train_r, held_r = split_files(files[::-1])
    assert set(held_r) == set(held) and set(train_r) == set(train)


def test_training_never_loads_held_out(clean_dir):
    ds, desc = build_training_pairs([clean_dir], crop=32)
    held = {p.name for p in split_files(list_images([clean_dir]))[1]}
    loaded = {Path(n).name for n in ds.source.names}
    assert held and not held & loaded
    assert len(loaded) == desc["files_train"] == 40 - len(held)
    assert desc["files_held_out"] == len(held) and sorted(desc["held_out"]) == sorted(held)
    assert desc["rotations"] is False and "sha1" in desc["split_rule"]


@pytest.mark.parametrize("kind", ["raw16", "stripe8", "gaussian", "clean"])
def test_pairs_shapes_dtypes(clean_dir, kind):
    ds, _ = build_training_pairs([clean_dir], crop=48, noise_mix={kind: 1.0}, seed=3)
    for i in range(4):
        clean, noisy, k = ds.sample(i)
        assert k == kind and clean.shape == noisy.shape == (48, 48)
        assert clean.dtype == noisy.dtype == np.uint8
        diff = np.abs(clean.astype(int) - noisy.astype(int)).mean()
        assert (diff == 0) if kind == "clean" else (diff > 0.5)
        n_t, c_t = ds[i]
        assert n_t.shape == c_t.shape == (1, 48, 48) and n_t.dtype == c_t.dtype == torch.float32
        assert 0.0 <= float(n_t.min()) and float(n_t.max()) <= 1.0
    noisy_b, clean_b = ds.batch([0, 1, 2])
    assert noisy_b.shape == clean_b.shape == (3, 1, 48, 48)


def test_samples_deterministic_by_index(clean_dir):
    a, _ = build_training_pairs([clean_dir], crop=32, seed=5)
    b, _ = build_training_pairs([clean_dir], crop=32, seed=5)
    c, _ = build_training_pairs([clean_dir], crop=32, seed=6)
    for i in (0, 7, 123456789):
        assert all(torch.equal(x, y) for x, y in zip(a[i], b[i]))
    assert not torch.equal(a[0][0], a[1][0])
    assert not torch.equal(a[0][0], c[0][0])
    kinds = {a.sample(i)[2] for i in range(60)}
    assert kinds == {"raw16", "stripe8", "gaussian", "clean"}


def test_bad_noise_mix_and_small_images(clean_dir):
    with pytest.raises(TidyError, match="unknown noise kind"):
        build_training_pairs([clean_dir], crop=32, noise_mix={"poisson": 1.0})
    with pytest.raises(TidyError, match="paired"):
        build_training_pairs([clean_dir], crop=32, noise_mix={"paired": 1.0})
    with pytest.raises(TidyError, match="smaller than crop"):
        build_training_pairs([clean_dir], crop=128)
    with pytest.raises(TidyError, match="not found"):
        build_training_pairs([clean_dir / "nope"], crop=32)


def test_tonemap_pair_shared_mapping():
    rng = np.random.default_rng(0)
    clean = (3000 + 300 * rng.random((40, 50))).astype(np.uint16)
    # A pure global offset is invisible in one frame: with DC alignment the pair is identical.
    c8, n8 = tonemap_pair(clean, clean + 80)
    assert np.array_equal(c8, n8)
    # Without alignment the clean image is mapped with the noisy range and comes out darker.
    c8, n8 = tonemap_pair(clean, clean + 80, align_dc=False)
    assert c8.mean() < n8.mean() - 40
    # Same mapping for both: a noisy image with extra contrast keeps the clean one's mid-grey.
    noisy = (clean.astype(float) + rng.normal(0, 30, clean.shape)).clip(0, 65535).astype(np.uint16)
    c8, n8 = tonemap_pair(clean, noisy)
    assert n8.std() > c8.std()


def test_benchmark_presets_levels_and_determinism():
    img = np.full((64, 96), 128, np.uint8)
    clean, noisy = benchmark_pair(img, "gaussian15", "a.png")
    assert abs((noisy.astype(float) - clean).std() - 15.0) < 0.5
    assert np.array_equal(noisy, benchmark_pair(img, "gaussian15", "a.png")[1])
    assert not np.array_equal(noisy, benchmark_pair(img, "gaussian15", "b.png")[1])
    # stripes: most of the error is constant down each column
    clean, noisy = benchmark_pair(img, "stripes", "a.png")
    err = noisy.astype(float) - clean
    assert err.mean(axis=0).std() > 2.0 * err.mean(axis=1).std()
    with pytest.raises(TidyError, match="unknown benchmark preset"):
        benchmark_pair(img, "salt", "a.png")


def test_validation_set_deterministic(clean_dir):
    held = split_files(list_images([clean_dir]))[1]
    a = ValidationSet(held, crop=48)
    b = ValidationSet(held[::-1], crop=48)
    assert len(a) == len(held) * len(BENCHMARK_PRESETS)
    by_name = {(it.name, it.preset): it for it in b.items}
    for it in a.items:
        other = by_name[(it.name, it.preset)]
        assert it.noisy.shape == (48, 48) and it.noisy.dtype == np.uint8
        assert np.array_equal(it.noisy, other.noisy) and np.array_equal(it.clean, other.clean)
    full = ValidationSet(held[:1], presets=["gaussian15"])
    assert full.items[0].clean.shape == (72, 80)


def test_paired_folder_dataset(tmp_path):
    for sub in ("left_clean", "right_noisy"):
        (tmp_path / sub).mkdir()
    for i in range(3):
        c = smooth_thermal_image(60, 70, seed=i) // 2
        cv2.imwrite(str(tmp_path / "left_clean" / f"{i:06d}.png"), c)
        cv2.imwrite(str(tmp_path / "right_noisy" / f"{i:06d}.png"), c + 10)  # known, aligned "noise"
    cv2.imwrite(str(tmp_path / "left_clean" / "only_left.png"), c)
    ds = PairedFolderDataset(tmp_path, crop=32, seed=1)
    assert len(ds) == 3
    for i in range(3):
        noisy, clean = ds[i]
        assert noisy.shape == clean.shape == (1, 32, 32)
        # same window and flips for both: the difference is the constant offset everywhere
        assert torch.allclose(noisy - clean, torch.full_like(clean, 10 / 255), atol=1e-6)
    full = PairedFolderDataset(tmp_path)
    assert full[0][0].shape == (1, 60, 70)
    cv2.imwrite(str(tmp_path / "right_noisy" / "000001.png"), np.zeros((20, 20), np.uint8))
    with pytest.raises(TidyError, match="sizes differ"):
        full[1]
    with pytest.raises(TidyError, match="left_clean"):
        PairedFolderDataset(tmp_path / "left_clean")


def test_training_pairs_with_paired_folders(tmp_path, clean_dir):
    for sub in ("left_clean", "right_noisy"):
        (tmp_path / sub).mkdir()
    for i in range(12):
        c = smooth_thermal_image(48, 48, seed=i)
        cv2.imwrite(str(tmp_path / "left_clean" / f"img_{i:03d}.png"), c)
        cv2.imwrite(str(tmp_path / "right_noisy" / f"img_{i:03d}.png"), 255 - c)
    ds, desc = build_training_pairs([clean_dir], [tmp_path], crop=32, noise_mix={"paired": 1.0})
    assert desc["paired_train"] == 12 - sum(is_held_out(f"img_{i:03d}.png") for i in range(12)) == 9
    clean, noisy, kind = ds.sample(0)
    assert kind == "paired" and np.array_equal(noisy, 255 - clean)


def test_committed_split_matches_rule(shared_thermal):
    split = committed_split()
    assert split["rule"].startswith("held out iff int(sha1(file_name)")
    for folder, entry in split["folders"].items():
        d = shared_thermal / folder
        if not d.is_dir():
            missing_data(f"{d} absent")
        files = list_images([d])
        assert len(files) == entry["files_total"]
        assert [p.name for p in split_files(files)[1]] == entry["held_out"]
    assert len(split["folders"]["clean/roadscene"]["held_out"]) == 27
    assert len(split["folders"]["clean/infrared100"]["held_out"]) == 6


def test_synthetic_renders_as_raw16_sources(clean_dir):
    from tidy.data import render_synthetic_clean

    frames = render_synthetic_clean(2, ["room"], width=64, height=48)
    assert len(frames) == 2 and frames[0].dtype == np.uint16 and frames[0].shape == (48, 64)
    assert 1000 < frames[0].mean() < 20000  # plausible raw counts (indoor scene)
    from tidy.data import PairSource, TrainingPairs

    ds = TrainingPairs(PairSource(frames, ["s0", "s1"]), crop=32, noise_mix={"raw16": 1.0, "gaussian": 1.0})
    for i in range(6):
        clean, noisy, _ = ds.sample(i)
        assert clean.dtype == noisy.dtype == np.uint8 and clean.shape == (32, 32)
