"""What in a denoiser's output costs the tracker: its error against the true flow, and what is left.

The synthetic world knows each pixel's depth and each frame's pose, so it knows the true image
motion of every point. For each variant this script tone-maps the sequence as the tio pipeline
does (one fixed range from the first frame), denoises it, and measures on the same points:

* **KLT error against the true flow**: Shi-Tomasi corners of the *noise-free* frame ``t`` (the same
  points for every variant) tracked by pyramidal LK (the klt stage's window and levels) from the
  variant's frame ``t`` to ``t + 1``; the error's median, its 90th percentile, the share of points
  off by more than 1 px, and the **flow shrink**: the error's component along the true flow over
  the flow's length (a pattern fixed on the sensor pulls a track towards zero motion, which the
  VIO reads as a shorter step than the IMU's).
* **static-feature pull**: the share of tracks whose measured motion is under a quarter of the
  true one while the true one is over 1 px.
* **what is left**: ``e = output - noise-free`` (grey levels); its column means (and row means)
  split into scales by differences of Gaussians across columns (1-2, 2-8, 8-32, > 32 columns),
  their fixed part (the mean over frames of each column's offset) and the rest; the per-pixel part
  after the column and row means are removed.
* **from frame to frame**: the correlation of ``e`` at the same pixel in consecutive frames (1: the
  error stays on the sensor, a static pattern the tracker locks onto; 0: it is new every frame).

**Transfer** (``--transfer``): on held-out real images (``../shared/data/thermal``), how much of a
column offset pattern of a given width survives each denoiser: band-limited column offsets (a
difference of Gaussians across columns, 4 grey levels RMS) added to the image, with and without a
temporal noise; the share of the pattern's column means left in ``denoise(image + pattern) -
denoise(image)`` (1: passed whole, 0: removed).

``python bench/tracking_error.py --seq bench_corridor_linear --variants none,destripe,tidy,clean``
prints one table per sequence (``--json F`` writes the figures);
``python bench/tracking_error.py --transfer --variants destripe,tidy`` the transfer table.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine_info  # noqa: E402
from result import Table, write_result  # noqa: E402

SCALES = ((1, 2), (2, 8), (8, 32), (32, None))


def _frames(name: str, variants: list[str], frames: int | None):
    """Noise-free 8-bit frames, each variant's output, depths, poses and the camera."""
    from harness.datasets.opener import open_sequence
    from harness.pipeline import load_pipeline
    from harness.stages.denoiser_registry import make_denoiser
    from harness.tonemapping import StreamToneMapper

    cfg = load_pipeline("tio")
    seq = open_sequence(name, dataset="synthetic")
    noisy, clean = StreamToneMapper(cfg.tonemap), StreamToneMapper(cfg.tonemap)
    dens = {}
    for v in variants:
        if v == "clean":
            continue
        spec = cfg.variant(v) if v in cfg.variants else None
        dens[v] = make_denoiser(spec.denoiser if spec else v, spec.params if spec else {})
    out = {v: [] for v in variants}
    clean8, depth, poses = [], [], []
    for n, fr in enumerate(seq.frames()):
        if frames is not None and n >= frames:
            break
        x8, c8 = noisy(fr.image), clean(fr.clean)
        clean8.append(c8)
        depth.append(fr.gt_depth)
        poses.append(fr.gt_pose.matrix())
        for v in variants:
            out[v].append(c8 if v == "clean" else dens[v](x8))
    return seq.camera, np.stack(clean8), np.stack(depth), np.stack(poses), {v: np.stack(o) for v, o in out.items()}


def true_flow(camera, pts: np.ndarray, depth: np.ndarray, T0: np.ndarray, T1: np.ndarray) -> np.ndarray:
    """Where pixels ``pts [N, 2]`` of frame 0 (z-depth ``depth``) land in frame 1; NaN where unknown."""
    import cv2

    u = camera.undistort_points(pts)
    ij = np.clip(np.rint(pts).astype(int), 0, [depth.shape[1] - 1, depth.shape[0] - 1])
    z = depth[ij[:, 1], ij[:, 0]].astype(np.float64)
    rays = np.c_[(u[:, 0] - camera.cx) / camera.fx, (u[:, 1] - camera.cy) / camera.fy, np.ones(len(u))]
    X0 = rays * z[:, None]
    T = np.linalg.inv(T1) @ T0
    X1 = X0 @ T[:3, :3].T + T[:3, 3]
    p1, _ = cv2.projectPoints(X1.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), camera.K, camera.dist)
    p1 = p1.reshape(-1, 2)
    bad = (z <= 0) | (X1[:, 2] <= 0.05)
    p1[bad] = np.nan
    return p1


