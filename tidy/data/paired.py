"""Real (clean, noisy) pairs from folders in the SCaN-TIR layout: ``left_clean/`` and ``right_noisy/``, same names."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from torch.utils.data import Dataset

from tidy.data.augment import apply_flips, random_crop_box, random_flips
from tidy.data.eight_bit import tonemap_pair
from tidy.data.files import IMAGE_EXTENSIONS, load_image
from tidy.data.tensors import to_tensor
from tidy.errors import TidyError


def pair_names(root: str | Path) -> list[str]:
    """File names present in both ``root/left_clean`` and ``root/right_noisy`` (SCaN-TIR layout)."""
    root = Path(root).expanduser()
    lc, rn = root / "left_clean", root / "right_noisy"
    for d in (lc, rn):
        if not d.is_dir():
            raise TidyError(f"{d}: paired folder needs left_clean/ and right_noisy/ (SCaN-TIR layout)")
    left = {p.name for p in lc.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS}
    right = {p.name for p in rn.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS}
    names = sorted(left & right)
    if not names:
        raise TidyError(f"{root}: no file name present in both left_clean/ and right_noisy/")
    return names


class PairedFolderDataset(Dataset):
    """Real pairs in the SCaN-TIR layout: ``root/left_clean/NAME`` and ``root/right_noisy/NAME``.

    ``__getitem__(i)`` returns ``(noisy, clean)`` float32 ``[1, h, w]`` in [0, 1]; with ``crop``
    the same random window (and flips) of both, seeded by ``(seed, i)``; without, full images.
    16-bit pairs are tone-mapped to 8-bit with one mapping from the noisy image (:func:`tonemap_pair`).
    """

    def __init__(self, roots: Sequence[str | Path] | str | Path, crop: int | None = None, flips: bool = True,
                 seed: int = 0, names: Sequence[tuple[Path, str]] | None = None) -> None:
        if isinstance(roots, (str, Path)):
            roots = [roots]
        self.items = list(names) if names is not None else [(Path(r), n) for r in roots for n in pair_names(r)]
        self.crop, self.flips, self.seed = crop, flips, seed

    def __len__(self) -> int:
        return len(self.items)

    def load_pair(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        root, name = self.items[i]
        clean, noisy = load_image(root / "left_clean" / name), load_image(root / "right_noisy" / name)
        if clean.shape != noisy.shape:
            raise TidyError(f"{root}/{name}: clean {clean.shape} and noisy {noisy.shape} sizes differ")
        if clean.dtype != noisy.dtype:
            raise TidyError(f"{root}/{name}: clean {clean.dtype} and noisy {noisy.dtype} bit depths differ")
        if clean.dtype == np.uint16:
            clean, noisy = tonemap_pair(clean, noisy)
        return clean, noisy

    def sample(self, i: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``(clean_u8, noisy_u8)`` crop of pair ``i`` with the window/flips drawn from ``rng``."""
        clean, noisy = self.load_pair(i)
        if self.crop:
            y, x = random_crop_box(*clean.shape, self.crop, rng)
            clean = clean[y : y + self.crop, x : x + self.crop]
            noisy = noisy[y : y + self.crop, x : x + self.crop]
        ud, lr = random_flips(rng, self.flips)
        return apply_flips(clean, ud, lr), apply_flips(noisy, ud, lr)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        clean, noisy = self.sample(i, np.random.default_rng([self.seed, i]))
        return to_tensor(noisy), to_tensor(clean)
