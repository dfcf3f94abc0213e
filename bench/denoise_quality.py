"""Denoising quality: PSNR, SSIM, WE, WDSI of TIDY and the classical methods on held-out images.

Reference set: the held-out clean images of ``tidy.data`` (the fixed sha1 file-name split, never
seen in training; ``tidy/data_split.json``) from ``clean/roadscene`` and ``clean/infrared100``,
``--max-images`` of them evenly spaced (default 8), centre-cropped to ``--crop`` pixels square
(default 256; ``--crop 0`` = full 640x512/640x480 frames). Noisy inputs are the fixed benchmark
presets of :func:`tidy.data.benchmark_pair` (:class:`tidy.data.ValidationSet`, the training
stream's validation set), seeded by file name, so every run and machine sees the same images:

* ``gaussian15``: additive Gaussian noise, sigma 15/255;
* ``stripes``: column gain and offset stripes, weaker row offsets and pixel noise
  (:data:`tidy.data.STRIPES_PRESET`);
* ``indoor_severe``: the 16-bit microbolometer model (:class:`tidy.noise.SimulatedCamera`, preset
  ``indoor_severe``, 3 h after the last NUC) on a 20-26 C scene, then one linear tone map for the
  clean and the noisy frame;
* ``wide8``: one fixed draw of the v2 training family (:mod:`tidy.noise.wide`), a training family;
* ``heldout_readout``, ``heldout_lowcontrast``: the families of :mod:`tidy.noise.heldout`, written
  apart from every training generator and never trained on (the leave-one-family-out rows);
* ``realpattern``: the column patterns of the real stripe-noisy images (``real_noisy/dls_nuc``)
  on the clean held-out images (:mod:`tidy.noise.real_pattern`): real spectra and amplitudes, with a
  reference;
* ``gaussian2``: sigma 2/255, the nearly clean frames that follow the temporal correction.

Methods (each ``uint8 [H, W] -> uint8 [H, W]``): the noisy input itself, median 5x5, bilateral,
non-local means, wavelet BayesShrink, BM3D (sigma by MAD), destripe, destripe + BM3D
(:mod:`tidy.classical`) and TIDY for every ``--model`` (default ``lite``; repeat ``--model`` to
compare checkpoints, e.g. the ablations, written ``PATH`` or ``LABEL=PATH``).

No-reference part: on ``real_noisy/dls_nuc`` (real stripe-noisy detector images, no clean
reference) WE and WDSI before and after every method, next to the range (min..max) of the clean
held-out images at full size and, like with like (WDSI grows as images get smaller), of all
held-out clean images resized to the real images' size (with their median): the target is WDSI
down into that range without WE far below it.

Metrics come from :mod:`tidy.metrics` (``psnr``/``ssim`` with data range 255, ``wavelet_entropy``
and ``wdsi`` with ``--levels`` Haar levels). BM3D takes about 2-3 s per 256x256 crop on this CPU;
the defaults finish in a few minutes.

    .venv/bin/python bench/denoise_quality.py [--model lite] [--model nodwt=runs/nodwt/weights.pt]
        [--max-images 8] [--crop 256] [--methods median,bm3d,...] [--backend onnx] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
from result import Table, write_result  # noqa: E402

CLEAN_FOLDERS = ["clean/roadscene", "clean/infrared100"]
REAL_FOLDER = "real_noisy/dls_nuc"


def parse_models(specs: list[str]) -> list[tuple[str, str]]:
    """``["lite", "nodwt=path"]`` -> ``[("tidy-lite", "lite"), ("tidy-nodwt", "path")]``."""
    out = []
    for s in specs:
        if "=" in s:
            label, path = s.split("=", 1)
        else:
            label, path = (Path(s).stem if ("/" in s or s.endswith(".pt")) else s), s
        out.append((f"tidy-{label}", path))
    return out


def frame_denoisers() -> list[str]:
    """The registry's classical filters and plug-ins (``none`` is the ``noisy`` row)."""
    from harness.stages.denoiser_registry import classical_denoisers, plugin_denoisers

    return [n for n in [*classical_denoisers(), *plugin_denoisers()] if n != "none"]


