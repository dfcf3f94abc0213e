"""Training and validation pairs for TIDY: (noisy, clean) images made on the fly.

Sources of clean images
    Folders of single-channel PNG/TIFF images, 8-bit (tone-mapped, e.g. ``clean/roadscene``) or
    16-bit (raw radiometric counts), optionally synthetic raw renders
    (:func:`render_synthetic_clean`, from the world of :mod:`tidy.sim`), and real paired folders in the
    SCaN-TIR layout (``left_clean/``, ``right_noisy/``, same file names).

Held-out split (fixed, by file)
    A clean image is held out when ``int(sha1(file name).hexdigest(), 16) % 10 == 0`` (the bare
    file name, e.g. ``FLIR_00006.png``; :func:`is_held_out`). The rule does not depend on the
    order or number of files, so adding images never moves an old one across the split. On
    ``../shared/data/thermal/clean`` it holds out 27 of 221 RoadScene and 6 of 100 INFRARED100
    images; the list is committed in ``tidy/data_split.json`` (and a test checks the rule still
    reproduces it). Training never sees a held-out file (:func:`split_files`).

Noise kinds (one per training sample, drawn with the probabilities of ``noise_mix``)
    ``raw16``    the microbolometer model of :mod:`tidy.noise`. An 8-bit clean crop is mapped to
                 a plausible scene temperature range (indoor: 2-8 K span around 18-30 C; outdoor:
                 8-40 K span around -5..35 C), converted to raw counts with
                 :func:`tidy.radiometry.celsius_to_raw`, and a fresh :class:`SimulatedCamera` of
                 the crop's size with :func:`tidy.noise.random_noise_config` adds the noise at a
                 random time since the last NUC. A 16-bit clean image is used as raw counts
                 directly. Both raw images are then tone-mapped with the SAME linear mapping
                 (:func:`tonemap_pair`): the 0.5/99.5 percentiles of the *noisy* raw crop, by
                 default. Why one mapping: if clean and noisy were tone-mapped separately
                 (e.g. Fieldscale on each) the pair would differ by a tone curve as well as by the
                 noise, and the network would have to learn to guess the clean image's curve.
                 Why from the noisy image: that is the only image available at inference, so the
                 input's tone statistics match what the deployed model sees, and the target is the
                 clean scene in that same tone space. ``tone_source="clean"`` is the alternative.
                 (At inference the Denoiser tone-maps 16-bit input with Fieldscale, a local,
                 non-linear curve; a linear curve at training time is a known mismatch, softened
                 by the random scene ranges; see ``tidy/weights/README.md``.)
    ``stripe8``  the 8-bit destriping-paper models (:func:`tidy.noise.stripe_noise_8bit`, kinds
                 column_offset, column_gain_offset, periodic, mixed) on [0, 1], then weak row
                 offsets (p = 0.5) and Gaussian pixel noise with sigma ~ U(0, 0.03).
    ``wide8``    the wide family of TIDY-lite v2 (:mod:`tidy.noise.wide`): low contrast, pattern
                 strength from 1 % to 2x the scene's spread, five column-offset spectra, column and
                 pixel gain, row offsets, shading, defects, Gaussian or Poisson-Gaussian noise.
    ``gaussian`` additive Gaussian noise, sigma ~ U(2, 30) / 255.
    ``clean``    the clean crop itself as input, so the model learns to leave clean images alone.
    ``paired``   a crop of a real pair from the SCaN-TIR-layout folders (when given).

Augmentation
    Random crops and horizontal/vertical flips (applied to the clean crop before the noise, so
    stripes stay column-oriented). No 90-degree rotations: readout stripes of real
    microbolometers run along columns (with weaker row stripes); rotating would turn them into
    strong row stripes, a pattern real sensors rarely show, and dilute the training signal.

Determinism
    Sample ``i`` of a :class:`TrainingPairs` stream depends only on ``(seed, i)``
    (``np.random.default_rng([seed, i])``), so a resumed or distributed run draws exactly the
    samples of an uninterrupted one (the trainer assigns indices per step and rank).

Validation (:class:`ValidationSet`)
    Fixed noisy images from the held-out files for the benchmark presets of
    :data:`BENCHMARK_PRESETS` (``gaussian15``: sigma 15/255; ``stripes``: column offsets + column
    gain + weaker row offsets + pixel noise; ``indoor_severe``: the 16-bit preset of
    :mod:`tidy.noise` on an indoor 6 K scene span, tone-mapped as above), each generated with a
    seed derived from the file name and preset name (:func:`benchmark_noisy`), so the set is
    identical across runs, machines and orders of files.

Shapes: images are 2-D ``[H, W]`` uint8 (or uint16 raw); the torch datasets return float32
tensors ``[1, h, w]`` in [0, 1] as ``(noisy, clean)``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
import torch
from torch.utils.data import Dataset

from tidy.errors import TidyError

IMAGE_EXTENSIONS = (".png", ".tif", ".tiff")
HOLDOUT_MODULO = 10
SPLIT_RULE = "held out iff int(sha1(file_name).hexdigest(), 16) % 10 == 0 (bare file name)"
NOISE_KINDS = ("raw16", "stripe8", "wide8", "gaussian", "clean", "paired")
DEFAULT_NOISE_MIX = {"raw16": 0.5, "stripe8": 0.3, "gaussian": 0.15, "clean": 0.05}
BENCHMARK_PRESETS = ("gaussian15", "stripes", "indoor_severe")
VALIDATION_PRESETS = BENCHMARK_PRESETS + ("gaussian2", "wide8")
"""Every preset :func:`benchmark_pair` knows: the three benchmarks, ``gaussian2`` (sigma 2/255, the
nearly clean frames the network sees after the temporal correction of :mod:`tidy.video`) and
``wide8`` (one fixed draw of :mod:`tidy.noise.wide` per image, the v2 training family)."""
STRIPE_KINDS = ("column_offset", "column_gain_offset", "periodic", "mixed")
SPLIT_FILE = Path(__file__).with_name("data_split.json")


# --------------------------------------------------------------------------------------------
# Files and the held-out split
# --------------------------------------------------------------------------------------------


def is_held_out(path: str | Path, modulo: int = HOLDOUT_MODULO) -> bool:
    """True when the file (by bare name) belongs to the fixed held-out split (see module doc)."""
    name = Path(path).name
    return int(hashlib.sha1(name.encode("utf-8")).hexdigest(), 16) % modulo == 0


def list_images(folders: Iterable[str | Path]) -> list[Path]:
    """All images (png/tif/tiff) directly inside each folder, sorted by name per folder.

    Raises :class:`TidyError` for a missing folder or a folder without images.
    """
    out: list[Path] = []
    for folder in folders:
        d = Path(folder).expanduser()
        if not d.is_dir():
            raise TidyError(f"{d}: image folder not found")
        files = sorted(p for p in d.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS and p.is_file())
        if not files:
            raise TidyError(f"{d}: no .png/.tif images in folder")
        out.extend(files)
    return out


def split_files(files: Sequence[str | Path], modulo: int = HOLDOUT_MODULO) -> tuple[list[Path], list[Path]]:
    """``(train, held_out)`` by the fixed file-name rule; both keep the input order."""
    train, held = [], []
    for f in files:
        (held if is_held_out(f, modulo) else train).append(Path(f))
    return train, held


def held_out_files(folders: Iterable[str | Path], modulo: int = HOLDOUT_MODULO) -> list[Path]:
    """The held-out clean images of the given folders (what benchmarks evaluate on)."""
    return split_files(list_images(folders), modulo)[1]


def committed_split() -> dict:
    """The committed split list (``tidy/data_split.json``): folder name -> held-out file names."""
    return json.loads(SPLIT_FILE.read_text())


def load_image(path: str | Path) -> np.ndarray:
    """A single-channel image as a 2-D uint8 or uint16 array (colour files: first channel)."""
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise TidyError(f"{path}: cannot read image (missing or corrupt)")
    if img.ndim == 3:
        img = img[..., 0]
    if img.dtype not in (np.uint8, np.uint16):
        raise TidyError(f"{path}: unsupported image dtype {img.dtype} (need 8- or 16-bit)")
    return np.ascontiguousarray(img)


# --------------------------------------------------------------------------------------------
# Noise synthesis on one crop
# --------------------------------------------------------------------------------------------


def _seed_of(*parts: object) -> int:
    """A stable 63-bit seed from strings/ints (independent of Python's hash randomisation)."""
    h = hashlib.sha1("|".join(str(p) for p in parts).encode("utf-8")).hexdigest()
    return int(h[:16], 16) & ((1 << 63) - 1)


def sample_scene_range(rng: np.random.Generator) -> tuple[float, float]:
    """A random scene temperature range ``(lo_C, hi_C)``: indoor (p=0.5) or outdoor."""
    if rng.random() < 0.5:  # indoor: low contrast
        centre, span = rng.uniform(18.0, 30.0), rng.uniform(2.0, 8.0)
    else:  # outdoor: wider span, any season
        centre, span = rng.uniform(-5.0, 35.0), rng.uniform(8.0, 40.0)
    return centre - span / 2, centre + span / 2


def u8_to_raw(img_u8: np.ndarray, lo_c: float, hi_c: float) -> np.ndarray:
    """Map an 8-bit image linearly onto ``[lo_c, hi_c]`` Celsius, then to raw counts (uint16)."""
    from tidy.radiometry import celsius_to_raw

    t = lo_c + (img_u8.astype(np.float64) / 255.0) * (hi_c - lo_c)
    return np.clip(np.round(celsius_to_raw(t)), 0, 65535).astype(np.uint16)


def tonemap_pair(
    clean_raw: np.ndarray,
    noisy_raw: np.ndarray,
    source: str = "noisy",
    lo_pct: float = 0.5,
    hi_pct: float = 99.5,
    align_dc: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Tone-map a raw pair to 8-bit with ONE linear mapping; returns ``(clean_u8, noisy_u8)``.

    The range is the ``lo_pct``/``hi_pct`` percentiles of the noisy (``source="noisy"``) or the
    clean (``source="clean"``) raw image, applied to both with :func:`tidy.tonemap.fixed_range`.
    ``align_dc``: first shift the clean raw image by ``median(noisy) - median(clean)``. A global
    offset drift cannot be seen in a single frame (a warmer scene looks the same), so the target
    keeps the noisy frame's overall level and the network is asked to remove only what is
    observable: stripes, fixed pattern, shading and temporal noise. Without it, a drift of +80
    counts on a 300-count indoor scene would darken (and clip) the target by a quarter of the range.
    """
    from tidy.tonemap import fixed_range

    if source not in ("noisy", "clean"):
        raise TidyError(f"tidy/data.py: tone_source must be 'noisy' or 'clean', got {source!r}")
    clean_f = clean_raw.astype(np.float64)
    noisy_f = noisy_raw.astype(np.float64)
    if align_dc:
        clean_f = clean_f + (float(np.median(noisy_f)) - float(np.median(clean_f)))
    ref = noisy_f if source == "noisy" else clean_f
    lo, hi = np.percentile(ref, [lo_pct, hi_pct])
    if hi <= lo:  # flat crop: any non-empty range keeps fixed_range well defined
        hi = lo + 1.0
    return fixed_range(clean_f, float(lo), float(hi)), fixed_range(noisy_f, float(lo), float(hi))


def to_u8(img01: np.ndarray) -> np.ndarray:
    """[0, 1] float -> uint8 with rounding and clipping (the network's input quantisation)."""
    return np.clip(np.round(np.asarray(img01, dtype=np.float64) * 255.0), 0, 255).astype(np.uint8)


def synth_raw16(
    clean: np.ndarray,
    rng: np.random.Generator,
    config=None,
    scene_range: tuple[float, float] | None = None,
    t_s: float = 0.0,
    tone_source: str = "noisy",
) -> tuple[np.ndarray, np.ndarray]:
    """16-bit microbolometer noise on one crop; returns ``(clean_u8, noisy_u8)``, both [H, W].

    ``clean``: uint8 (mapped to raw through ``scene_range``, random when None) or uint16 raw.
    ``config``: a :class:`tidy.noise.NoiseConfig` or preset name (random when None).
    ``t_s``: camera time of the (first and only) frame; the time since the last NUC at that
    frame is the config's ``initial_time_since_nuc_s`` (randomised by ``random_noise_config``).
    """
    from tidy.noise import SimulatedCamera, random_noise_config

    if clean.dtype == np.uint8:
        lo, hi = scene_range if scene_range is not None else sample_scene_range(rng)
        clean_raw = u8_to_raw(clean, lo, hi)
    else:
        clean_raw = clean.astype(np.uint16, copy=False)
    if config is None:
        config = random_noise_config(rng)
    h, w = clean_raw.shape
    cam = SimulatedCamera(config, h, w, seed=int(rng.integers(0, 2**31 - 1)))
    noisy_raw = cam.apply(clean_raw, t_s)
    return tonemap_pair(clean_raw, noisy_raw, source=tone_source)


def row_offsets(h: int, w: int, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Row stripes: one Gaussian offset per row (std ``sigma`` on [0, 1]), tiled along the row."""
    return np.repeat(rng.normal(0.0, sigma, size=(h, 1)), w, axis=1)


def synth_stripe8(clean_u8: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """8-bit stripe models (random kind) + optional row stripes + pixel noise; ``(clean, noisy)`` u8."""
    from tidy.noise import stripe_noise_8bit

    x = clean_u8.astype(np.float64) / 255.0
    kind = STRIPE_KINDS[int(rng.integers(len(STRIPE_KINDS)))]
    y = np.asarray(stripe_noise_8bit(x, kind, rng), dtype=np.float64)
    if rng.random() < 0.5:
        y = y + row_offsets(*y.shape, sigma=rng.uniform(0.0, 0.02), rng=rng)
    y = y + rng.normal(0.0, rng.uniform(0.0, 0.03), size=y.shape)
    return clean_u8, to_u8(y)


def synth_gaussian(clean_u8: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Additive Gaussian noise with sigma ~ U(2, 30)/255; ``(clean, noisy)`` u8."""
    sigma = rng.uniform(2.0, 30.0) / 255.0
    x = clean_u8.astype(np.float64) / 255.0
    return clean_u8, to_u8(x + rng.normal(0.0, sigma, size=x.shape))


# Benchmark presets: fixed parameters (not random strengths) so the numbers are interpretable.
STRIPES_PRESET = dict(column_offset=0.04, column_gain=0.04, row_offset=0.015, pixel_sigma=0.02)
"""The ``stripes`` benchmark on [0, 1]: y = (1 + g_col) * x + o_col + r_row + n, with
g_col ~ N(0, 0.04), o_col ~ N(0, 0.04) (about 10/255), r_row ~ N(0, 0.015), n ~ N(0, 0.02)."""
INDOOR_SEVERE_RANGE = (20.0, 26.0)
"""Scene range (Celsius) onto which 8-bit images are mapped for the ``indoor_severe`` benchmark."""


def benchmark_noisy(clean: np.ndarray, preset: str, seed: int | str) -> np.ndarray:
    """The fixed noisy version of a clean image for a benchmark preset; uint8 [H, W].

    ``clean``: uint8 [H, W]. ``seed``: an int or a string (e.g. the file name); the noise is a
    deterministic function of (preset, seed) and the image. Presets: :data:`BENCHMARK_PRESETS`.
    For ``indoor_severe`` the clean reference is itself re-quantised through the raw path; use
    :func:`benchmark_pair` to get the matching clean image.
    """
    return benchmark_pair(clean, preset, seed)[1]


def benchmark_pair(clean: np.ndarray, preset: str, seed: int | str) -> tuple[np.ndarray, np.ndarray]:
    """``(clean_u8, noisy_u8)`` for a benchmark preset (see :func:`benchmark_noisy`)."""
    if clean.ndim != 2 or clean.dtype != np.uint8:
        raise TidyError(f"tidy/data.py: benchmark images must be uint8 [H, W], got {clean.dtype} {clean.shape}")
    rng = np.random.default_rng(_seed_of("benchmark", preset, seed))
    x = clean.astype(np.float64) / 255.0
    h, w = clean.shape
    if preset == "gaussian15":
        return clean, to_u8(x + rng.normal(0.0, 15.0 / 255.0, size=x.shape))
    if preset == "stripes":
        p = STRIPES_PRESET
        g = rng.normal(0.0, p["column_gain"], size=(1, w))
        o = rng.normal(0.0, p["column_offset"], size=(1, w))
        y = (1.0 + g) * x + o + row_offsets(h, w, p["row_offset"], rng) + rng.normal(0.0, p["pixel_sigma"], (h, w))
        return clean, to_u8(y)
    if preset == "indoor_severe":
        return synth_raw16(
            clean, rng, config="indoor_severe", scene_range=INDOOR_SEVERE_RANGE)
    if preset == "gaussian2":
        return clean, to_u8(x + rng.normal(0.0, 2.0 / 255.0, size=x.shape))
    if preset == "wide8":
        from tidy.noise.wide import synth_wide8

        return synth_wide8(clean, rng)
    raise TidyError(f"tidy/data.py: unknown benchmark preset {preset!r}; choose one of {list(VALIDATION_PRESETS)}")


# --------------------------------------------------------------------------------------------
# Crops and flips
# --------------------------------------------------------------------------------------------


def random_crop_box(h: int, w: int, crop: int, rng: np.random.Generator) -> tuple[int, int]:
    """Top-left corner of a random ``crop`` x ``crop`` window inside ``h`` x ``w``."""
    if h < crop or w < crop:
        raise TidyError(f"tidy/data.py: image {h}x{w} is smaller than the crop {crop}")
    return int(rng.integers(0, h - crop + 1)), int(rng.integers(0, w - crop + 1))


def random_flips(rng: np.random.Generator, flips: bool) -> tuple[bool, bool]:
    """(flip up-down, flip left-right), each with p = 0.5 when ``flips``."""
    if not flips:
        return False, False
    return bool(rng.random() < 0.5), bool(rng.random() < 0.5)


def apply_flips(img: np.ndarray, ud: bool, lr: bool) -> np.ndarray:
    if ud:
        img = img[::-1]
    if lr:
        img = img[:, ::-1]
    return np.ascontiguousarray(img)


def _to_tensor(img_u8: np.ndarray) -> torch.Tensor:
    if img_u8.dtype == np.uint8:
        x = img_u8.astype(np.float32) / 255.0
    else:
        x = img_u8.astype(np.float32) / 65535.0
    return torch.from_numpy(x)[None]


# --------------------------------------------------------------------------------------------
# Datasets
# --------------------------------------------------------------------------------------------


def pair_names(root: str | Path) -> list[str]:
    """File names present in both ``root/left_clean`` and ``root/right_noisy`` (SCaN-TIR layout)."""
    root = Path(root).expanduser()
    lc, rn = root / "left_clean", root / "right_noisy"
    for d in (lc, rn):
        if not d.is_dir():
            raise TidyError(f"{d}: paired folder needs left_clean/ and right_noisy/ (SCaN-TIR layout)")
    left = {p.name for p in lc.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS}
    right = {p.name for p in rn.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS}
    names = sorted(left & right)
    if not names:
        raise TidyError(f"{root}: no file name present in both left_clean/ and right_noisy/")
    return names


class PairedFolderDataset(Dataset):
    """Real pairs in the SCaN-TIR layout: ``root/left_clean/NAME`` and ``root/right_noisy/NAME``.

    ``__getitem__(i)`` returns ``(noisy, clean)`` float32 ``[1, h, w]`` in [0, 1]; with ``crop``
    the same random window (and flips) of both, seeded by ``(seed, i)``; without, full images.
    16-bit pairs are tone-mapped to 8-bit with one mapping from the noisy image (:func:`tonemap_pair`).
    """

    def __init__(self, roots: Sequence[str | Path] | str | Path, crop: int | None = None, flips: bool = True,
                 seed: int = 0, names: Sequence[tuple[Path, str]] | None = None) -> None:
        if isinstance(roots, (str, Path)):
            roots = [roots]
        self.items = list(names) if names is not None else [(Path(r), n) for r in roots for n in pair_names(r)]
        self.crop, self.flips, self.seed = crop, flips, seed

    def __len__(self) -> int:
        return len(self.items)

    def load_pair(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        root, name = self.items[i]
        clean, noisy = load_image(root / "left_clean" / name), load_image(root / "right_noisy" / name)
        if clean.shape != noisy.shape:
            raise TidyError(f"{root}/{name}: clean {clean.shape} and noisy {noisy.shape} sizes differ")
        if clean.dtype != noisy.dtype:
            raise TidyError(f"{root}/{name}: clean {clean.dtype} and noisy {noisy.dtype} bit depths differ")
        if clean.dtype == np.uint16:
            clean, noisy = tonemap_pair(clean, noisy)
        return clean, noisy

    def sample(self, i: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``(clean_u8, noisy_u8)`` crop of pair ``i`` with the window/flips drawn from ``rng``."""
        clean, noisy = self.load_pair(i)
        if self.crop:
            y, x = random_crop_box(*clean.shape, self.crop, rng)
            clean = clean[y : y + self.crop, x : x + self.crop]
            noisy = noisy[y : y + self.crop, x : x + self.crop]
        ud, lr = random_flips(rng, self.flips)
        return apply_flips(clean, ud, lr), apply_flips(noisy, ud, lr)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        clean, noisy = self.sample(i, np.random.default_rng([self.seed, i]))
        return _to_tensor(noisy), _to_tensor(clean)


@dataclass
class PairSource:
    """What :class:`TrainingPairs` draws from (plain data; built by :func:`build_training_pairs`)."""

    images: list[np.ndarray]
    """Clean training images, uint8 or uint16 [H, W] (never a held-out file)."""
    names: list[str] = field(default_factory=list)
    paired: PairedFolderDataset | None = None


class TrainingPairs(Dataset):
    """An endless, index-addressed stream of synthetic (and optionally real) training pairs.

    ``__getitem__(i)`` draws sample ``i`` from ``np.random.default_rng([seed, i])``: pick a clean
    image, a random ``crop`` window and flips, a noise kind from ``noise_mix``, and make the noise
    on the crop only (cheap). Returns ``(noisy, clean)`` float32 ``[1, crop, crop]`` in [0, 1].
    ``len()`` is a nominal 2**62 (the trainer addresses samples by step and rank).
    """

    def __init__(self, source: PairSource, crop: int = 128, noise_mix: dict[str, float] | None = None,
                 flips: bool = True, seed: int = 0, tone_source: str = "noisy",
                 wide8: dict[str, Any] | None = None) -> None:
        if not source.images and source.paired is None:
            raise TidyError("tidy/data.py: no clean training images and no paired folders")
        mix = dict(DEFAULT_NOISE_MIX if noise_mix is None else noise_mix)
        bad = sorted(set(mix) - set(NOISE_KINDS))
        if bad:
            raise TidyError(f"tidy/data.py: unknown noise kind(s) {bad} in noise_mix; valid: {list(NOISE_KINDS)}")
        if any(v < 0 for v in mix.values()) or sum(mix.values()) <= 0:
            raise TidyError(f"tidy/data.py: noise_mix weights must be >= 0 with a positive sum, got {mix}")
        if mix.get("paired", 0) > 0 and source.paired is None:
            raise TidyError("tidy/data.py: noise_mix has 'paired' > 0 but no paired folders are configured")
        if not source.images and any(v > 0 for k, v in mix.items() if k != "paired"):
            raise TidyError("tidy/data.py: noise_mix uses synthetic kinds but there are no clean images")
        small = [n for n, im in zip(source.names or [""] * len(source.images), source.images)
                 if min(im.shape) < crop]
        if small:
            raise TidyError(f"tidy/data.py: {len(small)} clean image(s) smaller than crop {crop}, e.g. {small[0]}")
        if tone_source not in ("noisy", "clean"):
            raise TidyError(f"tidy/data.py: tone_source must be 'noisy' or 'clean', got {tone_source!r}")
        self.source, self.crop, self.flips, self.seed, self.tone_source = source, crop, flips, seed, tone_source
        from tidy.noise.wide import wide_noise_config

        self.wide8 = wide_noise_config(wide8)
        self.kinds = [k for k in NOISE_KINDS if mix.get(k, 0) > 0]
        w = np.array([mix[k] for k in self.kinds], dtype=np.float64)
        self.probs = w / w.sum()

    def __len__(self) -> int:
        return 2**62

    def sample(self, i: int) -> tuple[np.ndarray, np.ndarray, str]:
        """``(clean_u8, noisy_u8, kind)`` of sample ``i`` as [crop, crop] uint8 arrays."""
        rng = np.random.default_rng([self.seed, i])
        kind = self.kinds[int(rng.choice(len(self.kinds), p=self.probs))]
        if kind == "paired":
            j = int(rng.integers(len(self.source.paired)))
            clean, noisy = self.source.paired.sample(j, rng)
            return clean, noisy, kind
        img = self.source.images[int(rng.integers(len(self.source.images)))]
        y, x = random_crop_box(*img.shape, self.crop, rng)
        crop = apply_flips(img[y : y + self.crop, x : x + self.crop], *random_flips(rng, self.flips))
        if kind == "raw16":
            clean, noisy = synth_raw16(crop, rng, tone_source=self.tone_source)
        else:
            if crop.dtype != np.uint8:  # a 16-bit source image for an 8-bit kind: tone-map it first
                crop = tonemap_pair(crop, crop, source="clean")[0]
            if kind == "stripe8":
                clean, noisy = synth_stripe8(crop, rng)
            elif kind == "wide8":
                from tidy.noise.wide import synth_wide8

                clean, noisy = synth_wide8(crop, rng, self.wide8)
            elif kind == "gaussian":
                clean, noisy = synth_gaussian(crop, rng)
            else:  # clean
                clean, noisy = crop, crop.copy()
        return clean, noisy, kind

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        clean, noisy, _ = self.sample(int(i))
        return _to_tensor(noisy), _to_tensor(clean)

    def batch(self, indices: Sequence[int]) -> tuple[torch.Tensor, torch.Tensor]:
        """Stacked ``(noisy, clean)`` ``[B, 1, crop, crop]`` for the given sample indices."""
        pairs = [self[i] for i in indices]
        return torch.stack([p[0] for p in pairs]), torch.stack([p[1] for p in pairs])


def render_synthetic_clean(frames: int, scenes: Sequence[str], seed: int = 0,
                           width: int = 640, height: int = 512) -> list[np.ndarray]:
    """Clean raw uint16 frames from the synthetic thermal world (:mod:`tidy.sim`).

    ``frames`` frames in total, spread over ``scenes`` (every 10th frame at 30 frames/s of a
    circle path; scene ``k`` painted with ``seed + k``).
    """
    if frames <= 0:
        return []
    from tidy.sim.world import SimWorld

    out: list[np.ndarray] = []
    per = -(-frames // max(1, len(scenes)))
    for k, scene in enumerate(scenes):
        world = SimWorld(scene=scene, trajectory="circle", seed=seed + k, width=width, height=height)
        out += world.clean_frames(min(per, frames - len(out)), fps=30.0, every=10)
        if len(out) >= frames:
            break
    return out


def build_training_pairs(
    clean_dirs: Sequence[str | Path],
    paired_dirs: Sequence[str | Path] = (),
    crop: int = 128,
    noise_mix: dict[str, float] | None = None,
    flips: bool = True,
    seed: int = 0,
    tone_source: str = "noisy",
    synthetic_frames: int = 0,
    synthetic_scenes: Sequence[str] = ("corridor", "atrium", "room"),
    holdout_modulo: int = HOLDOUT_MODULO,
    wide8: dict[str, Any] | None = None,
) -> tuple[TrainingPairs, dict]:
    """The training stream over the TRAIN part of ``clean_dirs`` plus a plain-data description.

    The description (folders, file counts, split rule, held-out names, noise mix) goes into
    checkpoints and model cards.
    """
    files = list_images(clean_dirs) if clean_dirs else []
    train, held = split_files(files, holdout_modulo)
    images = [load_image(f) for f in train]
    names = [str(f) for f in train]
    synth = render_synthetic_clean(synthetic_frames, synthetic_scenes, seed=seed)
    images += synth
    names += [f"synthetic:{i}" for i in range(len(synth))]
    paired = None
    paired_items: list[tuple[Path, str]] = []
    if paired_dirs:
        # The same file-name rule holds out real pairs too.
        for r in paired_dirs:
            paired_items += [(Path(r), n) for n in pair_names(r) if not is_held_out(n, holdout_modulo)]
        paired = PairedFolderDataset([], crop=crop, flips=flips, seed=seed, names=paired_items)
    mix = dict(DEFAULT_NOISE_MIX if noise_mix is None else noise_mix)
    ds = TrainingPairs(PairSource(images, names, paired), crop=crop, noise_mix=mix, flips=flips,
                       seed=seed, tone_source=tone_source, wide8=wide8)
    desc = {
        "clean_dirs": [str(d) for d in clean_dirs],
        "paired_dirs": [str(d) for d in paired_dirs],
        "files_total": len(files),
        "files_train": len(train),
        "files_held_out": len(held),
        "held_out": [f.name for f in held],
        "paired_train": len(paired_items),
        "synthetic_frames": len(synth),
        "split_rule": SPLIT_RULE.replace("% 10", f"% {holdout_modulo}"),
        "noise_mix": mix,
        "wide8": dict(wide8 or {}),
        "crop": crop,
        "flips": flips,
        "rotations": False,
        "tone_source": tone_source,
    }
    return ds, desc


@dataclass
class ValidationItem:
    name: str
    preset: str
    clean: np.ndarray
    """uint8 [H, W]"""
    noisy: np.ndarray
    """uint8 [H, W]"""


class ValidationSet:
    """Deterministic validation images: per held-out file and benchmark preset, one fixed pair.

    ``crop``: centre crop side (None = full image); ``max_files``: evenly spaced subset of the
    held-out files (None = all). Items are ordered by preset, then file.
    """

    def __init__(self, files: Sequence[str | Path], presets: Sequence[str] = BENCHMARK_PRESETS,
                 crop: int | None = None, max_files: int | None = None) -> None:
        files = [Path(f) for f in files]
        if max_files is not None and len(files) > max_files:
            idx = np.linspace(0, len(files) - 1, max_files).round().astype(int)
            files = [files[i] for i in idx]
        bad = [p for p in presets if p not in VALIDATION_PRESETS]
        if bad:
            raise TidyError(f"tidy/data.py: unknown validation preset(s) {bad}; choose from {list(VALIDATION_PRESETS)}")
        self.files, self.presets, self.crop = files, list(presets), crop
        self.items: list[ValidationItem] = []
        images: list[np.ndarray] = []
        self.images = images
        """The (centre-cropped) clean images, in file order, as the presets saw them."""
        for f in files:
            img = load_image(f)
            if img.dtype != np.uint8:
                img = tonemap_pair(img, img, source="clean")[0]
            if crop:
                h, w = img.shape
                c = min(crop, h, w)
                y0, x0 = (h - c) // 2, (w - c) // 2
                img = img[y0 : y0 + c, x0 : x0 + c]
            images.append(np.ascontiguousarray(img))
        for preset in self.presets:
            for f, img in zip(files, images):
                clean, noisy = benchmark_pair(img, preset, f.name)
                self.items.append(ValidationItem(f.name, preset, clean, noisy))

    def __len__(self) -> int:
        return len(self.items)

    def describe(self) -> dict:
        return {"files": [f.name for f in self.files], "presets": self.presets, "crop": self.crop,
                "items": len(self.items)}
