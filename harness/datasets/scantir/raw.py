"""One camera's 14-bit raw frames of a SCaN-TIR sequence folder as a sequence."""

from __future__ import annotations

from pathlib import Path

from harness.datasets.plain.folder import FolderSequence, list_images
from harness.errors import HarnessError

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