def klt_errors(camera, clean8, depth, poses, imgs, step: int = 1, max_corners: int = 150, own: bool = False) -> dict:
    """LK from ``imgs[t]`` to ``imgs[t + step]`` against the true flow, at the noise-free frame's corners
    (``own``: at the corners of ``imgs[t]`` itself, as the tracker picks them)."""
    import cv2

    from harness.vo.klt import KLTConfig

    k = KLTConfig()
    lk = dict(winSize=(k.win_size, k.win_size), maxLevel=k.pyr_levels,
              criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01))
    errs, shrink, pulled = [], [], []
    mind = k.min_distance * camera.width / 640.0
    for t in range(0, len(clean8) - step, step):
        pts = cv2.goodFeaturesToTrack(imgs[t] if own else clean8[t], max_corners, k.quality_level, mind, blockSize=k.block_size)
        if pts is None:
            continue
        pts = pts.reshape(-1, 2).astype(np.float64)
        truth = true_flow(camera, pts, depth[t], poses[t], poses[t + step])
        ok = np.isfinite(truth).all(axis=1) & (truth[:, 0] >= 0) & (truth[:, 0] < camera.width - 1) & \
            (truth[:, 1] >= 0) & (truth[:, 1] < camera.height - 1)
        if not ok.any():
            continue
        p0 = pts[ok].astype(np.float32).reshape(-1, 1, 2)
        p1, st, _ = cv2.calcOpticalFlowPyrLK(imgs[t], imgs[t + step], p0, None, **lk)
        st = st.reshape(-1).astype(bool)
        p1 = p1.reshape(-1, 2).astype(np.float64)
        tr = truth[ok]
        e = p1 - tr
        f = tr - pts[ok]
        fl = np.linalg.norm(f, axis=1)
        moved = fl > 1.0
        err = np.linalg.norm(e, axis=1)
        err[~st] = np.inf  # a lost track counts as a large error
        errs.append(err)
        m = moved & st
        shrink.append(np.sum(e[m] * f[m], axis=1) / fl[m] ** 2)
        meas = np.linalg.norm(p1 - pts[ok], axis=1)
        pulled.append((meas[m] < 0.25 * fl[m]))
    err = np.concatenate(errs)
    return dict(points=int(len(err)), median_px=float(np.median(err)), p90_px=float(np.percentile(err, 90)),
                over_1px=float(np.mean(err > 1.0)), shrink=float(np.median(np.concatenate(shrink))),
                shrink_mean=float(np.mean(np.clip(np.concatenate(shrink), -1, 1))),
                pulled=float(np.mean(np.concatenate(pulled))))


def chain_errors(camera, clean8, depth, poses, imgs, length: int = 10, max_corners: int = 150) -> dict:
    """Corners of ``imgs[t]`` tracked frame by frame (as the tracker does) for ``length`` frames; the
    end point's error against the true ``t -> t + length`` motion: drift a track accumulates."""
    import cv2

    from harness.vo.klt import KLTConfig

    k = KLTConfig()
    lk = dict(winSize=(k.win_size, k.win_size), maxLevel=k.pyr_levels,
              criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01))
    mind = k.min_distance * camera.width / 640.0
    errs, along = [], []
    for t in range(0, len(imgs) - length, length):
        pts = cv2.goodFeaturesToTrack(imgs[t], max_corners, k.quality_level, mind, blockSize=k.block_size)
        if pts is None:
            continue
        p = pts.reshape(-1, 1, 2).astype(np.float32)
        alive = np.ones(len(p), bool)
        for s in range(t, t + length):
            p, st, _ = cv2.calcOpticalFlowPyrLK(imgs[s], imgs[s + 1], p, None, **lk)
            alive &= st.reshape(-1).astype(bool)
        p0 = pts.reshape(-1, 2).astype(np.float64)
        truth = true_flow(camera, p0, depth[t], poses[t], poses[t + length])
        ok = alive & np.isfinite(truth).all(axis=1)
        e = p.reshape(-1, 2)[ok] - truth[ok]
        f = truth[ok] - p0[ok]
        fl = np.linalg.norm(f, axis=1)
        errs.append(np.linalg.norm(e, axis=1))
        m = fl > 2.0
        along.append(np.sum(e[m] * f[m], axis=1) / fl[m] ** 2)
    err = np.concatenate(errs)
    return dict(median_px=float(np.median(err)), p90_px=float(np.percentile(err, 90)),
                shrink=float(np.median(np.concatenate(along))))


def _bands(prof: np.ndarray) -> list[np.ndarray]:
    """``prof [..., W]`` split by differences of Gaussians across its last axis at ``SCALES``."""
    from scipy.ndimage import gaussian_filter1d

    out, prev = [], prof
    for lo, hi in SCALES:
        if hi is None:
            out.append(prev)
            break
        sm = gaussian_filter1d(prof, hi / 2.0, axis=-1, mode="reflect")
        out.append(prev - sm)
        prev = sm
    return out


