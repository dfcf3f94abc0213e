"""The harness's own denoisers: factories ``(**params) -> uint8 [H, W] -> uint8 [H, W]`` callable.

The names pipelines use for them, and for the classical filters of :mod:`tidy.classical` and the
``harness.denoisers`` plug-ins, are in :mod:`harness.stages.denoiser_registry`.

* ``tidy``: the TIDY network through :class:`tidy.Denoiser` (params: ``model`` = a preset with
  shipped weights such as ``lite2`` (the default) or ``lite``, or a checkpoint path; ``backend`` = ``onnx`` or ``torch``).
* ``tidy_video``: temporal TIDY (:class:`tidy.video.VideoDenoiser`): the sequence's fixed pattern,
  estimated online from the frames in which the image moves, is removed before the TIDY network
  (params: those of ``tidy`` plus :class:`tidy.video.FpnConfig`'s fields). ``fpn_video``: the
  pattern estimate alone, no network (the ablation). Both keep state: one instance per stream. On
  a sequence with an IMU the runner passes each frame's gyro rotation (``rotation_px``): a camera
  standing still learns nothing from people walking past, a turning one learns without a shift.
* ``destripe_tidy``: the moment-matching destriper (:func:`tidy.classical.destripe`), then the TIDY
  network (params: those of ``tidy``): a single-frame variant for tracking. It removes whole
  columns' offsets the network leaves (a tracker's static features on a strong pattern) and with
  them some of the scene's own column structure, which costs image quality.
* ``oracle_clean``: not a denoiser; the runner feeds the noise-free frame of the same instant
  (synthetic sequences only), tone-mapped like the noisy one: the front-end's upper bound.
* ``add_noise``: deliberately worsens the input (Gaussian ``sigma`` plus column stripes of
  ``stripe_sigma``, fixed per run, seeded): a regression check must catch it.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from harness.errors import HarnessError

DenoiseFn = Callable[[np.ndarray], np.ndarray]

NETWORK_DENOISERS = ("tidy", "tidy_video", "destripe_tidy")
"""The factories here that load TIDY weights (their ``model`` param): a checkout without the shipped
weights skips their variants."""


def tidy_denoiser(model: str | None = None, backend: str = "onnx", device: str = "cpu", **kw: Any) -> DenoiseFn:
    from tidy.errors import TidyError

    try:
        from tidy.denoiser import Denoiser

        den = Denoiser.from_pretrained(model, backend=backend, device=device, **kw)
    except TidyError as exc:
        raise HarnessError(f"variant 'tidy': {exc}") from None
    except ImportError as exc:
        raise HarnessError(f"variant 'tidy' is not available in this build ({exc})") from None
    return den


def destripe_tidy_denoiser(model: str | None = None, backend: str = "onnx", device: str = "cpu", **kw: Any) -> DenoiseFn:
    from tidy.classical import destripe

    den = tidy_denoiser(model, backend, device, **kw)
    return lambda img: den(destripe(img))


def _fpn_config(params: dict[str, Any], variant: str):
    import dataclasses

    from tidy.errors import TidyError
    from tidy.video import FpnConfig

    names = {f.name for f in dataclasses.fields(FpnConfig)}
    bad = sorted(set(params) - names)
    if bad:
        raise HarnessError(f"variant {variant!r}: unknown parameter(s) {bad}; valid: {', '.join(sorted(names))}")
    try:
        return FpnConfig(**params)
    except TidyError as exc:
        raise HarnessError(f"variant {variant!r}: {exc}") from None


def tidy_video_denoiser(model: str | None = None, backend: str = "onnx", device: str = "cpu", threads: int | None = None,
                spin: bool | None = None, **fpn: Any) -> DenoiseFn:
    from tidy.video import VideoDenoiser

    kw = {k: v for k, v in (("threads", threads), ("spin", spin)) if v is not None}
    return VideoDenoiser(tidy_denoiser(model, backend, device, **kw), _fpn_config(fpn, "tidy_video"))


def fpn_video_denoiser(**fpn: Any) -> DenoiseFn:
    from tidy.video import VideoDenoiser

    return VideoDenoiser(None, _fpn_config(fpn, "fpn_video"))


def add_noise_denoiser(sigma: float = 8.0, stripe_sigma: float = 8.0, seed: int = 0) -> DenoiseFn:
    rng = np.random.default_rng(seed)
    state: dict[str, np.ndarray] = {}

    def fn(img: np.ndarray) -> np.ndarray:
        if "cols" not in state or state["cols"].shape[0] != img.shape[1]:
            state["cols"] = rng.normal(0.0, stripe_sigma, img.shape[1])
        noisy = img.astype(np.float32) + state["cols"][None, :] + rng.normal(0.0, sigma, img.shape)
        return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)

    return fn


def oracle_clean(**_: Any) -> DenoiseFn:
    raise HarnessError("oracle_clean is fed by the runner, not called")  # pragma: no cover
