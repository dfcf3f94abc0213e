"""``tidy export-onnx --model lite|PATH -o FILE [--opset 18] [--no-check]``.

Writes an ONNX model with input ``image`` and output ``denoised``, both ``[batch, 1, height,
width]`` float32 in [0, 1] with dynamic batch, height and width (:func:`tidy.export.export_onnx`).
The output is not clamped: clamp to [0, 1] before quantising. Unless ``--no-check``, the file is
run with onnxruntime on a 1x1x61x83 random image and compared with torch.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tidy.errors import TidyError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", default=None, help="shipped weights name (lite2, lite) or a checkpoint path (default lite2)")
    parser.add_argument("-o", "--output", required=True, help="the .onnx file to write")
    parser.add_argument("--opset", type=int, default=18, help="ONNX opset (default 18)")
    parser.add_argument("--no-check", action="store_true", help="skip the onnxruntime-vs-torch check")


def run(args: argparse.Namespace) -> int:
    import numpy as np
    import torch

    from tidy import weights as W
    from tidy.export import export_onnx

    s = W.DEFAULT_MODEL if args.model is None else str(args.model)
    if s in W.PRETRAINED:
        w = W.load_pretrained(s)
    else:
        p = Path(s).expanduser()
        if not p.is_file():
            raise TidyError(f"{p}: weights file not found (shipped names: {sorted(W.PRETRAINED)})")
        w = W.load_weights(p)
    model = W.build_from_weights(w)
    out = Path(args.output).expanduser()
    export_onnx(model, out, opset=args.opset)
    msg = f"wrote {out} ({out.stat().st_size / 1e6:.2f} MB; preset {w.preset}; input 'image' [batch, 1, height, width])"
    if not args.no_check:
        import onnxruntime as ort

        x = np.random.default_rng(0).random((1, 1, 61, 83), dtype=np.float32)
        sess = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
        y_onnx = sess.run(None, {"image": x})[0]
        with torch.no_grad():
            y_torch = model(torch.from_numpy(x)).numpy()
        diff = float(np.abs(y_onnx - y_torch).max())
        if not diff < 1e-3:
            raise TidyError(f"{out}: onnxruntime and torch disagree (max |diff| {diff:.3g} >= 1e-3)")
        msg += f"; onnxruntime matches torch (max |diff| {diff:.1e})"
    print(msg)
    return 0
