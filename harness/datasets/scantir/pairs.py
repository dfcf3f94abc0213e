"""SCaN-TIR's 8-bit clean/noisy training pairs: ``<seq>/left_clean/<name>`` and ``<seq>/right_noisy/<name>``."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import numpy as np

from harness.datasets.plain.folder import list_images
from harness.errors import HarnessError

CLEAN_DIR = "left_clean"
NOISY_DIR = "right_noisy"


class PairDataset:
    """Clean/noisy 8-bit pairs matched by file name: ``ds[i] -> (clean u8 [H, W], noisy u8 [H, W], name)``."""

    def __init__(self, root: str | Path, clean_dir: str = CLEAN_DIR, noisy_dir: str = NOISY_DIR):
        self.root = Path(root)
        self.clean_dir, self.noisy_dir = self.root / clean_dir, self.root / noisy_dir
        for d in (self.clean_dir, self.noisy_dir):
            if not d.is_dir():
                raise HarnessError(f"{d}: pair folder not found (expected {clean_dir}/ and {noisy_dir}/ under {self.root})")
        clean = {p.name for p in list_images(self.clean_dir)}
        noisy = {p.name for p in list_images(self.noisy_dir)}
        if clean != noisy:
            only_c, only_n = sorted(clean - noisy), sorted(noisy - clean)
            raise HarnessError(
                f"{self.root}: unpaired images: {len(only_c)} only in {clean_dir}/ (e.g. {only_c[:3]}), "
                f"{len(only_n)} only in {noisy_dir}/ (e.g. {only_n[:3]})"
            )
        if not clean:
            raise HarnessError(f"{self.root}: no image pairs")
        self.names = [p.name for p in list_images(self.clean_dir)]

    def __len__(self) -> int:
        return len(self.names)

    def _read(self, path: Path) -> np.ndarray:
        import cv2

        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise HarnessError(f"{path}: unreadable image")
        if img.ndim == 3:
            img = img[..., 0]
        if img.dtype != np.uint8:
            raise HarnessError(f"{path}: pair images must be 8-bit, found {img.dtype}")
        return img

    def __getitem__(self, i: int) -> tuple[np.ndarray, np.ndarray, str]:
        name = self.names[i]
        c, n = self._read(self.clean_dir / name), self._read(self.noisy_dir / name)
        if c.shape != n.shape:
            raise HarnessError(f"{self.noisy_dir / name}: size {n.shape} differs from the clean image {c.shape}")
        return c, n, name

    def __iter__(self) -> Iterator[tuple[np.ndarray, np.ndarray, str]]:
        for i in range(len(self)):
            yield self[i]