def residual_structure(clean8: np.ndarray, imgs: np.ndarray) -> dict:
    c = clean8.astype(np.float64)
    y = imgs.astype(np.float64)
    # each frame's gain and offset against the noise-free frame taken out (the noisy stream's tone map
    # has its own range; a global gain moves no feature)
    cm, ym = c.mean(axis=(1, 2), keepdims=True), y.mean(axis=(1, 2), keepdims=True)
    g = np.sum((c - cm) * (y - ym), axis=(1, 2), keepdims=True) / np.sum((c - cm) ** 2, axis=(1, 2), keepdims=True)
    e = (y - ym) - g * (c - cm)
    col = e.mean(axis=1)  # [T, W]
    row = e.mean(axis=2)  # [T, H]
    out = {}
    for name, prof in (("col", col), ("row", row)):
        for (lo, hi), b in zip(SCALES, _bands(prof)):
            tag = f"{name}_{lo}-{hi or 'inf'}"
            fixed = b.mean(axis=0)
            out[tag + "_fixed"] = float(np.sqrt(np.mean(fixed ** 2)))
            out[tag + "_varying"] = float(np.sqrt(np.mean((b - fixed) ** 2)))
    pix = e - col[:, None, :] - row[:, :, None]
    out["pixel_rms"] = float(np.sqrt(np.mean(pix ** 2)))
    a, b = e[:-1].reshape(len(e) - 1, -1), e[1:].reshape(len(e) - 1, -1)
    a = a - a.mean(axis=1, keepdims=True)
    b = b - b.mean(axis=1, keepdims=True)
    out["frame_corr"] = float(np.median(np.sum(a * b, axis=1) / np.sqrt(np.sum(a * a, axis=1) * np.sum(b * b, axis=1) + 1e-12)))
    out["rms"] = float(np.sqrt(np.mean(e ** 2)))
    return out


def study(name: str, variants: list[str], frames: int | None) -> dict:
    t0 = time.perf_counter()
    camera, clean8, depth, poses, outs = _frames(name, variants, frames)
    print(f"  {name}: {len(clean8)} frames of {len(variants)} variants in {time.perf_counter() - t0:.0f} s",
          file=sys.stderr)
    rows = {}
    for v, imgs in outs.items():
        own = {f"own_{k}": x for k, x in klt_errors(camera, clean8, depth, poses, imgs, own=True).items()}
        far = {f"step5_{k}": x for k, x in klt_errors(camera, clean8, depth, poses, imgs, step=5, own=True).items()}
        chain = {f"chain_{k}": x for k, x in chain_errors(camera, clean8, depth, poses, imgs).items()}
        rows[v] = {**chain, **klt_errors(camera, clean8, depth, poses, imgs), **own, **far, **residual_structure(clean8, imgs)}
    return rows


COLUMNS = [("median_px", "KLT err px"), ("p90_px", "p90 px"), ("own_median_px", "own err px"),
           ("own_over_1px", "own > 1 px"), ("own_shrink", "own shrink"), ("own_pulled", "own pulled"),
           ("step5_median_px", "5-frame err px"), ("chain_median_px", "chain10 err px"),
           ("chain_p90_px", "chain10 p90"), ("chain_shrink", "chain10 shrink"), ("step5_over_1px", "5-frame > 1 px"), ("step5_pulled", "5-frame pulled"), ("col_1-2_fixed", "col 1-2 fix"), ("col_2-8_fixed", "col 2-8 fix"),
           ("col_8-32_fixed", "col 8-32 fix"), ("col_32-inf_fixed", "col >32 fix"), ("col_2-8_varying", "col 2-8 var"),
           ("row_2-8_fixed", "row 2-8 fix"), ("pixel_rms", "pixel rms"), ("frame_corr", "frame corr")]


def print_table(name: str, rows: dict) -> None:
    print(f"\n### {name}\n")
    print("| variant | " + " | ".join(c[1] for c in COLUMNS) + " |")
    print("|---|" + "---:|" * len(COLUMNS))
    for v, r in rows.items():
        print(f"| {v} | " + " | ".join(f"{r[k]:.3f}" for k, _ in COLUMNS) + " |")


TRANSFER_BANDS = ((1, 2), (2, 4), (4, 8), (8, 16), (16, 32), (32, 64))


