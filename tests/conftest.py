"""Shared fixtures: seeded RNG, the optional real-data folder, small thermal-like images."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

# Hypothesis runs derandomized by default, so `make test` sees the same examples every run (seeded
# from each test's own source) and a failure prints the blob that reproduces it. No example database:
# nothing is replayed from earlier runs, and xdist workers share no state. HYPOTHESIS_PROFILE=dev gives
# the randomized search (with the database) for exploring locally. Per-test @settings still override
# max_examples etc.; this is loaded before any test module builds its settings, which inherit from it.
settings.register_profile("ci", derandomize=True, database=None, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

# ../shared/data/thermal beside the checkout (CI lays shared/ next to the clone).
_ROOT = Path(__file__).resolve().parents[1]
SHARED_THERMAL = Path(os.environ.get("TIDY_SHARED_THERMAL", _ROOT.parent / "shared" / "data" / "thermal"))
# Set by .ci/run: a test whose real data or committed artefact is missing fails instead of skipping,
# so a CI that lost ../shared cannot stay green.
REQUIRE_DATA = os.environ.get("TIDY_REQUIRE_DATA", "") not in ("", "0")


def missing_data(reason: str) -> None:
    """Skip the calling test for want of real data or a committed artefact, or fail under
    ``TIDY_REQUIRE_DATA=1``."""
    if REQUIRE_DATA:
        pytest.fail(f"{reason}; TIDY_REQUIRE_DATA is set, so the test must run (lay ../shared beside the "
                    "clone, or point TIDY_SHARED_THERMAL at its data/thermal)", pytrace=False)
    pytest.skip(reason)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


@pytest.fixture(scope="session")
def shared_thermal() -> Path:
    """The real-image folder; tests that take this fixture skip cleanly when it is absent."""
    if not SHARED_THERMAL.is_dir():
        missing_data(f"real thermal data not found at {SHARED_THERMAL}")
    return SHARED_THERMAL


@pytest.fixture(scope="session")
def real_clean_image(shared_thermal: Path) -> np.ndarray:
    """One real clean 8-bit thermal image (640x512 RoadScene frame) as uint8 [H, W]."""
    import cv2

    files = sorted((shared_thermal / "clean" / "roadscene").glob("*.png"))
    if not files:
        missing_data("no clean/roadscene images")
    img = cv2.imread(str(files[0]), cv2.IMREAD_UNCHANGED)
    if img.ndim == 3:
        img = img[..., 0]
    return img


def smooth_thermal_image(h: int = 256, w: int = 320, seed: int = 0) -> np.ndarray:
    """A synthetic, low-noise thermal-like uint8 image: smooth blobs plus a few warm edges."""
    r = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    img = 90 + 30 * np.sin(xx / 37.0) * np.cos(yy / 53.0)
    for _ in range(6):
        cy, cx, rad, amp = r.uniform(0, h), r.uniform(0, w), r.uniform(10, 50), r.uniform(-40, 60)
        img += amp * np.exp(-((yy - cy) ** 2 + (xx - cx) ** 2) / (2 * rad**2))
    img[h // 3 : h // 3 + 40, w // 4 : w // 4 + 60] += 50  # a warm box with sharp edges
    return np.clip(img, 0, 255).astype(np.uint8)


@pytest.fixture
def synthetic_image() -> np.ndarray:
    return smooth_thermal_image()


@pytest.fixture
def isolated_registry(tmp_path, monkeypatch):
    """The package registry alone: no user datasets.yaml, data and cache roots under ``tmp_path``."""
    from harness.datasets import clear_caches

    monkeypatch.setenv("TIDY_DATASETS", str(tmp_path / "no-user-file.yaml"))
    monkeypatch.setenv("TIDY_DATA", str(tmp_path / "data"))
    monkeypatch.setenv("TIDY_CACHE", str(tmp_path / "cache"))
    clear_caches()


# The longest test files run first, longest first (`--dist loadfile --no-loadscope-reorder` hands
# files to the xdist workers in this order): the default regression suite plainly and on the SSE4
# code paths, one on each worker, then the other downstream files, so the short files fill the
# cores at the end instead of one long file running alone there.
FIRST_FILES = ("test_regress_default.py", "test_regress_cross_cpu.py", "test_video_downstream.py", "test_regress.py",
               "test_vio.py", "test_shipped_weights.py", "test_regress_calibration.py", "test_sweep.py", "test_wheel.py")


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(FIRST_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: the rest keep their order
