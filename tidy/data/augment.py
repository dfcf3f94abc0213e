"""Augmentation of a training crop: a random window and random flips.

Flips are applied to the clean crop before the noise, so stripes stay column-oriented. No
90-degree rotations: readout stripes of real microbolometers run along columns (with weaker row
stripes); rotating would turn them into strong row stripes, a pattern real sensors rarely show,
and dilute the training signal.
"""

from __future__ import annotations

import numpy as np

from tidy.errors import TidyError


def random_crop_box(h: int, w: int, crop: int, rng: np.random.Generator) -> tuple[int, int]:
    """Top-left corner of a random ``crop`` x ``crop`` window inside ``h`` x ``w``."""
    if h < crop or w < crop:
        raise TidyError(f"tidy/data/augment.py: image {h}x{w} is smaller than the crop {crop}")
    return int(rng.integers(0, h - crop + 1)), int(rng.integers(0, w - crop + 1))


def random_flips(rng: np.random.Generator, flips: bool) -> tuple[bool, bool]:
    """(flip up-down, flip left-right), each with p = 0.5 when ``flips``."""
    if not flips:
        return False, False
    return bool(rng.random() < 0.5), bool(rng.random() < 0.5)


def apply_flips(img: np.ndarray, ud: bool, lr: bool) -> np.ndarray:
    """``img`` flipped up-down (``ud``) and/or left-right (``lr``), as a contiguous array."""
    if ud:
        img = img[::-1]
    if lr:
        img = img[:, ::-1]
    return np.ascontiguousarray(img)
