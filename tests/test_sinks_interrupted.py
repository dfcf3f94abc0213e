"""A run stopped half-way: the runner closes its sinks with ``close(None)`` and both files open."""

from __future__ import annotations

from collections import Counter
from typing import Iterator

import pytest

from harness.core.sequence import Frame, Sequence  # noqa: E402
from harness.errors import HarnessError  # noqa: E402

STOP_AFTER = 3


class StopsHalfWay(Sequence):
    """The synthetic corridor, but ``frames()`` raises after ``STOP_AFTER`` frames."""

    def __init__(self, inner, exc: BaseException) -> None:
        self.inner, self.exc = inner, exc
        self.name, self.dataset, self.source = inner.name, inner.dataset, inner.source
        self.camera, self.T_imu_cam, self.n_frames = inner.camera, inner.T_imu_cam, inner.n_frames

    def ground_truth(self):
        return self.inner.ground_truth()

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        for k, fr in enumerate(self.inner.frames(max_frames)):
            if k == STOP_AFTER:
                raise self.exc
            yield fr


@pytest.fixture(scope="module")
def seq8():
    from sink_fakes import corridor

    return corridor(8)


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), HarnessError("reader: frame 3 is corrupt")],
                         ids=["ctrl-c", "reader-error"])  # fmt: skip
def test_interrupted_run_leaves_readable_recordings(tmp_path, seq8, exc):
    from mcap.reader import make_reader
    from rerun.chunk import RrdReader

    from harness.runner import run
    from harness.sinks.mcap_sink import read_messages

    with pytest.raises(type(exc)):
        run("vo", StopsHalfWay(seq8, exc), variants=["none", "destripe"], trials=1, out=tmp_path,
            sinks=["rerun", "mcap"])  # fmt: skip
    (folder,) = [p.parent for p in tmp_path.rglob("config.yaml")]
    assert not (folder / "metrics.json").exists()  # the run did not finish

    # Rerun: close(None) wrote the footer, so the indexed store opens; 3 frames per variant
    store = RrdReader(str(folder / "recording.rrd")).store()
    for v in ("none", "destripe"):
        frames = []
        for chunk in store.stream().to_chunks():
            if chunk.entity_path == f"/{v}/image":
                frames += chunk.to_record_batch().column("frame").to_pylist()
        assert sorted(frames) == list(range(STOP_AFTER))
    assert "/world/none/aligned" not in store.schema().entity_paths()  # no result, no final alignment

    # MCAP: the streaming reader sees 3 frames; close(None) also wrote the summary
    counts = Counter(t for t, _, _, _ in read_messages(folder / "recording.mcap", tolerate_truncation=False))
    assert counts["/none/image"] == counts["/destripe/image"] == counts["/metrics"] == STOP_AFTER
    with open(folder / "recording.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count == sum(counts.values())
