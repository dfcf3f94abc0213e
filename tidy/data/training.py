"""The training stream: an endless, index-addressed series of (noisy, clean) pairs made on the fly.

Sources of clean images
    Folders of single-channel images (:mod:`tidy.data.files`), only their training part
    (:mod:`tidy.data.splits`); optionally synthetic raw renders (:func:`render_synthetic_clean`,
    from the world of :mod:`tidy.sim`), and real paired folders (:mod:`tidy.data.paired`).

Noise kinds (one per sample, drawn with the probabilities of ``noise_mix``)
    ``raw16``, ``stripe8``, ``gaussian``: :mod:`tidy.data.synth`; ``wide8``: the wide family of
    :mod:`tidy.noise.wide` (low contrast, pattern strength from faint to twice the scene's spread,
    five column-offset spectra, column and pixel gain, row offsets, shading, defects, Gaussian or
    Poisson-Gaussian noise); ``clean``: the clean crop itself as input, so the model learns to
    leave clean images alone; ``paired``: a crop of a real pair from the paired folders.

Determinism
    Sample ``i`` of a :class:`TrainingPairs` stream depends only on ``(seed, i)``
    (``np.random.default_rng([seed, i])``), so a resumed or distributed run draws exactly the
    samples of an uninterrupted one (the trainer assigns indices per step and rank).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import torch
from torch.utils.data import Dataset

from tidy.data.augment import apply_flips, random_crop_box, random_flips
from tidy.data.eight_bit import tonemap_pair
from tidy.data.files import list_images, load_image
from tidy.data.paired import PairedFolderDataset, pair_names
from tidy.data.splits import HOLDOUT_MODULO, SPLIT_RULE, is_held_out, split_files
from tidy.data.synth import synth_gaussian, synth_raw16, synth_stripe8
from tidy.data.tensors import to_tensor
from tidy.errors import TidyError
from tidy.noise.wide import synth_wide8, wide_noise_config

NOISE_KINDS = ("raw16", "stripe8", "wide8", "gaussian", "clean", "paired")
DEFAULT_NOISE_MIX = {"raw16": 0.5, "stripe8": 0.3, "gaussian": 0.15, "clean": 0.05}


@dataclass
class PairSource:
    """What :class:`TrainingPairs` draws from (plain data; built by :func:`build_training_pairs`)."""

    images: list[np.ndarray]
    """Clean training images, uint8 or uint16 [H, W] (never a held-out file)."""
    names: list[str] = field(default_factory=list)
    paired: PairedFolderDataset | None = None


class TrainingPairs(Dataset):
    """An endless, index-addressed stream of synthetic (and optionally real) training pairs.

    ``__getitem__(i)`` draws sample ``i`` from ``np.random.default_rng([seed, i])``: pick a clean
    image, a random ``crop`` window and flips, a noise kind from ``noise_mix``, and make the noise
    on the crop only (cheap). Returns ``(noisy, clean)`` float32 ``[1, crop, crop]`` in [0, 1].
    ``len()`` is a nominal 2**62 (the trainer addresses samples by step and rank).
    """

    def __init__(self, source: PairSource, crop: int = 128, noise_mix: dict[str, float] | None = None,
                 flips: bool = True, seed: int = 0, tone_source: str = "noisy",
                 wide8: dict[str, Any] | None = None) -> None:
        if not source.images and source.paired is None:
            raise TidyError("tidy/data/training.py: no clean training images and no paired folders")
        mix = dict(DEFAULT_NOISE_MIX if noise_mix is None else noise_mix)
        bad = sorted(set(mix) - set(NOISE_KINDS))
        if bad:
            raise TidyError(f"tidy/data/training.py: unknown noise kind(s) {bad} in noise_mix; "
                            f"valid: {list(NOISE_KINDS)}")
        if any(v < 0 for v in mix.values()) or sum(mix.values()) <= 0:
            raise TidyError(f"tidy/data/training.py: noise_mix weights must be >= 0 with a positive sum, got {mix}")
        if mix.get("paired", 0) > 0 and source.paired is None:
            raise TidyError("tidy/data/training.py: noise_mix has 'paired' > 0 but no paired folders are configured")
        if not source.images and any(v > 0 for k, v in mix.items() if k != "paired"):
            raise TidyError("tidy/data/training.py: noise_mix uses synthetic kinds but there are no clean images")
        small = [n for n, im in zip(source.names or [""] * len(source.images), source.images)
                 if min(im.shape) < crop]
        if small:
            raise TidyError(f"tidy/data/training.py: {len(small)} clean image(s) smaller than crop {crop}, "
                            f"e.g. {small[0]}")
        if tone_source not in ("noisy", "clean"):
            raise TidyError(f"tidy/data/training.py: tone_source must be 'noisy' or 'clean', got {tone_source!r}")
        self.source, self.crop, self.flips, self.seed, self.tone_source = source, crop, flips, seed, tone_source
        self.wide8 = wide_noise_config(wide8)
        self.kinds = [k for k in NOISE_KINDS if mix.get(k, 0) > 0]
        w = np.array([mix[k] for k in self.kinds], dtype=np.float64)
        self.probs = w / w.sum()

    def __len__(self) -> int:
        return 2**62

    def sample(self, i: int) -> tuple[np.ndarray, np.ndarray, str]:
        """``(clean_u8, noisy_u8, kind)`` of sample ``i`` as [crop, crop] uint8 arrays."""
        rng = np.random.default_rng([self.seed, i])
        kind = self.kinds[int(rng.choice(len(self.kinds), p=self.probs))]
        if kind == "paired":
            j = int(rng.integers(len(self.source.paired)))
            clean, noisy = self.source.paired.sample(j, rng)
            return clean, noisy, kind
        img = self.source.images[int(rng.integers(len(self.source.images)))]
        y, x = random_crop_box(*img.shape, self.crop, rng)
        crop = apply_flips(img[y : y + self.crop, x : x + self.crop], *random_flips(rng, self.flips))
        if kind == "raw16":
            clean, noisy = synth_raw16(crop, rng, tone_source=self.tone_source)
        else:
            if crop.dtype != np.uint8:  # a 16-bit source image for an 8-bit kind: tone-map it first
                crop = tonemap_pair(crop, crop, source="clean")[0]
            if kind == "stripe8":
                clean, noisy = synth_stripe8(crop, rng)
            elif kind == "wide8":
                clean, noisy = synth_wide8(crop, rng, self.wide8)
            elif kind == "gaussian":
                clean, noisy = synth_gaussian(crop, rng)
            else:  # clean
                clean, noisy = crop, crop.copy()
        return clean, noisy, kind

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        clean, noisy, _ = self.sample(int(i))
        return to_tensor(noisy), to_tensor(clean)

    def batch(self, indices: Sequence[int]) -> tuple[torch.Tensor, torch.Tensor]:
        """Stacked ``(noisy, clean)`` ``[B, 1, crop, crop]`` for the given sample indices."""
        pairs = [self[i] for i in indices]
        return torch.stack([p[0] for p in pairs]), torch.stack([p[1] for p in pairs])


def render_synthetic_clean(frames: int, scenes: Sequence[str], seed: int = 0,
                           width: int = 640, height: int = 512) -> list[np.ndarray]:
    """Clean raw uint16 frames from the synthetic thermal world (:mod:`tidy.sim`).

    ``frames`` frames in total, spread over ``scenes`` (every 10th frame at 30 frames/s of a
    circle path; scene ``k`` painted with ``seed + k``).
    """
    if frames <= 0:
        return []
    from tidy.sim.world import SimWorld

    out: list[np.ndarray] = []
    per = -(-frames // max(1, len(scenes)))
    for k, scene in enumerate(scenes):
        world = SimWorld(scene=scene, trajectory="circle", seed=seed + k, width=width, height=height)
        out += world.clean_frames(min(per, frames - len(out)), fps=30.0, every=10)
        if len(out) >= frames:
            break
    return out


def build_training_pairs(
    clean_dirs: Sequence[str | Path],
    paired_dirs: Sequence[str | Path] = (),
    crop: int = 128,
    noise_mix: dict[str, float] | None = None,
    flips: bool = True,
    seed: int = 0,
    tone_source: str = "noisy",
    synthetic_frames: int = 0,
    synthetic_scenes: Sequence[str] = ("corridor", "atrium", "room"),
    holdout_modulo: int = HOLDOUT_MODULO,
    wide8: dict[str, Any] | None = None,
) -> tuple[TrainingPairs, dict]:
    """The training stream over the TRAIN part of ``clean_dirs`` plus a plain-data description.

    The description (folders, file counts, split rule, held-out names, noise mix) goes into
    checkpoints and model cards.
    """
    files = list_images(clean_dirs) if clean_dirs else []
    train, held = split_files(files, holdout_modulo)
    images = [load_image(f) for f in train]
    names = [str(f) for f in train]
    synth = render_synthetic_clean(synthetic_frames, synthetic_scenes, seed=seed)
    images += synth
    names += [f"synthetic:{i}" for i in range(len(synth))]
    paired = None
    paired_items: list[tuple[Path, str]] = []
    if paired_dirs:
        # The same file-name rule holds out real pairs too.
        for r in paired_dirs:
            paired_items += [(Path(r), n) for n in pair_names(r) if not is_held_out(n, holdout_modulo)]
        paired = PairedFolderDataset([], crop=crop, flips=flips, seed=seed, names=paired_items)
    mix = dict(DEFAULT_NOISE_MIX if noise_mix is None else noise_mix)
    ds = TrainingPairs(PairSource(images, names, paired), crop=crop, noise_mix=mix, flips=flips,
                       seed=seed, tone_source=tone_source, wide8=wide8)
    desc = {
        "clean_dirs": [str(d) for d in clean_dirs],
        "paired_dirs": [str(d) for d in paired_dirs],
        "files_total": len(files),
        "files_train": len(train),
        "files_held_out": len(held),
        "held_out": [f.name for f in held],
        "paired_train": len(paired_items),
        "synthetic_frames": len(synth),
        "split_rule": SPLIT_RULE.replace("% 10", f"% {holdout_modulo}"),
        "noise_mix": mix,
        "wide8": dict(wide8 or {}),
        "crop": crop,
        "flips": flips,
        "rotations": False,
        "tone_source": tone_source,
    }
    return ds, desc
