"""8-bit stripe models of the destriping literature, on [0, 1] images (the ``stripe8`` training kind)."""

from __future__ import annotations

from typing import Literal

import numpy as np

from tidy.errors import TidyError

StripeKind = Literal["column_offset", "column_gain_offset", "periodic", "mixed"]

STRIPE_KINDS: tuple[str, ...] = ("column_offset", "column_gain_offset", "periodic", "mixed")


def stripe_noise_8bit(img01: np.ndarray, kind: StripeKind, rng: np.random.Generator) -> np.ndarray:
    """Add a synthetic stripe pattern to a [0, 1] image (column vectors tiled down the rows).

    Kinds (parameters drawn from ``rng`` as in the papers):

    * ``"column_offset"``: y = x + s_j with Gaussian s_j ~ N(0, beta), beta ~ U(0.02, 0.08)
      (SNRCNN / ASCNet) or, half the time, uniform s_j ~ U(-beta, beta), beta ~ U(0.04, 0.10).
    * ``"column_gain_offset"``: y = x + A1_j + A2_j x + A3_j x^2 + A4_j x^3 with
      A_k,j ~ N(0, beta_k), beta_k ~ U(0.02, 0.12) (DestripeCycleGAN's polynomial column response).
    * ``"periodic"``: a random column profile repeating every 6..8 columns, amplitude
      beta ~ U(0.02, 0.08), plus weak random column offsets (ASCNet periodic stripes).
    * ``"mixed"``: column offsets N(0, beta), beta ~ U(0, 0.08), plus pixel noise
      sigma ~ U(0.02, 0.04) (ASCNet mixed noise).

    Args:
        img01: float [H, W] in [0, 1].
        kind: one of :data:`STRIPE_KINDS`.
        rng: source of randomness.

    Returns:
        float32 [H, W], clipped to [0, 1].
    """
    x = np.asarray(img01, dtype=np.float32)
    if x.ndim != 2:
        raise TidyError(f"noise: stripe_noise_8bit expects a 2-D [H, W] image, got shape {x.shape}")
    w = x.shape[1]
    if kind == "column_offset":
        if rng.random() < 0.5:
            s = rng.normal(0.0, rng.uniform(0.02, 0.08), w)
        else:
            b = rng.uniform(0.04, 0.10)
            s = rng.uniform(-b, b, w)
        y = x + s[None, :].astype(np.float32)
    elif kind == "column_gain_offset":
        a = [rng.normal(0.0, rng.uniform(0.02, 0.12), w).astype(np.float32)[None, :] for _ in range(4)]
        y = x + a[0] + a[1] * x + a[2] * x * x + a[3] * x * x * x
    elif kind == "periodic":
        period = int(rng.integers(6, 9))
        prof = rng.standard_normal(period)
        prof = (prof - prof.mean()) / max(prof.std(), 1e-6) * rng.uniform(0.02, 0.08)
        s = np.resize(prof, w) + rng.normal(0.0, 0.005, w)
        y = x + s[None, :].astype(np.float32)
    elif kind == "mixed":
        s = rng.normal(0.0, rng.uniform(0.0, 0.08), w)
        y = x + s[None, :].astype(np.float32)
        y = y + rng.normal(0.0, rng.uniform(0.02, 0.04), x.shape).astype(np.float32)
    else:
        raise TidyError(f"noise: unknown stripe kind {kind!r}; choose one of {list(STRIPE_KINDS)}")
    return np.clip(y, 0.0, 1.0).astype(np.float32)
