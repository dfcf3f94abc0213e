"""The validation set: per held-out file and benchmark preset, one fixed (clean, noisy) pair.

The pairs come from :func:`tidy.data.benchmark.benchmark_pair` with the file name as seed, so the
set is identical across runs, machines and orders of files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from tidy.data.benchmark import BENCHMARK_PRESETS, VALIDATION_PRESETS, benchmark_pair
from tidy.data.eight_bit import tonemap_pair
from tidy.data.files import load_image
from tidy.errors import TidyError


@dataclass
class ValidationItem:
    name: str
    preset: str
    clean: np.ndarray
    """uint8 [H, W]"""
    noisy: np.ndarray
    """uint8 [H, W]"""


class ValidationSet:
    """Deterministic validation images: per held-out file and benchmark preset, one fixed pair.

    ``crop``: centre crop side (None = full image); ``max_files``: evenly spaced subset of the
    held-out files (None = all). Items are ordered by preset, then file.
    """

    def __init__(self, files: Sequence[str | Path], presets: Sequence[str] = BENCHMARK_PRESETS,
                 crop: int | None = None, max_files: int | None = None) -> None:
        files = [Path(f) for f in files]
        if max_files is not None and len(files) > max_files:
            idx = np.linspace(0, len(files) - 1, max_files).round().astype(int)
            files = [files[i] for i in idx]
        bad = [p for p in presets if p not in VALIDATION_PRESETS]
        if bad:
            raise TidyError(f"tidy/data/validation.py: unknown validation preset(s) {bad}; "
                            f"choose from {list(VALIDATION_PRESETS)}")
        self.files, self.presets, self.crop = files, list(presets), crop
        self.items: list[ValidationItem] = []
        images: list[np.ndarray] = []
        self.images = images
        """The (centre-cropped) clean images, in file order, as the presets saw them."""
        for f in files:
            img = load_image(f)
            if img.dtype != np.uint8:
                img = tonemap_pair(img, img, source="clean")[0]
            if crop:
                h, w = img.shape
                c = min(crop, h, w)
                y0, x0 = (h - c) // 2, (w - c) // 2
                img = img[y0 : y0 + c, x0 : x0 + c]
            images.append(np.ascontiguousarray(img))
        for preset in self.presets:
            for f, img in zip(files, images):
                clean, noisy = benchmark_pair(img, preset, f.name)
                self.items.append(ValidationItem(f.name, preset, clean, noisy))

    def __len__(self) -> int:
        return len(self.items)

    def describe(self) -> dict:
        return {"files": [f.name for f in self.files], "presets": self.presets, "crop": self.crop,
                "items": len(self.items)}
