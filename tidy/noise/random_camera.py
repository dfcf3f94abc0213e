"""Random microbolometer cameras for training diversity: a varied :class:`NoiseConfig` per sample."""

from __future__ import annotations

import dataclasses

import numpy as np

from tidy.noise.camera import NoiseConfig, get_noise_config

DEFECT_TRAIN_DENSITY = (5e-4, 5e-3)
"""Range (log-uniform) of the dead + hot pixel density :func:`random_noise_config` draws for training."""


def random_noise_config(rng: np.random.Generator, presets: tuple[str, ...] | None = None,
                        defect_probability: float = 0.5) -> NoiseConfig:
    """A random camera for training diversity: a noisy preset, strength x0.3..3 (log-uniform),
    NETD 30..80 mK, drift model and NUC period varied; with ``defect_probability`` dense dead/hot
    pixels (density :data:`DEFECT_TRAIN_DENSITY`, far denser than the presets').

    Args:
        rng: source of randomness.
        presets: names to sample from (default: every preset but 'clean', indoor_severe twice as
            likely as each of the others).
    """
    names = presets or ("mild", "outdoor", "indoor_severe", "indoor_severe")
    cfg = get_noise_config(str(rng.choice(names)))
    cfg = cfg.scaled(float(np.exp(rng.uniform(np.log(0.3), np.log(3.0)))))
    changes: dict = {"netd_mk": float(rng.uniform(30.0, 80.0))}
    if rng.random() < 0.3:
        changes["drift_model"] = "random_walk"
        # Same spread after tau seconds: sigma_rw = sigma_gm / sqrt(tau).
        for k in ("drift_global", "drift_column", "drift_lowfreq"):
            changes[k] = float(getattr(cfg, k) / np.sqrt(cfg.drift_tau_s))
    changes["initial_time_since_nuc_s"] = float(rng.uniform(0.0, 3.0) * cfg.drift_tau_s)
    if cfg.nuc_period_s is not None and rng.random() < 0.5:
        changes["nuc_period_s"] = None
    if rng.random() < defect_probability:
        # Dense pixel defects. At the presets' densities a training crop holds one or two, far too
        # few for the PSNR loss to teach their removal, yet each defect is a corner that a KLT
        # tracker locks onto and keeps while the camera moves (a static track).
        density = float(np.exp(rng.uniform(np.log(DEFECT_TRAIN_DENSITY[0]), np.log(DEFECT_TRAIN_DENSITY[1]))))
        hot_share = float(rng.uniform(0.2, 0.8))
        changes["dead_fraction"] = density * (1.0 - hot_share)
        changes["hot_fraction"] = density * hot_share
    return dataclasses.replace(cfg, **changes)
