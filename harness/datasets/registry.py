"""The dataset registry: ``datasets.yaml`` loaded into the typed dataclasses of
:mod:`harness.datasets.schema`, and name resolution.

The registry file ships as package data (``harness/datasets.yaml``; the repository root holds a
symlink to it), so installed and checked-out harnesses read the same file. A user file of the same
schema at ``${TIDY_DATASETS:-~/.config/tidy-harness/datasets.yaml}`` is merged over it: datasets and
sequences key by key, a dataset's ``roots`` list appended (so it adds places to look).

Name resolution (:meth:`Registry.resolve`), in order: ``dataset/sequence`` or ``--dataset``;
exact sequence names; aliases (an alias listing several sequences is ambiguous); unique prefixes.
More than one match is an ambiguity error listing the candidates.

Each dataset names its ``reader:`` (:mod:`harness.datasets.reader_registry`: the built-ins and the
``harness.readers`` plug-ins); opening a sequence is :func:`harness.datasets.opener.open_sequence`.
"""

from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.config import check_keys
from harness.datasets.reader_registry import available_readers
from harness.datasets.schema import USER_FILE, CalibrationConfig, DatasetConfig, SequenceConfig, expand
from harness.errors import HarnessError
from harness.plugins import check_registered

PACKAGE_FILE = Path(__file__).resolve().parents[1] / "datasets.yaml"

SYNTH_PARAMS = ("scene", "trajectory", "noise", "frames", "seed", "stereo", "depth", "width", "height",
                "fps", "imu_rate_hz", "distortion", "extrinsic", "lever_arm_m", "imu_time_shift_s", "imu_bias_scale",
                "speed_mps")
_SEQ_KEYS = ("file", "folder", "gt_csv", "gt_bag", "split", "topics", "calibration", "T_body_cam", "fps")
_TOPIC_KEYS = ("image", "imu", "gt", "clean", "right", "clean_right", "depth")


def _calibration(d: dict | None, where: str) -> CalibrationConfig | None:
    if d is None:
        return None
    names = [f.name for f in dataclasses.fields(CalibrationConfig)]
    check_keys(d, names, where)
    cal = CalibrationConfig(**d)
    if (cal.K is None) != (cal.dist is None):
        raise HarnessError(f"{where}: give both K and dist (or neither, with file:)")
    if cal.K is not None and np.asarray(cal.K, dtype=float).shape != (3, 3):
        raise HarnessError(f"{where}: K must be 3x3")
    if cal.T_imu_cam is not None and np.asarray(cal.T_imu_cam, dtype=float).shape != (4, 4):
        raise HarnessError(f"{where}: T_imu_cam must be 4x4")
    return cal


def _topics(d: dict | None, where: str) -> dict:
    d = d or {}
    check_keys(d, _TOPIC_KEYS, where)
    return dict(d)


def _sequence(name: str, d: dict | None, reader: str, where: str) -> SequenceConfig:
    d = dict(d or {})
    valid = list(_SEQ_KEYS) + (list(SYNTH_PARAMS) if reader == "synthetic" else [])
    check_keys(d, valid, where)
    params = {k: d.pop(k) for k in SYNTH_PARAMS if k in d} if reader == "synthetic" else {}
    f = d.pop("file", None)
    files = [] if f is None else ([f] if isinstance(f, str) else list(f))
    return SequenceConfig(
        name=name, file=files, folder=d.get("folder"), gt_csv=d.get("gt_csv"), gt_bag=d.get("gt_bag"),
        split=d.get("split"),
        topics=_topics(d.get("topics"), f"{where}.topics"),
        calibration=_calibration(d.get("calibration"), f"{where}.calibration"),
        T_body_cam=d.get("T_body_cam"), fps=d.get("fps"), params=params,
    )


def _dataset(name: str, d: dict, where: str) -> DatasetConfig:
    valid = [f.name for f in dataclasses.fields(DatasetConfig) if f.name != "name"]
    check_keys(d, valid, where)
    for req in ("reader", "root"):
        if req not in d:
            raise HarnessError(f"{where}: missing {req!r}")
    check_registered(available_readers(), d["reader"], "reader", where)
    seqs = {s: _sequence(s, v, d["reader"], f"{where}.sequences.{s}") for s, v in (d.get("sequences") or {}).items()}
    aliases = {}
    for a, target in (d.get("aliases") or {}).items():
        targets = [target] if isinstance(target, str) else list(target)
        missing = [t for t in targets if t not in seqs]
        if missing:
            raise HarnessError(f"{where}.aliases.{a}: unknown sequence(s) {missing}; valid: {', '.join(seqs)}")
        aliases[str(a)] = targets
    return DatasetConfig(
        name=name, reader=d["reader"], root=str(d["root"]), roots=[str(r) for r in d.get("roots") or []],
        url=str(d.get("url", "")), description=str(d.get("description", "")),
        topics=_topics(d.get("topics"), f"{where}.topics"),
        calibration=_calibration(d.get("calibration"), f"{where}.calibration"),
        T_body_cam=d.get("T_body_cam"),
        fps=d.get("fps"), sequences=seqs, aliases=aliases,
    )


