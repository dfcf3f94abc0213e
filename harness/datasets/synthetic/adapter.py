"""The synthetic adapter: rendered sequences, cached as OBV-style bags and read back through the OBV reader.

The bag is rendered on first use (:mod:`harness.datasets.synthetic.cache`) and then read back as an
OBV bag, so the real reader path is exercised.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from harness.datasets.reader import OpenOptions, ReaderBase
from harness.datasets.synthetic.cache import ensure_synthetic, synthetic_dir
from harness.errors import HarnessError

if TYPE_CHECKING:
    from harness.core.sequence import Sequence
    from harness.datasets.schema import DatasetConfig, SequenceConfig


class SyntheticReader(ReaderBase):
    """:meth:`locate` finds the cached bag only; :meth:`open` renders it first when missing."""

    def locate(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None) -> Path:
        bag = synthetic_dir(ds, seq, root) / f"{seq.name}.bag"
        if not bag.is_file():
            raise HarnessError(f"{ds.name}/{seq.name}: not rendered yet (looked for {bag}); opening it renders it")
        return bag

    def open(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None, options: OpenOptions) -> Sequence:
        from harness.datasets.obv.bag import ObvBagSequence
        from harness.datasets.obv.calibration import load_calibration
        from harness.datasets.obv.topics import ObvTopics

        bag = ensure_synthetic(ds, seq, root, progress=options.progress)
        cal = load_calibration(bag, None, None, None)  # the calibration text written beside the bag
        from harness.datasets.synthetic.imu_sim import stated_noise
        from harness.datasets.synthetic.sequence import SyntheticConfig

        # The synthetic bag's GT topic holds the camera pose itself: no body-to-camera transform.
        out = ObvBagSequence(bag, cal, ObvTopics(), name=seq.name, dataset=ds.name, T_body_cam=None, gt_frame="camera")
        params = {k: v for k, v in seq.params.items() if k != "depth"}
        out.imu_noise = stated_noise(SyntheticConfig(**params).imu_noise_config())
        return out
