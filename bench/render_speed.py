"""Synthetic rendering speed: frames/s at 640x512 for the ray caster and the full frame stream.

Cases (median over ``--runs`` runs of ``--frames`` frames each, after one warm-up frame; the
scene is painted before timing):

* ``render``: ray cast + texture sampling + optics blur -> Celsius (``Renderer.render``)
* ``clean``: the above plus Celsius -> raw counts (``SyntheticSequence.render_clean``)
* ``noisy``: a whole ``SyntheticSequence.frames()`` step with ``indoor_severe`` noise and IMU
* ``stereo``: the same with the right camera
* ``ss2``: clean with 2x2 supersampling (optional, ``--supersample``)

Wall time and process CPU time per frame are both printed; on a shared machine the CPU time is
the steadier figure (rendering is single-threaded numpy).

Usage::

    .venv/bin/python bench/render_speed.py [--scene corridor] [--frames 20] [--runs 5] [--supersample]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _time_per_frame(fn, n: int) -> tuple[float, float]:
    """(wall seconds, process CPU seconds) per frame. The renderer is single-threaded numpy, so
    CPU time is a steadier proxy for quiet-machine wall time when the machine is shared."""
    t0, c0 = time.perf_counter(), time.process_time()
    for i in range(n):
        fn(i)
    return (time.perf_counter() - t0) / n, (time.process_time() - c0) / n


def main(argv: list[str] | None = None) -> int:
    from harness.datasets.synthetic.sequence import SyntheticSequence

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="corridor")
    ap.add_argument("--trajectory", default="circle")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=512)
    ap.add_argument("--frames", type=int, default=20, help="frames per run")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--supersample", action="store_true", help="also time 2x2 supersampling")
    a = ap.parse_args(argv)

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"python {platform.python_version()}, numpy {np.__version__}, load average {load[0]:.2f}")  # fmt: skip
    print(f"scene {a.scene}, trajectory {a.trajectory}, {a.width}x{a.height}, {a.runs} runs x {a.frames} frames")

    def seq_for(**kw):
        return SyntheticSequence(a.scene, a.trajectory, frames=a.frames + 1, width=a.width, height=a.height, **kw)

    base = seq_for(noise="indoor_severe")
    t_ns = base.frame_times_ns()
    Rs, ps = base.poses_at(t_ns)
    rend = base.renderer
    rend.render(Rs[0], ps[0])  # warm-up

    cases = {
        "render": lambda: (lambda i: rend.render(Rs[i + 1], ps[i + 1])),
        "clean": lambda: (lambda i: base.render_clean(Rs[i + 1], ps[i + 1])),
    }

    def stream(seq):
        def make():
            it = seq.frames()
            next(it)  # warm-up frame (and camera start)

            def step(i):
                next(it)

            return step

        return make

    cases["noisy"] = stream(base)
    cases["stereo"] = stream(seq_for(noise="indoor_severe", stereo=True))
    if a.supersample:
        ss = seq_for(noise="clean", supersample=2)
        ss.renderer.render(Rs[0], ps[0])
        cases["ss2"] = lambda: (lambda i: ss.render_clean(Rs[i + 1], ps[i + 1]))

    print(f"{'case':<8} {'wall ms':>8} {'frames/s':>9} {'cpu ms':>8} {'cpu fps':>8}   (medians of runs; min wall ms)")
    for name, make in cases.items():
        per = np.array([_time_per_frame(make(), a.frames) for _ in range(a.runs)])
        wall, cpu = np.median(per, axis=0)
        print(f"{name:<8} {wall * 1e3:8.1f} {1.0 / wall:9.1f} {cpu * 1e3:8.1f} {1.0 / cpu:8.1f}   (min {per[:, 0].min() * 1e3:.1f})")
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(f"load average at the end: {load[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('render_speed', 'Synthetic rendering speed: frames/s at 640x512 for the ray caster and the full frame stream')(main)())
