"""Clean-image files: the image folders a run reads and one image as a 2-D array.

Folders hold single-channel PNG/TIFF images, 8-bit (tone-mapped, e.g. ``clean/roadscene``) or
16-bit (raw radiometric counts).
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np

from tidy.errors import TidyError

IMAGE_EXTENSIONS = (".png", ".tif", ".tiff")


def list_images(folders: Iterable[str | Path]) -> list[Path]:
    """All images (png/tif/tiff) directly inside each folder, sorted by name per folder.

    Raises :class:`TidyError` for a missing folder or a folder without images.
    """
    out: list[Path] = []
    for folder in folders:
        d = Path(folder).expanduser()
        if not d.is_dir():
            raise TidyError(f"{d}: image folder not found")
        files = sorted(p for p in d.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS and p.is_file())
        if not files:
            raise TidyError(f"{d}: no .png/.tif images in folder")
        out.extend(files)
    return out


def load_image(path: str | Path) -> np.ndarray:
    """A single-channel image as a 2-D uint8 or uint16 array (colour files: first channel)."""
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise TidyError(f"{path}: cannot read image (missing or corrupt)")
    if img.ndim == 3:
        img = img[..., 0]
    if img.dtype not in (np.uint8, np.uint16):
        raise TidyError(f"{path}: unsupported image dtype {img.dtype} (need 8- or 16-bit)")
    return np.ascontiguousarray(img)
