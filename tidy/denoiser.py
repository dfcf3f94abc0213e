"""``tidy.Denoiser``: run a trained TIDY network on thermal images (numpy or torch, 8/16-bit/float).

Input kinds and what comes back (``[H, W]`` image or ``[N, H, W]`` batch; numpy in -> numpy out,
torch in -> torch out on the input's device)::

    uint8                 -> uint8        (x / 255 -> network -> clamp [0, 1] -> round(y * 255))
    float16/32/64 [0, 1]  -> same dtype   (clamped to [0, 1]; values outside [-0.5, 1.5] are refused)
    uint16 (raw counts)   -> uint8        tone-mapped first (``tonemap``, Fieldscale by default), so
                                          the result is the denoised *8-bit tone-mapped* image
    uint16, keep_16bit    -> uint16       denoised, mapped back to raw counts (see below)

The network was trained on 8-bit tone-mapped frames in [0, 1], so 16-bit input must be tone-mapped
before it; each image of a batch is tone-mapped on its own (stateless; for video with a smoothed
Fieldscale tone-map the frames yourself with :class:`tidy.tonemap.FieldscaleVideo` and pass uint8).

Back to 16 bit (``keep_16bit=True``): for a global linear tone map (``minmax``, ``percentile``,
``fixed``) the map ``t = (raw - lo) / (hi - lo)`` is inverted exactly on the network's float
output, ``raw' = lo + y * (hi - lo)``; pixels that the map clipped (raw outside ``[lo, hi]``) keep
their input value, since their tone value says nothing about them. Fieldscale is local and
non-linear (per-pixel fields, gamma, CLAHE), so it has no closed-form inverse; it is inverted
approximately, to first order around each input pixel: ``raw' = raw + a * (y - t)``, where ``t``
is the tone-mapped input, ``y`` the network's output and ``a`` the local slope d(raw)/d(tone),
fitted to the image itself as the regression slope of raw counts on tone values in every
``(2r+1)^2`` window (``r = 8``; the guided-filter form), averaged over the windows covering each
pixel. An unchanged pixel comes back exactly, and so does one the tone map clipped (tone 0 or
255: it says nothing about the raw value). Because the input's own noise spans the tone curve
locally, the slope is found even in flat regions; where the curve bends strongly inside a window
the change is scaled somewhat wrongly (compared with the exact inverse of a global map in
``tests/test_denoiser.py``).

Backends: ``"torch"`` (CPU or CUDA; on CUDA fp16 autocast by default) and ``"onnx"``
(onnxruntime; the model is exported on first use to
``${TIDY_CACHE:-~/.cache/tidy-harness}/onnx/<sha>.onnx``, written under a temporary name and
renamed, and reused afterwards). ``threads`` (default 2) sets onnxruntime's intra-op threads, or
for the torch backend ``torch.set_num_threads`` (process-wide).

Non-finite float input: ``nan_policy="raise"`` (default) refuses NaN/inf with a one-line error;
``"propagate"`` fills non-finite pixels with the image's median for the network and puts NaN back
at those pixels in the output (float output only).

Example:
    >>> import numpy as np
    >>> den = Denoiser.from_pretrained("lite2", backend="onnx")  # doctest: +SKIP
    >>> den(np.zeros((512, 640), np.uint8)).dtype                # doctest: +SKIP
    dtype('uint8')
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any, Callable

import numpy as np

from tidy.errors import TidyError

__all__ = ["Denoiser", "MIN_SIDE", "BACKENDS", "NAN_POLICIES", "onnx_cache_dir", "invert_tonemap_local"]

MIN_SIDE = 8
"""Smallest accepted image side in pixels (the network pads to a multiple of 16, but smaller images
carry too little context for its 3x3 convolutions on the half-resolution wavelet bands)."""
BACKENDS = ("torch", "onnx")
NAN_POLICIES = ("raise", "propagate")
FLOAT_RANGE = (-0.5, 1.5)
"""Float input outside this range is refused (likely 0..255 data passed as float)."""
GLOBAL_TONEMAPS = ("minmax", "percentile", "fixed")
ONNX_EXPORT_TAG = "tidy-onnx-v1-opset18"
"""Part of the ONNX cache key, with the weights' SHA-256, the bytes of ``tidy/export.py`` and the
torch version: a changed exporter never reuses a stale cached file."""
INVERSE_RADIUS = 8
INVERSE_EPS = (0.5 / 255.0) ** 2


def onnx_cache_dir() -> Path:
    """``${TIDY_CACHE:-~/.cache/tidy-harness}/onnx``."""
    root = os.environ.get("TIDY_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "tidy-harness")
    return Path(root) / "onnx"


def _box(x: np.ndarray, r: int) -> np.ndarray:
    import cv2

    k = 2 * r + 1
    return cv2.boxFilter(x, ddepth=-1, ksize=(k, k), normalize=True, borderType=cv2.BORDER_REFLECT)


def invert_tonemap_local(raw: np.ndarray, t_in: np.ndarray, t_out: np.ndarray, radius: int = INVERSE_RADIUS,
                         eps: float = INVERSE_EPS) -> np.ndarray:
    """Approximate inverse of a local tone map: ``raw + a * (t_out - t_in)`` with a local slope ``a``.

    ``a`` is the local linear (guided-filter) regression slope of the raw counts on the tone values,
    ``a = cov(t, raw) / (var(t) + eps)`` in every ``(2r+1)^2`` window, averaged over the windows
    covering each pixel: a first-order inverse of the tone curve around the observed pixel. An
    unchanged tone value gives back the input raw value exactly.

    Args:
        raw: input raw counts ``[H, W]`` (any numeric dtype).
        t_in: the tone-mapped input in [0, 1], float ``[H, W]`` (``tonemap(raw) / 255``).
        t_out: the denoised tone values in [0, 1], float ``[H, W]``.
        radius: window radius r.
        eps: ridge term added to the window variance of ``t_in`` (tone units squared).

    Returns:
        float64 ``[H, W]`` raw counts.
    """
    p = raw.astype(np.float64)
    t = t_in.astype(np.float64)
    p0 = float(np.median(p))  # centred so the float products keep their precision
    pc = p - p0
    mt, mp = _box(t, radius), _box(pc, radius)
    cov = _box(t * pc, radius) - mt * mp
    var = _box(t * t, radius) - mt * mt
    a = _box(cov / (np.maximum(var, 0.0) + eps), radius)
    return p + a * (t_out.astype(np.float64) - t)


def _filter_config(value: Any, cls: type, name: str):
    """A post-/pre-processing option as given: True (``cls()``), False (None), a ``cls`` or a dict of
    its fields (as a pipeline's YAML writes it); anything else, or an unknown field, is a TidyError."""
    import dataclasses

    if isinstance(value, dict):
        fields = {f.name for f in dataclasses.fields(cls)}
        bad = sorted(set(value) - fields)
        if bad:
            raise TidyError(f"Denoiser: {name} has no field(s) {bad}; valid: {', '.join(sorted(fields))}")
        value = cls(**value)
    if not isinstance(value, (bool, cls)):
        raise TidyError(f"Denoiser: {name} must be True, False or a {cls.__name__}, got {value!r}")
    return cls() if value is True else (value or None)


class Denoiser:
    """A TIDY network ready for inference on ``[H, W]`` / ``[N, H, W]`` images (see module doc).

    Build with :meth:`from_pretrained` (shipped name or checkpoint path) or pass a model.

    Args:
        model: a :class:`tidy.model.TIDY` (any ``nn.Module`` ``[B, 1, H, W] -> [B, 1, H, W]``).
        backend: ``"torch"`` or ``"onnx"``.
        device: ``"cpu"``, ``"cuda"`` or ``"cuda:N"``.
        tonemap: name in :data:`tidy.tonemap.TONEMAPS` or a callable ``raw -> uint8 [H, W]``,
            applied to uint16 input.
        tonemap_options: keyword options for the named tone map (e.g. ``{"lo": 1, "hi": 99}``).
        keep_16bit: return uint16 for uint16 input (inverse tone map; see module doc).
        batch_size: images per network call (larger batches are split).
        threads: CPU threads (onnxruntime intra-op, or ``torch.set_num_threads``); None leaves them.
        fp16: half precision on CUDA (torch autocast); default True on CUDA, always off on CPU.
        nan_policy: ``"raise"`` or ``"propagate"`` for NaN/inf in float input.
        spin: onnxruntime worker threads busy-wait between ops (its default, True). False
            (``session.intra_op.allow_spinning = 0``) is faster when other busy processes share the
            cores, e.g. the rest of a robot's pipeline.
        blob_filter: fill the small isolated blobs the network leaves (dead and hot pixels, see
            :mod:`tidy.defects`) in its output: True (the default parameters), a
            :class:`tidy.defects.BlobFilterConfig`, or False (the network's output as it is).
        line_filter: remove the column and row offsets a few lines wide that the network passes
            (:mod:`tidy.line_offsets`) from its output: True, a
            :class:`tidy.line_offsets.LineOffsetConfig`, or False.
        name: a label for messages (file or shipped name).
        weights_sha256: digest of the weights file (the ONNX cache key); computed from the
            state dict when None.
    """

    def __init__(
        self,
        model,
        *,
        backend: str = "torch",
        device: str = "cpu",
        tonemap: str | Callable[[np.ndarray], np.ndarray] = "fieldscale",
        tonemap_options: dict[str, Any] | None = None,
        keep_16bit: bool = False,
        batch_size: int = 8,
        threads: int | None = 2,
        fp16: bool | None = None,
        nan_policy: str = "raise",
        spin: bool = True,
        blob_filter: bool | Any = False,
        line_filter: bool | Any = False,
        name: str = "model",
        weights_sha256: str | None = None,
        meta: dict[str, Any] | None = None,
    ) -> None:
        import torch

        if backend == "onnxruntime":
            backend = "onnx"
        if backend not in BACKENDS:
            raise TidyError(f"Denoiser: unknown backend {backend!r}; choose one of {list(BACKENDS)}")
        if nan_policy not in NAN_POLICIES:
            raise TidyError(f"Denoiser: nan_policy must be one of {list(NAN_POLICIES)}, got {nan_policy!r}")
        if int(batch_size) < 1:
            raise TidyError(f"Denoiser: batch_size must be >= 1, got {batch_size}")
        if threads is not None and int(threads) < 1:
            raise TidyError(f"Denoiser: threads must be >= 1 or None, got {threads}")
        try:
            dev = torch.device(device)
        except (RuntimeError, TypeError):
            raise TidyError(f"Denoiser: bad device {device!r}; use 'cpu', 'cuda' or 'cuda:N'") from None
        if dev.type not in ("cpu", "cuda"):
            raise TidyError(f"Denoiser: device must be 'cpu' or 'cuda[:N]', got {device!r}")
        if dev.type == "cuda" and not torch.cuda.is_available():
            raise TidyError(f"Denoiser: device {device!r} asked for, but this torch build sees no CUDA GPU")
        self.backend = backend
        self.device = dev
        self.batch_size = int(batch_size)
        self.threads = None if threads is None else int(threads)
        self.fp16 = (dev.type == "cuda") if fp16 is None else bool(fp16) and dev.type == "cuda"
        self.nan_policy = nan_policy
        self.spin = bool(spin)
        self.keep_16bit = bool(keep_16bit)
        from tidy.defects import BlobFilterConfig
        from tidy.line_offsets import LineOffsetConfig

        self.blob_filter = _filter_config(blob_filter, BlobFilterConfig, "blob_filter")
        self.line_filter = _filter_config(line_filter, LineOffsetConfig, "line_filter")
        self.name = name
        self.meta = dict(meta or {})
        self.model = model.eval()
        self.in_channels = int(getattr(model, "in_channels", 1))
        if self.in_channels != 1:
            raise TidyError(f"{name}: Denoiser needs a single-channel model, this one has {self.in_channels} channels")
        self._sha = weights_sha256
        self._tonemap_spec = tonemap
        self._tonemap_options = dict(tonemap_options or {})
        self._tonemap_fn = self._make_tonemap(tonemap, self._tonemap_options)
        self._session = None
        self.onnx_path: Path | None = None
        if backend == "torch":
            if self.threads is not None and dev.type == "cpu":
                torch.set_num_threads(self.threads)
            # channels_last: the layout in which PyTorch's CPU (oneDNN) convolutions run this convnet fastest.
            self.model.to(dev).to(memory_format=torch.channels_last)
        else:
            self._session = self._onnx_session()

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_pretrained(cls, name_or_path: str | os.PathLike | None = None, **kwargs: Any) -> "Denoiser":
        """Shipped weights by name (``"lite2"``, the default :data:`tidy.weights.DEFAULT_MODEL`, or ``"lite"``; SHA-256 checked) or a weights/checkpoint file path.

        Keyword arguments go to :class:`Denoiser` (``backend``, ``device``, ``tonemap``, ...). The
        shipped inference path fills the dead and hot pixels the network leaves (``blob_filter=True``
        unless given; ``blob_filter=False`` for the network's output as it is).
        """
        from tidy import weights as W

        s = W.DEFAULT_MODEL if name_or_path is None else str(name_or_path)
        if s in W.PRETRAINED:
            w = W.load_pretrained(s)
            label = s
        else:
            p = Path(s).expanduser()
            if p.is_file():
                w = W.load_weights(p)
                label = str(p)
            elif p.suffix or os.sep in s or "/" in s:
                raise TidyError(f"{p}: weights file not found")
            else:
                from tidy.model import PRESETS

                extra = f" ('{s}' is a model preset without shipped weights: train it with " \
                        f"`{W.TRAIN_HINT.format(name=s)}` and pass the checkpoint path)" if s in PRESETS else ""
                raise TidyError(f"unknown model {s!r}: give a shipped name {sorted(W.PRETRAINED)} "
                                f"or a checkpoint path{extra}")
        model = W.build_from_weights(w)
        kwargs.setdefault("name", label)
        kwargs.setdefault("blob_filter", True)
        return cls(model, weights_sha256=w.sha256, meta={"preset": w.preset, **w.meta}, **kwargs)

    @staticmethod
    def _make_tonemap(spec, options: dict[str, Any]) -> Callable[[np.ndarray], np.ndarray]:
        if callable(spec):
            return spec
        from tidy.tonemap import make_tonemap

        return make_tonemap(str(spec), **options)

    def _weights_key(self) -> str:
        if self._sha is None:
            h = hashlib.sha256(repr(sorted(getattr(self.model, "config", {}).items())).encode())
            for k, v in self.model.state_dict().items():
                h.update(k.encode())
                h.update(v.detach().cpu().contiguous().numpy().tobytes())
            self._sha = h.hexdigest()
        import torch

        import tidy.export
        import tidy.model

        h = hashlib.sha256(f"{self._sha}:{ONNX_EXPORT_TAG}:{torch.__version__}:".encode())
        for mod in (tidy.export, tidy.model):  # the exported graph depends on both files
            h.update(Path(mod.__file__).read_bytes())
        return h.hexdigest()[:32]

    def _onnx_session(self):
        import onnxruntime as ort

        cache = onnx_cache_dir()
        try:
            cache.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise TidyError(f"{cache}: cannot create the ONNX cache folder ({exc.strerror}); set TIDY_CACHE") from None
        path = cache / f"{self._weights_key()}.onnx"
        providers = ["CPUExecutionProvider"]
        if self.device.type == "cuda":
            if "CUDAExecutionProvider" not in ort.get_available_providers():
                raise TidyError("Denoiser: backend 'onnx' on CUDA needs onnxruntime-gpu (CUDAExecutionProvider "
                                "missing); use backend='torch' for the GPU")
            providers = [("CUDAExecutionProvider", {"device_id": self.device.index or 0}), "CPUExecutionProvider"]
        opts = ort.SessionOptions()
        if self.threads is not None:
            opts.intra_op_num_threads = self.threads
        opts.inter_op_num_threads = 1
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        if not self.spin:
            opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
        for attempt in range(2):
            if not path.is_file():
                self._export(path)
            try:
                sess = ort.InferenceSession(str(path), sess_options=opts, providers=providers)
                break
            except Exception as exc:  # a corrupt cache file: export again once
                if attempt:
                    raise TidyError(f"{path}: onnxruntime cannot load the exported model: {str(exc)[:200]}") from None
                path.unlink(missing_ok=True)
        self.onnx_path = path
        return sess

    def _export(self, path: Path) -> None:
        from tidy.export import export_onnx

        cpu_model = self.model.to("cpu")
        export_onnx(cpu_model, path)

    # ------------------------------------------------------------------ core

    def denoise01(self, x: np.ndarray) -> np.ndarray:
        """The network on float32 ``[N, H, W]`` in [0, 1]; returns float32 ``[N, H, W]`` clamped to [0, 1]."""
        out = np.empty_like(x, dtype=np.float32)
        for i in range(0, x.shape[0], self.batch_size):
            out[i : i + self.batch_size] = self._run(np.ascontiguousarray(x[i : i + self.batch_size], np.float32))
        return out

    def _run(self, xb: np.ndarray) -> np.ndarray:
        if self.backend == "onnx":
            y = self._session.run(None, {"image": xb[:, None]})[0][:, 0]
            return np.clip(y, 0.0, 1.0)
        import torch

        with torch.inference_mode():
            t = torch.from_numpy(xb[:, None]).to(self.device).contiguous(memory_format=torch.channels_last)
            if self.fp16:
                with torch.autocast(device_type="cuda", dtype=torch.float16):
                    y = self.model(t)
            else:
                y = self.model(t)
            return y.float().clamp_(0.0, 1.0)[:, 0].cpu().numpy()

    # ------------------------------------------------------------------ public call

    def __call__(self, image):
        """Denoise an ``[H, W]`` image or ``[N, H, W]`` batch; returns the same kind (module doc)."""
        is_torch, torch_dtype, torch_device = False, None, None
        if type(image).__module__.startswith("torch"):
            import torch

            if not isinstance(image, torch.Tensor):
                raise TidyError(f"{self.name}: expected a numpy array or torch tensor, got {type(image).__name__}")
            is_torch, torch_dtype, torch_device = True, image.dtype, image.device
            if image.dtype == torch.bfloat16:
                image = image.float()
            arr = image.detach().cpu().numpy()
        elif isinstance(image, np.ndarray):
            arr = image
        else:
            raise TidyError(f"{self.name}: expected a numpy array or torch tensor, got {type(image).__name__}")
        out = self._call_numpy(arr)
        if is_torch:
            import torch

            t = torch.from_numpy(np.ascontiguousarray(out))
            if torch_dtype.is_floating_point:
                t = t.to(torch_dtype)
            return t.to(torch_device)
        return out

    def _check(self, arr: np.ndarray) -> tuple[np.ndarray, bool]:
        """Validate dtype/rank/size; returns ``(arr as [N, H, W], was_2d)``."""
        if arr.dtype == np.uint8 or arr.dtype == np.uint16 or np.issubdtype(arr.dtype, np.floating):
            pass
        else:
            raise TidyError(f"{self.name}: unsupported image dtype {arr.dtype}; give uint8, uint16 or float in [0, 1]")
        if arr.ndim not in (2, 3):
            raise TidyError(f"{self.name}: expected an [H, W] image or an [N, H, W] batch, got shape {tuple(arr.shape)}")
        was_2d = arr.ndim == 2
        a3 = arr[None] if was_2d else arr
        n, h, w = a3.shape
        if n == 0 or h == 0 or w == 0:
            raise TidyError(f"{self.name}: empty input of shape {tuple(arr.shape)}")
        if h < MIN_SIDE or w < MIN_SIDE:
            raise TidyError(f"{self.name}: image {w}x{h} (WxH) is too small; each side must be >= {MIN_SIDE} pixels")
        return a3, was_2d

    def _call_numpy(self, arr: np.ndarray) -> np.ndarray:
        a3, was_2d = self._check(arr)
        bad = None
        if a3.dtype == np.uint8:
            x = a3.astype(np.float32) * np.float32(1.0 / 255.0)
        elif a3.dtype == np.uint16:
            tm = self._tonemap_all(a3)
            x = tm.astype(np.float32) * np.float32(1.0 / 255.0)
        else:
            x = a3.astype(np.float32)
            finite = np.isfinite(x)
            if not finite.all():
                if self.nan_policy == "raise":
                    k = int((~finite).sum())
                    raise TidyError(f"{self.name}: float input has {k} NaN/inf pixel(s); clean them or use "
                                    "nan_policy='propagate'")
                bad = ~finite
                x = x.copy()
                for i in range(x.shape[0]):
                    if not finite[i].any():
                        raise TidyError(f"{self.name}: image {i} of the batch has no finite pixel")
                    x[i][bad[i]] = np.median(x[i][finite[i]])
            lo, hi = float(x.min()), float(x.max())
            if lo < FLOAT_RANGE[0] or hi > FLOAT_RANGE[1]:
                raise TidyError(f"{self.name}: float input must be in [0, 1] (got values {lo:.3g}..{hi:.3g}); "
                                "divide 8-bit data by 255 or pass uint8")
            np.clip(x, 0.0, 1.0, out=x)
        y = self.denoise01(self._before_network(x))
        self._after_network(y)
        if a3.dtype == np.uint8:
            out = np.rint(y * 255.0).astype(np.uint8)
        elif a3.dtype == np.uint16:
            if self.keep_16bit:
                out = np.stack([self._to_raw(a3[i], tm[i], y[i]) for i in range(a3.shape[0])])
            else:
                out = np.rint(y * 255.0).astype(np.uint8)
        else:
            out = y.astype(a3.dtype, copy=False)
            if bad is not None:
                out[bad] = np.nan
        return out[0] if was_2d else out

    # ------------------------------------------------------------------ 16-bit

    def _before_network(self, x: np.ndarray) -> np.ndarray:
        """The line filter on the network's input, where it is set to run there (``[N, H, W]`` in [0, 1])."""
        if self.line_filter is None or not self.line_filter.before:
            return x
        from tidy.line_offsets import remove_line_offsets

        return np.stack([np.clip(remove_line_offsets(xi, self.line_filter), 0.0, 1.0) for xi in x])

    def _after_network(self, y: np.ndarray) -> None:
        """The line filter (where it runs after the network) and the blob filter on ``y`` in place."""
        from tidy.defects import fill_blobs
        from tidy.line_offsets import remove_line_offsets

        for i in range(y.shape[0]):
            if self.line_filter is not None and not self.line_filter.before:
                y[i] = np.clip(remove_line_offsets(y[i], self.line_filter), 0.0, 1.0)
            if self.blob_filter is not None:
                y[i] = fill_blobs(y[i], self.blob_filter, scale=1.0)[0]

    def _tonemap_all(self, a3: np.ndarray) -> np.ndarray:
        tm = np.empty(a3.shape, dtype=np.uint8)
        for i in range(a3.shape[0]):
            t = self._tonemap_fn(a3[i])
            if not (isinstance(t, np.ndarray) and t.dtype == np.uint8 and t.shape == a3[i].shape):
                raise TidyError(f"{self.name}: tone map must return uint8 {a3[i].shape}, got "
                                f"{getattr(t, 'dtype', type(t).__name__)} {getattr(t, 'shape', '')}")
            tm[i] = t
        return tm

    def _global_range(self, raw: np.ndarray) -> tuple[float, float] | None:
        """``(lo, hi)`` of a global linear tone map, or None for a local/unknown one."""
        spec = self._tonemap_spec
        if not isinstance(spec, str) or spec not in GLOBAL_TONEMAPS:
            return None
        o = self._tonemap_options
        if spec == "minmax":
            return float(raw.min()), float(raw.max())
        if spec == "fixed":
            return float(o["lo"]), float(o["hi"])
        lo, hi = np.percentile(raw, [float(o.get("lo", 1.0)), float(o.get("hi", 99.0))])
        return float(lo), float(hi)

    def _to_raw(self, raw: np.ndarray, tm_u8: np.ndarray, y: np.ndarray) -> np.ndarray:
        rng = self._global_range(raw)
        if rng is not None:
            lo, hi = rng
            span = max(hi - lo, 1e-6)
            out = lo + y.astype(np.float64) * span
            clipped = (raw < lo) | (raw > hi)
            out = np.where(clipped, raw.astype(np.float64), out)
        else:
            out = invert_tonemap_local(raw, tm_u8.astype(np.float64) / 255.0, y)
            # Tone values at 0 or 255 were clipped by the curve: they say nothing about the raw value.
            out = np.where((tm_u8 == 0) | (tm_u8 == 255), raw.astype(np.float64), out)
        return np.clip(np.rint(out), 0, 65535).astype(np.uint16)

    def __repr__(self) -> str:
        return (f"Denoiser({self.name!r}, backend={self.backend!r}, device={str(self.device)!r}, "
                f"batch_size={self.batch_size}, threads={self.threads})")
