"""Denoiser choices for pipeline variants: name -> factory of a ``uint8 [H, W] -> uint8 [H, W]`` callable.

* ``none`` and the classical filters of :mod:`tidy.classical` (``median``, ``bilateral``, ``nlm``,
  ``gaussian``, ``wavelet``, ``destripe``, ``bm3d``, ``destripe_bm3d``).
* ``tidy``: the TIDY network through :class:`tidy.Denoiser` (params: ``model`` = a preset with
  shipped weights such as ``lite2`` (the default) or ``lite``, or a checkpoint path; ``backend`` = ``onnx`` or ``torch``).
* ``tidy_video``: temporal TIDY (:class:`tidy.video.VideoDenoiser`): the sequence's fixed pattern,
  estimated online from the frames in which the image moves, is removed before the TIDY network
  (params: those of ``tidy`` plus :class:`tidy.video.FpnConfig`'s fields). ``fpn_video``: the
  pattern estimate alone, no network (the ablation). Both keep state: one instance per stream.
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


def _classical(name: str) -> Callable[..., DenoiseFn]:
    def factory(**params: Any) -> DenoiseFn:
        from tidy import classical
        from tidy.errors import TidyError

        try:
            return classical.get(name, **params)
        except TidyError as exc:
            raise HarnessError(str(exc)) from None

    return factory


def _tidy(model: str | None = None, backend: str = "onnx", device: str = "cpu", **kw: Any) -> DenoiseFn:
    from tidy.errors import TidyError

    try:
        from tidy.denoiser import Denoiser

        den = Denoiser.from_pretrained(model, backend=backend, device=device, **kw)
    except TidyError as exc:
        raise HarnessError(f"variant 'tidy': {exc}") from None
    except ImportError as exc:
        raise HarnessError(f"variant 'tidy' is not available in this build ({exc})") from None
    return den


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


def _tidy_video(model: str | None = None, backend: str = "onnx", device: str = "cpu", threads: int | None = None,
                spin: bool | None = None, **fpn: Any) -> DenoiseFn:
    from tidy.video import VideoDenoiser

    kw = {k: v for k, v in (("threads", threads), ("spin", spin)) if v is not None}
    return VideoDenoiser(_tidy(model, backend, device, **kw), _fpn_config(fpn, "tidy_video"))


def _fpn_video(**fpn: Any) -> DenoiseFn:
    from tidy.video import VideoDenoiser

    return VideoDenoiser(None, _fpn_config(fpn, "fpn_video"))


def _add_noise(sigma: float = 8.0, stripe_sigma: float = 8.0, seed: int = 0) -> DenoiseFn:
    rng = np.random.default_rng(seed)
    state: dict[str, np.ndarray] = {}

    def fn(img: np.ndarray) -> np.ndarray:
        if "cols" not in state or state["cols"].shape[0] != img.shape[1]:
            state["cols"] = rng.normal(0.0, stripe_sigma, img.shape[1])
        noisy = img.astype(np.float32) + state["cols"][None, :] + rng.normal(0.0, sigma, img.shape)
        return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)

    return fn


def _oracle(**_: Any) -> DenoiseFn:
    raise HarnessError("oracle_clean is fed by the runner, not called")  # pragma: no cover


DENOISERS: dict[str, Callable[..., DenoiseFn]] = {
    "none": _classical("none"),
    "median": _classical("median"),
    "gaussian": _classical("gaussian"),
    "bilateral": _classical("bilateral"),
    "nlm": _classical("nlm"),
    "wavelet": _classical("wavelet"),
    "destripe": _classical("destripe"),
    "bm3d": _classical("bm3d"),
    "destripe_bm3d": _classical("destripe_bm3d"),
    "tidy": _tidy,
    "tidy_video": _tidy_video,
    "fpn_video": _fpn_video,
    "add_noise": _add_noise,
    "oracle_clean": _oracle,
}


def make_denoiser(name: str, params: dict[str, Any] | None = None) -> DenoiseFn:
    if name not in DENOISERS:
        raise HarnessError(f"unknown denoiser {name!r}; valid: {', '.join(sorted(DENOISERS))}")
    try:
        return DENOISERS[name](**(params or {}))
    except TypeError as exc:
        raise HarnessError(f"denoiser {name!r}: bad parameters ({exc})") from None