def transfer(variants: list[str], data: Path, images: int = 8, sigmas=(0.0, 4.0), seed: int = 0) -> dict:
    """``{sigma: {variant: {band: share left}}}`` over ``images`` held-out images (256 px crops)."""
    from scipy.ndimage import gaussian_filter1d

    from harness.pipeline import load_pipeline
    from harness.stages.denoiser_registry import make_denoiser
    from tidy.data import ValidationSet, held_out_files

    folders = [data / "clean" / f for f in ("roadscene", "infrared100") if (data / "clean" / f).is_dir()]
    if not folders:
        raise SystemExit(f"error: no clean image folders under {data / 'clean'}")
    vs = ValidationSet(held_out_files(folders), ["gaussian2"], crop=256, max_files=images)
    cfg = load_pipeline("tio")
    fns = {v: make_denoiser(cfg.variant(v).denoiser, cfg.variant(v).params) for v in variants if v != "clean"}
    rng = np.random.default_rng(seed)
    u8 = lambda x: np.clip(np.rint(x), 0, 255).astype(np.uint8)  # noqa: E731
    out: dict = {}
    for sigma in sigmas:
        for v, f in fns.items():
            row = {}
            for lo, hi in TRANSFER_BANDS:
                shares = []
                for img in vs.images:
                    n = rng.standard_normal(img.shape[1])
                    b = gaussian_filter1d(n, lo / 2.0, mode="wrap") - gaussian_filter1d(n, hi / 2.0, mode="wrap")
                    b *= 4.0 / np.std(b)
                    base = img.astype(np.float32) * 0.6 + 50.0  # headroom for the pattern and the noise
                    noisy = base + rng.normal(0.0, sigma, img.shape)
                    d = (f(u8(noisy + b[None, :])).astype(np.float64) - f(u8(noisy)).astype(np.float64)).mean(axis=0)
                    shares.append(float(np.dot(d, b) / np.dot(b, b)))
                row[f"{lo}-{hi}"] = float(np.mean(shares))
            out.setdefault(str(sigma), {})[v] = row
    return out


def print_transfer(res: dict) -> None:
    for sigma, rows in res.items():
        print(f"\n### Column offsets left (share), temporal noise sigma {sigma} grey levels\n")
        bands = [f"{lo}-{hi}" for lo, hi in TRANSFER_BANDS]
        print("| variant | " + " | ".join(f"{b} cols" for b in bands) + " |")
        print("|---|" + "---:|" * len(bands))
        for v, r in rows.items():
            print(f"| {v} | " + " | ".join(f"{r[b]:.2f}" for b in bands) + " |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seq", default="bench_corridor_linear,bench_corridor_walk_obv_indep,bench_corridor_circle",
                    help="comma-separated synthetic sequences (harness/datasets.yaml)")
    ap.add_argument("--variants", default="none,destripe,tidy,clean")
    ap.add_argument("--frames", type=int, default=120, help="first frames of each sequence")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--transfer", action="store_true", help="the column-offset transfer table on held-out images")
    ap.add_argument("--no-result", action="store_true", help="do not write docs/results/tracking_*.json")
    ap.add_argument("--data", type=Path, default=Path(__file__).resolve().parents[1].parent / "shared" / "data" / "thermal")
    a = ap.parse_args(argv)
    print(json.dumps(machine_info(2)))
    variants = a.variants.split(",")
    if a.transfer:
        res = transfer(variants, a.data)
        print_transfer(res)
        if a.json:
            a.json.write_text(json.dumps(res, indent=1))
        if not a.no_result:
            bands = [f"{lo}-{hi}" for lo, hi in TRANSFER_BANDS]
            tables = [Table(f"Share of the column offsets left, temporal noise sigma {sigma} grey levels",
                            ["variant", *[f"{b} cols" for b in bands]], [[v, *[r[b] for b in bands]] for v, r in rows.items()],
                            digits={f"{b} cols": 2 for b in bands}) for sigma, rows in res.items()]
            write_result("tracking_transfer", "How much of a column-offset pattern of each width does a denoiser pass?",
                         tables, threads=2,
                         method=("Band-limited column offsets (a difference of Gaussians across columns, 4 grey levels "
                                 "RMS) added to held-out real images (256-px crops of the fixed split), with and "
                                 "without temporal noise; the share of the pattern's column means left in "
                                 "`denoise(image + pattern) - denoise(image)`. 1: passed whole; 0: removed."))
        return 0
    res = {}
    for name in a.seq.split(","):
        res[name] = study(name, variants, a.frames)
        print_table(name, res[name])
        if a.json:
            a.json.write_text(json.dumps(res, indent=1))
    if not a.no_result:
        tables = [Table(f"{name}, first {a.frames} frames", ["variant", *[c[1] for c in COLUMNS]],
                        [[v, *[r[k] for k, _ in COLUMNS]] for v, r in rows.items()]) for name, rows in res.items()]
        write_result("tracking_error", "What in a denoiser's output costs the tracker?", tables, threads=2,
                     method=(__doc__.split("\n\n")[1].replace("\n", " ") if "\n\n" in (__doc__ or "") else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