def _merge(base: dict, over: dict) -> dict:
    """Deep merge; ``roots`` lists are appended, other values replaced."""
    out = dict(base)
    for k, v in over.items():
        if k == "roots" and isinstance(v, list):
            out[k] = list(out.get(k) or []) + v
        elif isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def _read_yaml(path: Path) -> dict:
    import yaml

    try:
        data = yaml.safe_load(path.read_text()) or {}
    except OSError as exc:
        raise HarnessError(f"{path}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise HarnessError(f"{path}: invalid YAML: {str(exc).splitlines()[0]}") from None
    check_keys(data, ("version", "datasets"), str(path))
    return data


@dataclass
class Registry:
    datasets: dict[str, DatasetConfig]
    files: list[Path]

    # -- names --------------------------------------------------------------------------------
    def dataset(self, name: str) -> DatasetConfig:
        """A dataset by name; case does not matter where that is unambiguous (``MS2`` = ``ms2``)."""
        if name in self.datasets:
            return self.datasets[name]
        folded = [d for d in self.datasets if d.lower() == name.lower()]
        if len(folded) == 1:
            return self.datasets[folded[0]]
        raise HarnessError(f"unknown dataset {name!r}; valid: {', '.join(self.datasets)}")

    def resolve(self, name: str, dataset: str | None = None) -> tuple[DatasetConfig, SequenceConfig]:
        """``(dataset, sequence)`` for ``name`` (see the module docstring for the rules)."""
        if dataset is None and "/" in name and name.split("/", 1)[0].lower() in {d.lower() for d in self.datasets}:
            dataset, name = name.split("/", 1)
        pool = [self.dataset(dataset)] if dataset else list(self.datasets.values())
        exact = [(d, d.sequences[name]) for d in pool if name in d.sequences]
        if not exact:
            for d in pool:
                for t in d.aliases.get(name, []):
                    exact.append((d, d.sequences[t]))
        if not exact:  # the same, ignoring case (names and aliases)
            low = name.lower()
            exact = [(d, s) for d in pool for s in d.sequences.values() if s.name.lower() == low]
            exact += [(d, d.sequences[t]) for d in pool for a, ts in d.aliases.items() if a.lower() == low
                      for t in ts if (d, d.sequences[t]) not in exact]
        if not exact:
            exact = [(d, s) for d in pool for s in d.sequences.values() if s.name.startswith(name)]
        if not exact:
            exact = [(d, s) for d in pool for s in d.sequences.values() if s.name.lower().startswith(name.lower())]
        if len(exact) == 1:
            return exact[0]
        if len(exact) > 1:
            cands = ", ".join(f"{d.name}/{s.name}" for d, s in exact)
            raise HarnessError(f"sequence name {name!r} is ambiguous: candidates {cands}; give the full name or --dataset")
        known = [s for d in pool for s in [*d.sequences, *d.aliases]]
        close = difflib.get_close_matches(name, known, n=5, cutoff=0.5)
        where = f"dataset {dataset!r}" if dataset else "any dataset"
        hint = f"; did you mean {', '.join(close)}?" if close else "; `harness list` shows all sequences"
        raise HarnessError(f"no sequence {name!r} in {where} of {', '.join(map(str, self.files))}{hint}")


def load_registry(path: str | Path | None = None, user_path: str | Path | None = None) -> Registry:
    """Load the package ``datasets.yaml`` (or ``path``) and merge the user file over it."""
    base = Path(path) if path else PACKAGE_FILE
    if not base.is_file():
        raise HarnessError(f"{base}: dataset registry not found")
    data = _read_yaml(base)
    files = [base]
    up = Path(expand(str(user_path))) if user_path is not None else Path(expand(USER_FILE))
    if up.is_file():
        data = _merge(data, _read_yaml(up))
        files.append(up)
    datasets = {}
    for name, d in (data.get("datasets") or {}).items():
        datasets[str(name)] = _dataset(str(name), d or {}, f"{files[-1] if len(files) > 1 else base}: datasets.{name}")
    return Registry(datasets, files)
