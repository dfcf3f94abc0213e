"""Training and validation pairs for TIDY: (noisy, clean) images made on the fly.

One module per step of the data path:

* :mod:`tidy.data.files`: the clean-image folders and one image as a 2-D array;
* :mod:`tidy.data.splits`: the fixed held-out split by file name (``tidy/data_split.json``);
* :mod:`tidy.data.augment`: a random crop window and flips;
* :mod:`tidy.data.synth`: the synthetic noise of one crop (``raw16``, ``stripe8``, ``gaussian``);
* :mod:`tidy.data.eight_bit`: one linear tone map for a raw pair, rounding to 8 bits;
* :mod:`tidy.data.benchmark`: fixed benchmark pairs per clean image and preset;
* :mod:`tidy.data.paired`: real pairs from SCaN-TIR-layout folders;
* :mod:`tidy.data.training`: the endless, index-addressed training stream;
* :mod:`tidy.data.validation`: the fixed validation set from the held-out files;
* :mod:`tidy.data.tensors`: an image as the network's input tensor.

The noise models themselves live in :mod:`tidy.noise`; this package only draws training
families from it (an import-linter contract keeps the evidence families out of it).

Shapes: images are 2-D ``[H, W]`` uint8 (or uint16 raw); the torch datasets return float32
tensors ``[1, h, w]`` in [0, 1] as ``(noisy, clean)``.
"""

from tidy.data.augment import apply_flips, random_crop_box, random_flips
from tidy.data.benchmark import (
    BENCHMARK_PRESETS,
    INDOOR_SEVERE_RANGE,
    STRIPES_PRESET,
    VALIDATION_PRESETS,
    benchmark_noisy,
    benchmark_pair,
)
from tidy.data.eight_bit import to_u8, tonemap_pair
from tidy.data.files import IMAGE_EXTENSIONS, list_images, load_image
from tidy.data.paired import PairedFolderDataset, pair_names
from tidy.data.splits import (
    HOLDOUT_MODULO,
    SPLIT_FILE,
    SPLIT_RULE,
    committed_split,
    held_out_files,
    is_held_out,
    split_files,
)
from tidy.data.synth import (
    STRIPE_KINDS,
    row_offsets,
    sample_scene_range,
    synth_gaussian,
    synth_raw16,
    synth_stripe8,
    u8_to_raw,
)
from tidy.data.training import (
    DEFAULT_NOISE_MIX,
    NOISE_KINDS,
    PairSource,
    TrainingPairs,
    build_training_pairs,
    render_synthetic_clean,
)
from tidy.data.validation import ValidationItem, ValidationSet

__all__ = [
    "BENCHMARK_PRESETS",
    "DEFAULT_NOISE_MIX",
    "HOLDOUT_MODULO",
    "IMAGE_EXTENSIONS",
    "INDOOR_SEVERE_RANGE",
    "NOISE_KINDS",
    "SPLIT_FILE",
    "SPLIT_RULE",
    "STRIPES_PRESET",
    "STRIPE_KINDS",
    "VALIDATION_PRESETS",
    "PairSource",
    "PairedFolderDataset",
    "TrainingPairs",
    "ValidationItem",
    "ValidationSet",
    "apply_flips",
    "benchmark_noisy",
    "benchmark_pair",
    "build_training_pairs",
    "committed_split",
    "held_out_files",
    "is_held_out",
    "list_images",
    "load_image",
    "pair_names",
    "random_crop_box",
    "random_flips",
    "render_synthetic_clean",
    "row_offsets",
    "sample_scene_range",
    "split_files",
    "synth_gaussian",
    "synth_raw16",
    "synth_stripe8",
    "to_u8",
    "tonemap_pair",
    "u8_to_raw",
]
