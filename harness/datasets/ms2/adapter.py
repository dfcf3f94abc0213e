"""The MS2 adapter: ``<root>/sync_data/<seq>/thr/img_left`` with its depth, odometry and calibration trees."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from harness.datasets.locate import locate_under_roots
from harness.datasets.reader import OpenOptions

if TYPE_CHECKING:
    from harness.core.sequence import Sequence
    from harness.datasets.schema import DatasetConfig, SequenceConfig

DEFAULT_FPS = 15.0  #: the MS2 cameras' rate


class MS2Reader:
    """A sequence is named by its ``sync_data`` folder; :meth:`locate` returns the dataset root holding it."""

    def recognise(self, path: Path) -> bool:
        return path.is_dir() and (path / "thr" / "img_left").is_dir() and path.parent.name == "sync_data"

    def locate(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None) -> Path:
        def sync(r: Path):
            sub = r / "sync_data" / seq.name
            return (r if sub.is_dir() else None), str(sub)

        return locate_under_roots(ds, seq, root, sync)

    def open(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None, options: OpenOptions) -> Sequence:
        from harness.datasets.ms2.reader import MS2Sequence

        loc = self.locate(ds, seq, root)
        return MS2Sequence(loc, seq.name, dataset=ds.name, fps=options.fps or seq.fps or ds.fps or DEFAULT_FPS)

    def open_path(self, path: Path, options: OpenOptions, ds: DatasetConfig | None) -> Sequence:
        from harness.datasets.ms2.reader import MS2Sequence

        return MS2Sequence(path.parent.parent, path.name, fps=options.fps or DEFAULT_FPS)