def build_methods(args) -> tuple[list[tuple[str, object]], list[str]]:
    from harness.stages.denoiser_registry import make_denoiser
    from tidy.denoiser import Denoiser
    from tidy.errors import TidyError

    wanted = args.methods.split(",") if args.methods else None
    methods: list[tuple[str, object]] = [("noisy", lambda x: x)]
    notes = []
    for name in frame_denoisers():
        if wanted is None or name in wanted:
            methods.append((name, make_denoiser(name)))
    for label, spec in parse_models(args.model):
        if wanted is not None and label not in wanted and "tidy" not in wanted:
            continue
        try:
            den = Denoiser.from_pretrained(spec, backend=args.backend, threads=args.threads)
        except TidyError as exc:
            notes.append(f"{label} skipped: {exc}")
            print(f"warning: {label} skipped: {exc}", file=sys.stderr)
            continue
        step = den.meta.get("step")
        notes.append(f"{label}: {spec} (preset {den.meta.get('preset')}" + (f", step {step}" if step else "") + ")")
        methods.append((label, den))
    return methods, notes


def score(out: np.ndarray, clean: np.ndarray | None, levels: int) -> dict[str, float]:
    from tidy.metrics import psnr, ssim, wavelet_entropy, wdsi

    r = {"we": float(wavelet_entropy(out, levels=levels)), "wdsi": float(wdsi(out, levels=levels))}
    if clean is not None:
        p = float(psnr(out, clean))
        r["psnr"] = min(p, 100.0)  # identical images: cap instead of inf
        r["ssim"] = float(ssim(out, clean))
    return r


def mean_of(rows: list[dict[str, float]]) -> dict[str, float]:
    keys = rows[0].keys()
    return {k: float(np.mean([r[k] for r in rows])) for k in keys}


