"""The fixed held-out split of the clean images, by file name.

A clean image is held out when ``int(sha1(file name).hexdigest(), 16) % 10 == 0`` (the bare file
name, e.g. ``FLIR_00006.png``; :func:`is_held_out`). The rule does not depend on the order or
number of files, so adding images never moves an old one across the split. The held-out names of
the shared clean folders are committed in ``tidy/data_split.json`` (and a test checks the rule
still reproduces them). Training never sees a held-out file (:func:`split_files`).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Iterable, Sequence

from tidy.data.files import list_images

HOLDOUT_MODULO = 10
SPLIT_RULE = "held out iff int(sha1(file_name).hexdigest(), 16) % 10 == 0 (bare file name)"
SPLIT_FILE = Path(__file__).resolve().parents[1] / "data_split.json"


def is_held_out(path: str | Path, modulo: int = HOLDOUT_MODULO) -> bool:
    """True when the file (by bare name) belongs to the fixed held-out split (see module doc)."""
    name = Path(path).name
    return int(hashlib.sha1(name.encode("utf-8")).hexdigest(), 16) % modulo == 0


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
