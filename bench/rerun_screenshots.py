"""Screenshots of Rerun recordings as a person sees them: the native viewer, headless, at 1920x1080.

For each recording (``.rrd``) given, or for small tio and depth demo runs made here
(``--demo``), this writes ``<out>/<name>.png``: the viewer with the recording's own default
blueprint, taken after the whole file has loaded with the time cursor on the last frame (a
blueprint file with ``play_state = following`` is loaded beside the recording; nothing else of
the layout changes). ``--demo`` runs each pipeline several times with ``--max-frames`` k, so the
screenshots show the same run at several instants (k = 30, 90, 150 for tio; 20, 40 for depth). The
demo runs log lossless images (``--lossless``): the viewer decodes JPEG frames asynchronously, and
on a busy machine the screenshot came before the last frame's images were decoded (empty views).
``--thumb W`` also writes a JPEG of width W (for the README and docs/screenshots).

Needs an X server and a Vulkan driver (the GL backend fails on these machines)::

    apt-get install xvfb mesa-vulkan-drivers libvulkan1 libxkbcommon-x11-0   # (xdotool: no hover tooltip)
    .venv/bin/python bench/rerun_screenshots.py --demo --out docs/screenshots --thumb 960

It starts ``Xvfb :99 -screen 0 1920x1080x24 -extension Composite`` itself when ``DISPLAY`` is not
set (without Composite the window stays black) and runs ``rerun --window-size 1920x1080
--screenshot-to`` with ``WGPU_BACKEND=vulkan``: the ``rerun`` beside this Python (the venv's
``bin/``, on PATH or not), else the one on PATH.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def start_display() -> subprocess.Popen | None:
    """An Xvfb on :99 when no display is set (returned, to stop it); None when one exists."""
    if os.environ.get("DISPLAY"):
        return None
    if shutil.which("Xvfb") is None:
        raise SystemExit("error: no DISPLAY and no Xvfb; apt-get install xvfb mesa-vulkan-drivers libvulkan1 libxkbcommon-x11-0")
    proc = subprocess.Popen(["Xvfb", ":99", "-screen", "0", "1920x1080x24", "-extension", "Composite"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    time.sleep(1.5)
    os.environ["DISPLAY"] = ":99"
    return proc


def following_blueprint(rrd: Path, folder: Path) -> Path:
    """A blueprint file (.rbl) with the recording's own layout and the time panel following the
    latest frame, rebuilt with :func:`harness.sinks.rerun_blueprint.build_blueprint` from the run folder."""
    import json

    import numpy as np

    from harness.sinks.rerun_blueprint import build_blueprint

    run = rrd.parent
    metrics = json.loads((run / "metrics.json").read_text())
    variants = list(metrics["variants"])
    depth = any("abs_rel" in v for v in metrics["variants"].values())
    size = tuple(metrics["image_size"]) if metrics.get("image_size") else None
    gt = np.loadtxt(run / "gt.tum", ndmin=2)[:, 1:4] if (run / "gt.tum").is_file() else None
    # a run without clean frames has no flicker value: its grid shows the note, not the plot
    flicker = any(v.get("flicker") is not None for v in metrics["variants"].values())
    bp = build_blueprint(variants, depth=depth, size=size, gt_positions=gt, play_state="following", flicker=flicker)
    out = folder / f"{run.name}.rbl"
    bp.save("tidy-harness", out)
    return out


def rerun_executable() -> str:
    """The ``rerun`` viewer beside this Python (the venv's ``bin/``, which need not be on PATH),
    else the one on PATH; a one-line error when there is neither."""
    beside = Path(sys.executable).parent / "rerun"
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    found = shutil.which("rerun")
    if found is None:
        raise SystemExit(f"error: no rerun executable at {beside} or on PATH; pip install rerun-sdk into this Python's environment")
    return found


def screenshot(rrd: Path, png: Path, blueprint: Path | None, timeout: float = 120.0) -> None:
    cmd = [rerun_executable(), "--window-size", "1920x1080", "--screenshot-to", str(png), str(rrd)]
    if blueprint is not None:
        cmd.append(str(blueprint))
    env = dict(os.environ, WGPU_BACKEND="vulkan")
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if shutil.which("xdotool"):  # once the window is up, the pointer off the views (no hover tooltip)
        for _ in range(6):
            time.sleep(0.5)
            subprocess.run(["xdotool", "mousemove", "1900", "6"], env=env, capture_output=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise SystemExit(f"error: {rrd}: rerun did not finish its screenshot in {timeout:.0f} s") from None
    if proc.returncode != 0 or not png.is_file():
        tail = (err or out).strip().splitlines()[-3:]
        raise SystemExit(f"error: {rrd}: rerun screenshot failed (rc {proc.returncode}): {' | '.join(tail)}")


def thumb(png: Path, width: int) -> Path:
    import cv2

    img = cv2.imread(str(png))
    h = int(round(img.shape[0] * width / img.shape[1]))
    out = png.with_suffix(".jpg")
    cv2.imwrite(str(out), cv2.resize(img, (width, h), interpolation=cv2.INTER_AREA), [cv2.IMWRITE_JPEG_QUALITY, 85])
    return out


def demo_runs(work: Path) -> list[tuple[str, Path]]:
    """(name, recording) of small tio and depth runs, each pipeline at several instants."""
    from harness.cli import main

    out = []
    for k in (30, 90, 150):
        d = work / f"tio{k}"
        rc = main(["run", "tio", "--seq", "synthetic/atrium_eight_indep_320", "--variants", "none,tidy,tidy_video",
                   "--trials", "1", "--max-frames", str(k), "--out", str(d), "--no-mcap", "--no-progress", "--lossless"])
        if rc:
            raise SystemExit(f"error: the tio demo run failed (rc {rc})")
        out.append((f"tio_frame{k:03d}", next(d.rglob("recording.rrd"))))
    bag = work / "bags"
    main(["synth", "--scene", "corridor", "--trajectory", "circle", "--frames", "40", "--width", "320", "--height", "256",
          "--stereo", "--format", "obv", "--out", str(bag), "--no-progress"])
    for k in (20, 40):
        d = work / f"depth{k}"
        rc = main(["run", "depth", "--seq", str(next(bag.glob("*.bag"))), "--variants", "none,tidy,clean",
                   "--max-frames", str(k), "--out", str(d), "--no-mcap", "--no-progress", "--lossless"])
        if rc:
            raise SystemExit(f"error: the depth demo run failed (rc {rc})")
        out.append((f"depth_frame{k:03d}", next(d.rglob("recording.rrd"))))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rrd", nargs="*", type=Path, help="recordings (their run folders hold metrics.json)")
    ap.add_argument("--demo", action="store_true", help="make small tio and depth runs and screenshot those")
    ap.add_argument("--out", type=Path, default=Path("screenshots"))
    ap.add_argument("--thumb", type=int, default=0, help="also write a JPEG this many pixels wide")
    args = ap.parse_args()
    if not args.rrd and not args.demo:
        ap.error("give recordings or --demo")
    args.out.mkdir(parents=True, exist_ok=True)
    xvfb = start_display()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            work = Path(tmp)
            items = [(p.parent.name, p) for p in args.rrd] + (demo_runs(work) if args.demo else [])
            for name, rrd in items:
                png = args.out / f"{name}.png"
                screenshot(rrd, png, following_blueprint(rrd, work))
                line = f"{png}"
                if args.thumb:
                    line += f", {thumb(png, args.thumb)}"
                print(line)
    finally:
        if xvfb is not None:
            xvfb.terminate()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
