"""Writing a sequence's clean and noisy frames as SCaN-TIR training pairs (:mod:`harness.datasets.scantir.pairs` reads them)."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from harness.core.sequence import Sequence
from harness.datasets.scantir.pairs import CLEAN_DIR, NOISY_DIR
from harness.errors import HarnessError
from tidy.fileio import atomic_folder


def to_8bit_pair(clean: np.ndarray, noisy: np.ndarray, lo_pct: float = 0.5, hi_pct: float = 99.5) -> tuple[np.ndarray, np.ndarray]:
    """Map a raw clean/noisy pair to 8 bits with **one** range (the clean frame's percentiles), so
    the noisy image keeps its offsets relative to the target. 8-bit input passes through."""
    if clean.dtype == np.uint8 and noisy.dtype == np.uint8:
        return clean, noisy
    lo, hi = np.percentile(clean, [lo_pct, hi_pct])
    scale = 255.0 / max(float(hi - lo), 1.0)

    def m(x):
        return np.clip(np.round((x.astype(np.float64) - lo) * scale), 0, 255).astype(np.uint8)

    return m(clean), m(noisy)


def write_pairs(seq: Sequence, folder: str | Path, progress: Callable[[int, int], None] | None = None,
                max_frames: int | None = None) -> Path:
    """Write ``left_clean/%06d.png`` (from ``Frame.clean``) and ``right_noisy/%06d.png`` (``Frame.image``),
    8-bit (see :func:`to_8bit_pair`); written to a temporary folder renamed at the end."""
    import cv2

    folder = Path(folder)
    if folder.exists():
        raise HarnessError(f"{folder}: already exists; remove it or choose another folder")
    total = seq.n_frames or 0
    n = 0
    with atomic_folder(folder) as tmp:
        (tmp / CLEAN_DIR).mkdir(parents=True)
        (tmp / NOISY_DIR).mkdir(parents=True)
        for fr in seq.frames(max_frames=max_frames):
            if fr.clean is None:
                raise HarnessError(f"{seq.source or seq.name}: frame {fr.index} has no clean image; pairs need one")
            c, z = to_8bit_pair(fr.clean, fr.image)
            name = f"{n:06d}.png"
            if not (cv2.imwrite(str(tmp / CLEAN_DIR / name), c) and cv2.imwrite(str(tmp / NOISY_DIR / name), z)):
                raise HarnessError(f"{tmp}: cannot write pair {name}")
            n += 1
            if progress is not None:
                progress(n, max(total, n))
        if n == 0:
            raise HarnessError(f"{folder}: sequence {seq.name!r} yielded no frames; nothing written")
    return folder
