"""The SCaN-TIR raw adapter: ``<seq>/thermal_14bit_{left,right}_image_raw/`` 14-bit frames."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from harness.datasets.locate import locate_under_roots, sequence_folder
from harness.datasets.reader import OpenOptions

if TYPE_CHECKING:
    from harness.core.sequence import Sequence
    from harness.datasets.schema import DatasetConfig, SequenceConfig

DEFAULT_FPS = 30.0


class ScanTirRawReader:
    """Intrinsics from an inline ``calibration: {K, dist}`` when given, else the folder reader's nominal ones."""

    def recognise(self, path: Path) -> bool:
        from harness.datasets.scantir.raw import RAW_DIRS

        return path.is_dir() and (path / RAW_DIRS["left"]).is_dir()

    def locate(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None) -> Path:
        return locate_under_roots(ds, seq, root, sequence_folder(seq))

    def open(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None, options: OpenOptions) -> Sequence:
        from harness.datasets.scantir.raw import ScanTirRawSequence

        loc = self.locate(ds, seq, root)
        s = ScanTirRawSequence(loc, name=seq.name, fps=options.fps or seq.fps or ds.fps or DEFAULT_FPS)
        cal = seq.calibration or ds.calibration
        cam = None if cal is None else cal.camera(s.camera.width, s.camera.height)
        if cam is not None:
            s.camera = cam
        return s

    def open_path(self, path: Path, options: OpenOptions, ds: DatasetConfig | None) -> Sequence:
        from harness.datasets.scantir.raw import ScanTirRawSequence

        return ScanTirRawSequence(path, fps=options.fps or DEFAULT_FPS)
