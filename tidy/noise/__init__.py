"""Synthetic thermal noise: the families the denoiser trains on and the families kept apart as evidence.

Training families (:mod:`tidy.data` draws its training and validation pairs from them):

* :mod:`tidy.noise.camera`: the uncooled microbolometer model on raw counts
  (:class:`SimulatedCamera`, :class:`NoiseConfig`, :data:`NOISE_PRESETS`);
* :mod:`tidy.noise.random_camera`: random cameras of that model for training diversity
  (:func:`random_noise_config`);
* :mod:`tidy.noise.stripes`: the 8-bit stripe models of the destriping literature
  (:func:`stripe_noise_8bit`);
* :mod:`tidy.noise.wide`: the wide 8-bit family ``wide8`` (:func:`~tidy.noise.wide.synth_wide8`).

Evidence families, never trained on, each written apart from the training families and from
each other, so that a score on them is not a score on the training distribution:

* :mod:`tidy.noise.independent`: an independent raw-count camera (the synthetic world's
  ``indep_v1`` presets);
* :mod:`tidy.noise.heldout`: the held-out 8-bit families ``readout`` and ``lowcontrast``;
* :mod:`tidy.noise.real_pattern`: the column patterns of real stripe-noisy images moved onto
  clean images;
* :mod:`tidy.noise.video_pattern`: a static pattern plus per-frame noise for the real-footage
  streams of :mod:`tidy.video_real`.

The import-linter contracts in ``pyproject.toml`` keep the two sides apart: no evidence family
imports a training family, :mod:`tidy.data` or :mod:`tidy.train`, none of those imports an
evidence family, and the evidence families import nothing of each other. This package's own
namespace holds the camera and stripe names only (``from tidy.noise import SimulatedCamera``).
"""

from tidy.noise.camera import (
    LOWFREQ_MODES,
    NOISE_PRESETS,
    DriftModel,
    NoiseConfig,
    SimulatedCamera,
    drift_std_since_nuc,
    drift_step,
    get_noise_config,
)
from tidy.noise.random_camera import DEFECT_TRAIN_DENSITY, random_noise_config
from tidy.noise.stripes import STRIPE_KINDS, StripeKind, stripe_noise_8bit

__all__ = [
    "DEFECT_TRAIN_DENSITY",
    "LOWFREQ_MODES",
    "NOISE_PRESETS",
    "STRIPE_KINDS",
    "DriftModel",
    "NoiseConfig",
    "SimulatedCamera",
    "StripeKind",
    "drift_std_since_nuc",
    "drift_step",
    "get_noise_config",
    "random_noise_config",
    "stripe_noise_8bit",
]
