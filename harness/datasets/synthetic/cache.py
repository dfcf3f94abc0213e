"""The cache of rendered synthetic sequences: each written once as an OBV-style bag, then read back.

A sequence is rendered on first use by :class:`~harness.datasets.synthetic.sequence.SyntheticSequence`
from its ``datasets.yaml`` parameters and written with
:func:`~harness.datasets.obv.writer.write_obv_bag` into ``<root>/<name>-<params hash>/`` (root
``${TIDY_CACHE:-~/.cache/tidy-harness}/synthetic``); it is built in a temporary folder and renamed,
so an interrupted first use leaves no broken cache.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from harness.core.sequence import Sequence
from harness.errors import HarnessError

if TYPE_CHECKING:
    from harness.datasets.schema import DatasetConfig, SequenceConfig


def synthetic_dir(ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None) -> Path:
    """Cache folder of a synthetic sequence: ``<root>/<name>-<hash of its parameters>``."""
    digest = hashlib.sha1(json.dumps(seq.params, sort_keys=True).encode()).hexdigest()[:10]
    return ds.search_roots(root)[0] / f"{seq.name}-{digest}"


class _NoDepth(Sequence):
    """Wraps a sequence and drops ``gt_depth`` (synthetic params ``depth: false``)."""

    def __init__(self, inner: Sequence):
        self.inner = inner
        for k in ("name", "dataset", "camera", "stereo", "T_imu_cam", "bit_depth", "has_imu", "source",
                  "imu_time_offset_s", "n_frames"):
            if hasattr(inner, k):
                setattr(self, k, getattr(inner, k))
        self.has_depth = False

    def frames(self, max_frames=None):
        for fr in self.inner.frames(max_frames):
            fr.gt_depth = None
            yield fr

    def ground_truth(self):
        return self.inner.ground_truth()


def ensure_synthetic(ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None,
                     progress: Callable[[int, int], None] | None = None) -> Path:
    """Render and write the synthetic bag unless cached; returns the bag path. The cache folder
    appears whole or not at all; when two processes render it at once, the first one's is kept."""
    from harness.datasets.obv.writer import write_obv_bag
    from tidy.fileio import atomic_folder

    final = synthetic_dir(ds, seq, root)
    bag = final / f"{seq.name}.bag"
    if bag.is_file():
        return bag
    try:
        from harness.datasets.synthetic.sequence import SyntheticSequence
    except ImportError as exc:
        raise HarnessError(f"synthetic/{seq.name}: the synthetic world is not available ({exc})") from None
    params = dict(seq.params)
    depth = bool(params.pop("depth", True))
    try:
        src: Sequence = SyntheticSequence(**params)
    except TypeError as exc:
        raise HarnessError(f"{ds.name}/{seq.name}: bad synthetic parameters {params}: {exc}") from None
    if not depth:
        src = _NoDepth(src)
    with atomic_folder(final, exist_ok=True) as tmp:
        write_obv_bag(src, tmp / bag.name, progress=progress, compression="lz4")
        (tmp / "params.json").write_text(json.dumps(seq.params, sort_keys=True, indent=1) + "\n")
    return bag
