"""The denoiser registry: every name a pipeline variant's ``denoiser:`` may use, in one table.

Three sources, merged by :func:`available_denoisers` (name -> ``"module:attr"``; a later source
cannot shadow an earlier name):

* the classical filters of :mod:`tidy.classical` (its ``CLASSICAL`` table, ``fn(img, **params)``).
  They belong to the denoiser library, which never imports the harness and must keep working
  without it (``tidy.classical.get``), so their names are read from there, not repeated here;
* :data:`BUILTIN_DENOISERS`, the harness's own (TIDY, temporal TIDY, the pattern estimate alone,
  the noise-free oracle, deliberate noise), each the path of a factory in
  :mod:`harness.stages.denoise`;
* plug-ins, the ``harness.denoisers`` entry points. A third party adds a denoiser by declaring, in
  its own package::

      [project.entry-points."harness.denoisers"]
      my_filter = "my_pkg.denoise:make_my_filter"

  where ``make_my_filter(**params)`` returns a callable ``uint8 [H, W] -> uint8 [H, W]`` (a class
  whose instances are callable will do). It is called once per stream with the variant's
  ``params``, so the callable may keep state across frames.

Names are listed without importing anything heavy; a factory is imported only when a denoiser is
made (:func:`make_denoiser`).

Example:
    >>> import numpy as np
    >>> den = make_denoiser("median", {"ksize": 3})
    >>> den(np.zeros((4, 4), np.uint8)).shape
    (4, 4)
"""

from __future__ import annotations

import inspect
from typing import Any

from harness.errors import HarnessError
from harness.plugins import check_registered, load_registered, registered
from harness.stages.denoise import DenoiseFn

BUILTIN_DENOISERS: dict[str, str] = {
    "tidy": "harness.stages.denoise:tidy_denoiser",
    "tidy_video": "harness.stages.denoise:tidy_video_denoiser",
    "fpn_video": "harness.stages.denoise:fpn_video_denoiser",
    "destripe_tidy": "harness.stages.denoise:destripe_tidy_denoiser",
    "add_noise": "harness.stages.denoise:add_noise_denoiser",
    "oracle_clean": "harness.stages.denoise:oracle_clean",
}

ENTRY_POINT_GROUP = "harness.denoisers"


def classical_denoisers() -> dict[str, str]:
    """The classical filters of :mod:`tidy.classical`, name -> ``"module:attr"``, in its order."""
    from tidy.classical import CLASSICAL

    return {name: f"{fn.__module__}:{fn.__name__}" for name, fn in CLASSICAL.items()}


def plugin_denoisers() -> dict[str, str]:
    """Installed ``harness.denoisers`` entry points whose names no built-in takes."""
    every, classical = available_denoisers(), classical_denoisers()
    return {k: v for k, v in every.items() if k not in classical and k not in BUILTIN_DENOISERS}


def available_denoisers() -> dict[str, str]:
    """Every denoiser name -> ``"module:attr"``: classical, the harness's own, then plug-ins."""
    return registered({**classical_denoisers(), **BUILTIN_DENOISERS}, ENTRY_POINT_GROUP)


def check_denoiser_name(name: str, where: str) -> None:
    """Raise a one-line :class:`HarnessError` naming ``where`` and the valid names when ``name``
    is not registered."""
    check_registered(available_denoisers(), name, "denoiser", where)


def make_denoiser(name: str, params: dict[str, Any] | None = None, where: str = "variant") -> DenoiseFn:
    """A ``uint8 [H, W] -> uint8 [H, W]`` callable for the denoiser ``name`` with ``params``.

    Classical filters get ``params`` bound (checked against the filter's signature now, not at the
    first frame); the harness's own denoisers and plug-ins are built by their factory.
    """
    params = dict(params or {})
    factory = load_registered(available_denoisers(), name, "denoiser", where)
    if name in classical_denoisers():
        from tidy.classical import get

        try:
            inspect.signature(factory).bind(None, **params)
        except TypeError as exc:
            raise HarnessError(f"{where}: denoiser {name!r}: bad parameters ({exc})") from None
        return get(name, **params)
    try:
        return factory(**params)
    except TypeError as exc:
        raise HarnessError(f"{where}: denoiser {name!r}: bad parameters ({exc})") from None
