"""Cost of the recording sinks: ms per frame and file size, Rerun and MCAP, JPEG and lossless.

Runs ``tio`` once on the synthetic corridor (``--frames`` frames, 640x512, two variants) with a
capturing sink that keeps what the sinks would see, then replays the same frames into fresh
``rerun`` and ``mcap`` sinks, timing every ``observe()`` and the final ``close()``. WE/WDSI are
recomputed in every replay (their cache is cleared), and a ``metrics_every`` run shows their share.

    .venv/bin/python bench/logging_cost.py                  # 100 frames, variants none,destripe
    .venv/bin/python bench/logging_cost.py --frames 30 --repeats 1
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from harness.sinks.frame_stats import _METRICS_KEY
from harness.core.run_types import RunContext
from harness.sinks.base import Sink

CAPTURED: list = []


class Capture(Sink):
    """Keeps (frame, per_variant) of every frame, without the heavy raw/clean/depth arrays."""

    name = "capture"

    @dataclasses.dataclass
    class Config:
        pass

    def observe(self, frame, per_variant) -> None:
        light = dataclasses.replace(frame, image=frame.image[:1, :1], clean=None, gt_depth=None, right=None, clean_right=None)
        CAPTURED.append((light, {v: dataclasses.replace(fd, frame=light) for v, fd in per_variant.items()}))


def replay(sink_cls, cfg, ctx_kw, out: Path) -> dict:
    out.mkdir(parents=True)
    sink = sink_cls(cfg, RunContext(out_dir=out, **ctx_kw))
    ms = []
    t_all = time.perf_counter()
    for frame, per in CAPTURED:
        for fd in per.values():
            fd.outputs.pop(_METRICS_KEY, None)
        t0 = time.perf_counter()
        sink.observe(frame, per)
        ms.append((time.perf_counter() - t0) * 1e3)
    t0 = time.perf_counter()
    sink.close(None)
    close_ms = (time.perf_counter() - t0) * 1e3
    total = (time.perf_counter() - t_all) * 1e3
    size = sum(p.stat().st_size for p in out.iterdir())
    return {"median_ms": float(np.median(ms)), "total_ms_per_frame": total / len(CAPTURED), "close_ms": close_ms,
            "size_mb": size / 1e6}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--variants", default="none,destripe")
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()

    from harness.datasets.synthetic.sequence import SyntheticSequence
    from harness.runner import run
    from harness.sinks.mcap_sink import McapSink, McapSinkConfig
    from harness.sinks.rerun_sink import RerunSink, RerunSinkConfig
    from harness.sinks import registry

    registry.BUILTIN_SINKS["capture"] = f"{__name__}:Capture"
    seq = SyntheticSequence(scene="corridor", trajectory="circle", frames=args.frames, noise="indoor_severe")
    variants = [v.strip() for v in args.variants.split(",")]
    tmp = Path(tempfile.mkdtemp(prefix="logging_cost_"))
    t0 = time.perf_counter()
    run("tio", seq, variants=variants, trials=1, out=tmp / "run", sinks=["capture"])
    print(f"captured {len(CAPTURED)} frames x {len(variants)} variants in {time.perf_counter() - t0:.1f} s")
    ctx_kw = dict(sequence=seq, pipeline="tio", variants=variants, ground_truth=seq.ground_truth())

    cases = [
        ("rerun jpeg q75", RerunSink, RerunSinkConfig()),
        ("rerun lossless", RerunSink, RerunSinkConfig(lossless=True)),
        ("rerun jpeg, WE/WDSI every 10th", RerunSink, RerunSinkConfig(metrics_every=10)),
        ("mcap jpeg q75", McapSink, McapSinkConfig()),
        ("mcap lossless (zstd)", McapSink, McapSinkConfig(lossless=True)),
        ("mcap jpeg, WE/WDSI every 10th", McapSink, McapSinkConfig(metrics_every=10)),
        ("mcap jpeg, chunk_size 1 MiB", McapSink, McapSinkConfig(chunk_size=1 << 20)),
    ]
    print(f"machine: {platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.1f}")  # fmt: skip
    print(f"{'case':34s} {'observe ms (median)':>20s} {'total ms/frame':>15s} {'close ms':>9s} {'file MB':>8s}")
    for k, (name, cls, cfg) in enumerate(cases):
        rows = [replay(cls, cfg, ctx_kw, tmp / f"c{k}_{r}") for r in range(args.repeats)]
        med = {key: float(np.median([r[key] for r in rows])) for key in rows[0]}
        print(f"{name:34s} {med['median_ms']:20.1f} {med['total_ms_per_frame']:15.1f} {med['close_ms']:9.0f} "
              f"{med['size_mb']:8.2f}")  # fmt: skip


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('logging_cost', 'Cost of the recording sinks: ms per frame and file size, Rerun and MCAP, JPEG and lossless')(main)())
