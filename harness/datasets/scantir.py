"""SCaN-TIR (the TIDY authors' data): 8-bit clean/noisy training pairs and 14-bit raw folders.

The layout as the TIDY authors' README describes it (williamrheeth/TIDY, HEAD 408d326; the data
are public as the Hugging Face dataset williamrhee/SCaN-TIR)::

    <root>/<seq>/left_clean/frame_00000.png                    8-bit clean target
    <root>/<seq>/right_noisy/frame_00000.png                   8-bit noisy input
    <root>/<seq>/thermal_14bit_left_image_raw/frame_00000.png  14-bit counts in uint16
    <root>/<seq>/thermal_14bit_right_image_raw/frame_00000.png

Every sequence (``303_floor7`` included) has that shape; the test sets are ``test_300`` and
``test_303``. Pairs: ``<seq>/left_clean/<name>`` and ``<seq>/right_noisy/<name>`` with equal names
(:class:`PairDataset` yields ``(clean, noisy, name)``; training uses it). The raw frames of one
camera are read as a sequence with :class:`ScanTirRawSequence` (a folder of raw images directly,
the older guess, is still accepted). :func:`write_pairs` writes a sequence's clean and noisy
frames in the pair layout. Not verified against the real files: the frame rate (30 frames/s is
assumed; the README gives none) and that the raw PNGs hold the 14-bit counts unshifted.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from harness.core.sequence import Sequence
from harness.datasets.folder import FolderSequence, list_images
from harness.errors import HarnessError
from tidy.fileio import atomic_folder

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


RAW_DIRS = {"left": "thermal_14bit_left_image_raw", "right": "thermal_14bit_right_image_raw"}


def raw_folder(folder: str | Path, camera: str = "left") -> Path:
    """The folder of one camera's raw frames in a SCaN-TIR sequence folder (see the module doc)."""
    folder = Path(folder)
    if camera not in RAW_DIRS:
        raise HarnessError(f"{folder}: SCaN-TIR camera must be one of {sorted(RAW_DIRS)}, got {camera!r}")
    sub = folder / RAW_DIRS[camera]
    if sub.is_dir():
        return sub
    if folder.is_dir() and list_images(folder):
        return folder  # raw images at the sequence root (the layout this reader first assumed)
    if not folder.is_dir():
        raise HarnessError(f"{folder}: SCaN-TIR sequence folder not found")
    found = sorted(p.name for p in folder.iterdir() if p.is_dir())
    raise HarnessError(f"{folder}: no {RAW_DIRS[camera]}/ in this SCaN-TIR sequence folder "
                       f"(found {', '.join(found) or 'no sub-folders'})")


class ScanTirRawSequence(FolderSequence):
    """One camera's raw frames of a SCaN-TIR sequence (14-bit counts in uint16 images).

    ``folder``: the sequence folder (``<root>/<seq>``, holding ``thermal_14bit_left_image_raw/``
    etc.) or a folder of raw images itself. ``camera``: ``"left"`` (default) or ``"right"``.
    """

    gt_missing_reason = "SCaN-TIR has no pose ground truth"

    def __init__(self, folder: str | Path, camera: str = "left", **kw):
        kw.setdefault("bit_depth", 14)
        kw.setdefault("dataset", "scantir")
        kw.setdefault("name", Path(folder).name)
        super().__init__(raw_folder(folder, camera), **kw)
        self.source = str(Path(folder))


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
    try:
        total = len(seq)
    except TypeError:
        total = 0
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
