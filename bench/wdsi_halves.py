"""WDSI's two halves on the real stripe-noisy images: what a denoiser leaves, and what the scenes hold.

``WDSI = 1/J sum_j (WDSI_h(j) + WDSI_v(j)) / 2`` (:func:`tidy.metrics.wdsi`). The row half ``H``
(row means of the horizontal-detail bands) does not see column offsets, which cancel in a row
difference, so on column-striped images it measures the scene's horizontal structure, diluted
by the random noise; the column half ``V`` holds the stripes. This prints, per image of
``real_noisy/dls_nuc`` and as medians, both halves for the noisy image and each denoiser's
output, and the same halves on clean frames of the same size (``clean/``, resized to 384x288),
without and with Gaussian noise and after TIDY (whether a denoiser moves ``H`` on clean content).

The last column is the WDSI an image would have with the row half TIDY leaves and the column half
at the clean frames' median: what a denoiser that removes the stripes and keeps the scene would
score, as far as these statistics tell.

    .venv/bin/python bench/wdsi_halves.py [--data ../shared/data/thermal] [--model lite2 ...]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
from machine import machine_line  # noqa: E402

DATA = ROOT.parent / "shared" / "data" / "thermal"


def halves(img: np.ndarray, levels: int = 3) -> tuple[float, float]:
    """``(H, V)``: the row and column halves of WDSI, each averaged over ``levels``."""
    from tidy.metrics import _details, stripe_ratio

    d = _details(img, levels, "image")
    return (float(np.mean([stripe_ratio(cH, axis=1) for cH, _, _ in d])),
            float(np.mean([stripe_ratio(cV, axis=0) for _, cV, _ in d])))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--model", action="append", default=None, help="TIDY weights: lite2 or a checkpoint (repeatable)")
    ap.add_argument("--clean-every", type=int, default=3, help="every k-th clean frame (default 3)")
    args = ap.parse_args()
    real_dir = args.data / "real_noisy" / "dls_nuc"
    if not real_dir.is_dir():
        print(f"{real_dir}: no real stripe-noisy images here; pass --data", file=sys.stderr)
        return 2
    import cv2

    from tidy.classical import get as classical
    from tidy.denoiser import Denoiser
    from tidy.metrics import wdsi

    models = args.model or ["lite2"]
    methods = {"noisy": lambda x: x, "destripe": classical("destripe")}
    for m in models:  # a checkpoint is named after its folder (train_state/lite2_s5/last.pt: lite2_s5)
        label = m if m == "lite2" else (Path(m).parent.name if Path(m).stem == "last" else Path(m).stem)
        methods[f"tidy:{label}"] = Denoiser.from_pretrained(m)
    first_tidy = [k for k in methods if k.startswith("tidy")][0]
    print(machine_line(1))

    cleanH, cleanV, moved = [], [], []
    rng = np.random.default_rng(0)
    den = methods[first_tidy]
    for sub in ("infrared100", "roadscene"):
        for f in sorted((args.data / "clean" / sub).glob("*.png"))[:: args.clean_every]:
            c = cv2.resize(cv2.imread(str(f), cv2.IMREAD_GRAYSCALE), (384, 288), interpolation=cv2.INTER_AREA)
            h, v = halves(c)
            cleanH.append(h)
            cleanV.append(v)
            n = np.clip(c + rng.normal(0.0, 8.0, c.shape), 0, 255).astype(np.uint8)
            moved.append((h, halves(n)[0], halves(den(n))[0]))
    vmed = float(np.median(cleanV))
    mv = np.median(np.array(moved), axis=0)
    print(f"\nclean frames at 384x288 (n={len(cleanV)}): H median {np.median(cleanH):.3f}, V median {vmed:.3f} "
          f"(10-90 %: {np.percentile(cleanV, 10):.3f}-{np.percentile(cleanV, 90):.3f})")
    print(f"H on clean frames: as they are {mv[0]:.3f}, with Gaussian noise sigma 8 {mv[1]:.3f}, "
          f"after {first_tidy} {mv[2]:.3f} (medians)\n")

    names = list(methods)
    print("| image | " + " | ".join(f"{n} H / V / WDSI" for n in names) + f" | ({first_tidy} H + clean V) / 2 |")
    print("|---" * (len(names) + 2) + "|")
    rows = []
    for f in sorted(real_dir.glob("*.png")):
        x = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
        r = []
        for n in names:
            y = methods[n](x)
            r.append((*halves(y), float(wdsi(y))))
        floor = 0.5 * (r[names.index(first_tidy)][0] + vmed)
        rows.append((r, floor))
        print(f"| {f.name} | " + " | ".join(f"{h:.3f} / {v:.3f} / {w:.3f}" for h, v, w in r) + f" | {floor:.3f} |")
    med = np.median(np.array([[c for t in r for c in t] for r, _ in rows]), axis=0).reshape(len(names), 3)
    print("| **median** | " + " | ".join(f"{h:.3f} / {v:.3f} / **{w:.3f}**" for h, v, w in med)
          + f" | {np.median([fl for _, fl in rows]):.3f} |")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from result import recorded

    raise SystemExit(recorded('wdsi_halves', "WDSI's two halves on the real stripe-noisy images: what a denoiser leaves, and what the scenes hold")(main)())