def fmt_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(["---"] + ["---:"] * (len(header) - 1)) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=os.environ.get("TIDY_SHARED_THERMAL", str(ROOT.parent / "shared" / "data" / "thermal")),
                    help="the shared thermal data folder (default ../shared/data/thermal)")
    ap.add_argument("--model", action="append", default=None,
                    help="TIDY weights: lite2, lite, a checkpoint PATH or LABEL=PATH (repeatable; default lite2)")
    ap.add_argument("--backend", default="onnx", choices=["onnx", "torch"], help="TIDY backend (default onnx)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--max-images", type=int, default=8, help="held-out images, evenly spaced (default 8; 0 = all)")
    ap.add_argument("--crop", type=int, default=256, help="centre crop side in pixels (default 256; 0 = full frame)")
    ap.add_argument("--presets", default="gaussian15,stripes,indoor_severe,wide8,heldout_readout,heldout_lowcontrast",
                    help="noise presets: tidy.data.VALIDATION_PRESETS, heldout_<family> of tidy.noise.heldout "
                         "and realpattern (tidy.noise.real_pattern)")
    ap.add_argument("--methods", default=None,
                    help="comma-separated subset of " + ",".join(frame_denoisers()) + ",tidy (noisy is always there)")
    ap.add_argument("--max-real", type=int, default=12, help="real noisy images (default 12 = all)")
    ap.add_argument("--no-real", action="store_true", help="skip the no-reference part")
    ap.add_argument("--levels", type=int, default=3, help="Haar levels of WE and WDSI (default 3)")
    ap.add_argument("--json", default=None, help="also write all numbers (per image too) to this JSON file")
    ap.add_argument("--no-result", action="store_true", help="do not write docs/results/denoise_quality.json")
    args = ap.parse_args()
    from tidy.weights import DEFAULT_MODEL

    args.model = args.model or [DEFAULT_MODEL]

    import cv2
    import torch

    cv2.setNumThreads(args.threads)
    torch.set_num_threads(args.threads)
    from tidy.data import ValidationSet, held_out_files, list_images, load_image

    data = Path(args.data).expanduser()
    folders = [data / f for f in CLEAN_FOLDERS if (data / f).is_dir()]
    if not folders:
        print(f"error: no clean folders under {data} ({', '.join(CLEAN_FOLDERS)})", file=sys.stderr)
        return 1
    held = held_out_files(folders)
    presets = [p for p in args.presets.split(",") if p]
    heldout = [p for p in presets if p.startswith("heldout_") or p == "realpattern"]
    vs = ValidationSet(held, [p for p in presets if p not in heldout], crop=args.crop or None,
                       max_files=args.max_images or None)
    if heldout:  # the families written apart from the training generators
        from tidy.noise.heldout import FAMILIES, heldout_pair

        from tidy.data import ValidationItem

        for p in heldout:
            if p == "realpattern":  # real stripe patterns on the clean held-out images
                from tidy.noise.real_pattern import realpattern_pairs

                real = data / REAL_FOLDER
                if not real.is_dir():
                    print(f"error: --presets realpattern needs {real}", file=sys.stderr)
                    return 1
                names = [f.name for f in vs.files]
                vs.items += [ValidationItem(n, p, *pair)
                             for n, pair in zip(names, realpattern_pairs(vs.images, names, real))]
                continue
            fam = p[len("heldout_"):]
            if fam not in FAMILIES:
                print(f"error: --presets: unknown held-out family {p!r}; known: "
                      + ", ".join(f"heldout_{f}" for f in FAMILIES), file=sys.stderr)
                return 2
            for f, img in zip(vs.files, vs.images):
                vs.items.append(ValidationItem(f.name, p, *heldout_pair(img, fam, f.name)))
    methods, notes = build_methods(args)
    t_start = time.perf_counter()

    results: dict[str, dict] = {}
    per_image: dict[str, dict[str, list]] = {}
    for item in vs.items:
        for name, fn in methods:
            t = time.perf_counter()
            out = fn(item.noisy)
            dt = time.perf_counter() - t
            r = score(out, item.clean, args.levels)
            r["sec"] = dt
            per_image.setdefault(item.preset, {}).setdefault(name, []).append({"file": item.name, **r})
        print(f"  {item.preset:14s} {item.name}", file=sys.stderr, flush=True)
    clean_scores: dict[str, dict] = {}
    for preset in presets:
        items = [it for it in vs.items if it.preset == preset]
        clean_scores[preset] = mean_of([score(it.clean, None, args.levels) for it in items])
        results[preset] = {m: {**mean_of([{k: v for k, v in r.items() if k != "file"} for r in rows]), "n": len(rows)}
                           for m, rows in per_image[preset].items()}

    crop_txt = f"{args.crop}x{args.crop} centre crops" if args.crop else "full frames"
    print(f"# Denoising quality on {len(vs.files)} held-out images ({crop_txt}); "
          f"levels {args.levels}; TIDY backend {args.backend}\n")
    print("held-out files: " + ", ".join(f.name for f in vs.files))
    for n in notes:
        print(f"- {n}")
    tables: list[Table] = []
    digits = {"PSNR dB": 2, "SSIM": 4, "WE": 4, "WDSI": 4, "s/img": 3}
    for preset in presets:
        print(f"\n## {preset}\n")
        rows = []
        for m, r in results[preset].items():
            rows.append([m, f"{r['psnr']:.2f}", f"{r['ssim']:.4f}", f"{r['we']:.4f}", f"{r['wdsi']:.4f}", f"{r['sec']:.3f}"])
        c = clean_scores[preset]
        rows.append(["clean reference", "-", "-", f"{c['we']:.4f}", f"{c['wdsi']:.4f}", "-"])
        print(fmt_table(["method", "PSNR dB", "SSIM", "WE", "WDSI", "s/img"], rows))
        tables.append(Table(f"{preset} (mean over {len(vs.files)} images)", ["method", "PSNR dB", "SSIM", "WE", "WDSI", "s/img"],
                            [[m, r["psnr"], r["ssim"], r["we"], r["wdsi"], r["sec"]] for m, r in results[preset].items()]
                            + [["clean reference", None, None, c["we"], c["wdsi"], None]], digits=digits))

    # Targets: TIDY above BM3D on Gaussian noise; >= +1 dB above destripe + BM3D on
    # every stripe family, the held-out ones included.
    tidy_names = [m for m, _ in methods if m.startswith("tidy-")]
    checks = []
    for m in tidy_names:
        for preset in presets:
            r = results[preset]
            gauss = preset.startswith("gaussian")
            base = "bm3d" if gauss else "destripe_bm3d"
            if base not in r:
                continue
            dp = r[m]["psnr"] - r[base]["psnr"]
            target = 0.0 if gauss else 1.0
            checks.append([m, preset, "vs BM3D" if gauss else "vs destripe+BM3D", f"{dp:+.2f}",
                           f"{r[m]['ssim'] - r[base]['ssim']:+.4f}", f"> {target:+.0f} dB",
                           "met" if dp > target else "missed"])
    if checks:
        print("\n## TIDY minus baseline (targets: above BM3D on Gaussian noise; >= +1 dB above destripe+BM3D "
              "on every stripe family)\n")
        print(fmt_table(["model", "preset", "baseline", "dPSNR dB", "dSSIM", "target", ""], checks))
        tables.append(Table("TIDY minus the baseline (targets: above BM3D on Gaussian noise; at least +1 dB above "
                            "destripe + BM3D on every stripe family)",
                            ["model", "preset", "baseline", "dPSNR dB", "dSSIM", "target", "verdict"], checks))

    real_doc = None
    real_dir = data / REAL_FOLDER
    if not args.no_real and real_dir.is_dir():
        files = list_images([real_dir])[: args.max_real or None]
        real_rows: dict[str, list] = {}
        for f in files:
            img = load_image(f)
            if img.dtype != np.uint8:
                continue
            for name, fn in methods:
                t = time.perf_counter()
                out = fn(img)
                r = {"file": f.name, **score(out, None, args.levels), "sec": time.perf_counter() - t}
                real_rows.setdefault(name, []).append(r)
            print(f"  real {f.name} {img.shape[1]}x{img.shape[0]}", file=sys.stderr, flush=True)
        clean_full = [score(load_image(f), None, args.levels) for f in vs.files]
        rng = {k: (min(c[k] for c in clean_full), max(c[k] for c in clean_full)) for k in ("we", "wdsi")}
        print(f"\n## Real stripe-noisy images ({real_dir.name}: {len(files)} images, no reference)\n")
        rows = []
        real_doc = {"files": [f.name for f in files], "methods": {}, "clean_range": rng}
        for m, rs in real_rows.items():
            we, wd = [r["we"] for r in rs], [r["wdsi"] for r in rs]
            rows.append([m, f"{np.mean(we):.4f}", f"{np.median(we):.4f}", f"{np.mean(wd):.4f}", f"{np.median(wd):.4f}",
                         f"{np.mean([r['sec'] for r in rs]):.3f}"])
            real_doc["methods"][m] = {"we_mean": float(np.mean(we)), "wdsi_mean": float(np.mean(wd)),
                                      "we_median": float(np.median(we)), "wdsi_median": float(np.median(wd)),
                                      "per_image": rs}
        rows.append([f"clean held-out (full frames, n={len(clean_full)}) min..max",
                     f"{rng['we'][0]:.4f}..{rng['we'][1]:.4f}", "-", f"{rng['wdsi'][0]:.4f}..{rng['wdsi'][1]:.4f}", "-", "-"])
        # Like with like: WDSI grows as an image gets smaller (fewer rows/columns to average), so
        # also score every held-out clean image resized to the real images' size.
        if real_rows:
            from collections import Counter

            import cv2

            shapes = Counter(load_image(f).shape for f in files)
            (rh, rw), _ = shapes.most_common(1)[0]
            same = []
            for f in held_out_files([data / c for c in CLEAN_FOLDERS]):
                im = load_image(f)
                if im.dtype != np.uint8:
                    im = np.clip(np.rint(im / 257.0), 0, 255).astype(np.uint8)
                same.append(score(cv2.resize(im, (rw, rh), interpolation=cv2.INTER_AREA), None, args.levels))
            q = {k: np.percentile([c[k] for c in same], [0, 50, 100]) for k in ("we", "wdsi")}
            real_doc["clean_same_size"] = {"size": [rw, rh], "n": len(same),
                                           **{f"{k}_{n}": float(v) for k, qs in q.items()
                                              for n, v in zip(("min", "median", "max"), qs)}}
            rows.append([f"clean held-out resized to {rw}x{rh} (n={len(same)}) min..max",
                         f"{q['we'][0]:.4f}..{q['we'][2]:.4f}", f"{q['we'][1]:.4f}",
                         f"{q['wdsi'][0]:.4f}..{q['wdsi'][2]:.4f}", f"{q['wdsi'][1]:.4f}", "-"])
        print(fmt_table(["method", "WE mean", "WE median", "WDSI mean", "WDSI median", "s/img"], rows))
        tables.append(Table(f"Real stripe-noisy images ({real_dir.name}: {len(files)} images, no reference)",
                            ["method", "WE mean", "WE median", "WDSI mean", "WDSI median", "s/img"], rows))
    elif not args.no_real:
        print(f"\n(no {real_dir}: no-reference part skipped)")

    total = time.perf_counter() - t_start
    print(f"\ntotal {total:.0f} s")
    if args.json:
        doc = {"held_out_files": [f.name for f in vs.files], "crop": args.crop, "levels": args.levels,
               "presets": presets, "models": notes, "backend": args.backend, "results": results,
               "clean": clean_scores, "per_image": per_image, "real": real_doc, "seconds": total}
        Path(args.json).write_text(json.dumps(doc, indent=1) + "\n")
    if not args.no_result:
        write_result("denoise_quality", "How well does each denoiser restore a single image?", tables,
                     threads=args.threads, notes=[f"held-out files: {', '.join(f.name for f in vs.files)}", *notes],
                     method=(f"PSNR and SSIM against the clean image, WE and WDSI (Haar levels {args.levels}) of the "
                             f"output, on {len(vs.files)} held-out clean images ({crop_txt}) of the fixed file-name "
                             "split (never trained on), each with the benchmark presets' noise seeded by file name; "
                             "`heldout_*` and `realpattern` are families written apart from every training generator. "
                             "The last table scores the real stripe-noisy images, which have no reference."))
    return 0


if __name__ == "__main__":
    sys.exit(main())
