"""The dataset registry: ``datasets.yaml`` loaded into typed dataclasses, and :func:`open_sequence`.

The registry file ships as package data (``harness/datasets.yaml``; the repository root holds a
symlink to it), so installed and checked-out harnesses read the same file. A user file of the same
schema at ``${TIDY_DATASETS:-~/.config/tidy-harness/datasets.yaml}`` is merged over it: datasets and
sequences key by key, a dataset's ``roots`` list appended (so it adds places to look).

Name resolution (:meth:`Registry.resolve`), in order: ``dataset/sequence`` or ``--dataset``;
exact sequence names; aliases (an alias listing several sequences is ambiguous); unique prefixes.
More than one match is an ambiguity error listing the candidates. A name that is an existing
path opens that bag (``.bag`` file or ROS2 folder) or image folder directly.

Synthetic sequences are rendered on first use by ``harness.datasets.synthetic.SyntheticSequence``,
written with :func:`harness.datasets.obv.write_obv_bag` into
``${TIDY_CACHE:-~/.cache/tidy-harness}/synthetic/<name>-<params hash>/`` (built in a temporary
folder and renamed, so an interrupted first use leaves no broken cache) and then read back through
the OBV reader, so the real reader path is exercised.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import os
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from harness.core.sequence import CameraModel, Sequence
from harness.errors import HarnessError

PACKAGE_FILE = Path(__file__).resolve().parents[1] / "datasets.yaml"
USER_FILE = "${TIDY_DATASETS:-~/.config/tidy-harness/datasets.yaml}"
CACHE_DIR = "${TIDY_CACHE:-~/.cache/tidy-harness}"

_VAR = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)(?::-([^}]*))?\}")


def expand(text: str) -> str:
    """Expand ``${VAR}`` / ``${VAR:-default}`` (nested defaults allowed) and a leading ``~``."""
    prev = None
    while prev != text:
        prev = text
        text = _VAR.sub(lambda m: os.environ.get(m.group(1)) or (m.group(2) or ""), text)
    return os.path.expanduser(text)


# ---------------------------------------------------------------------------------------------
# Typed configuration
# ---------------------------------------------------------------------------------------------

@dataclass
class CalibrationConfig:
    """Inline calibration, or files (relative to the dataset root) holding it."""

    K: list | None = None  #: 3x3 camera matrix
    dist: list | None = None  #: k1 k2 p1 p2 k3
    T_imu_cam: list | None = None  #: 4x4, camera points -> IMU frame
    imu_time_offset_s: float = 0.0  #: t_imu = t_cam + offset
    file: str | None = None  #: numpy-dump calibration text
    imu_cam_file: str | None = None  #: Kalibr results-imucam report
    lidar_file: str | None = None  #: OBV ``Handheld_lidar.txt`` (RGB->LiDAR): T_body_cam when not given


@dataclass
class TonemapConfig:
    """A tone map from ``tidy.tonemap.TONEMAPS`` and its options."""

    name: str = "fieldscale_video"
    options: dict = field(default_factory=dict)


@dataclass
class SequenceConfig:
    name: str
    file: list[str] = field(default_factory=list)  #: bag file names (any one found under a root)
    folder: str | None = None  #: folder relative to the root
    gt_csv: str | None = None  #: ground-truth CSV relative to the bag's folder or the root
    gt_bag: str | None = None  #: OBV: a separate ground-truth bag (``gt/gt_<N>.bag``), used when the sensor bag has no GT topic
    split: str | None = None
    topics: dict = field(default_factory=dict)
    calibration: CalibrationConfig | None = None
    T_body_cam: list | None = None
    fps: float | None = None
    params: dict = field(default_factory=dict)  #: synthetic: scene, trajectory, noise, frames, seed, ...


@dataclass
class DatasetConfig:
    name: str
    reader: str
    root: str
    roots: list[str] = field(default_factory=list)
    url: str = ""
    description: str = ""
    topics: dict = field(default_factory=dict)
    calibration: CalibrationConfig | None = None
    T_body_cam: list | None = None
    tonemap: TonemapConfig = field(default_factory=TonemapConfig)
    fps: float | None = None
    sequences: dict[str, SequenceConfig] = field(default_factory=dict)
    aliases: dict[str, list[str]] = field(default_factory=dict)

    def search_roots(self, override: str | Path | None = None) -> list[Path]:
        """``--root`` alone when given, else ``root`` then the extra ``roots`` (expanded)."""
        if override is not None:
            return [Path(expand(str(override)))]
        return [Path(expand(r)) for r in [self.root, *self.roots]]


SYNTH_PARAMS = ("scene", "trajectory", "noise", "frames", "seed", "stereo", "depth", "width", "height",
                "fps", "imu_rate_hz")
_SEQ_KEYS = ("file", "folder", "gt_csv", "gt_bag", "split", "topics", "calibration", "T_body_cam", "fps")
_TOPIC_KEYS = ("image", "imu", "gt", "clean", "right", "clean_right", "depth")


def _check_keys(d: dict, valid: tuple[str, ...] | list[str], where: str) -> None:
    if not isinstance(d, dict):
        raise HarnessError(f"{where}: expected a mapping, got {type(d).__name__}")
    bad = [k for k in d if k not in valid]
    if bad:
        raise HarnessError(f"{where}: unknown key(s) {', '.join(map(str, bad))}; valid: {', '.join(valid)}")


def _calibration(d: dict | None, where: str) -> CalibrationConfig | None:
    if d is None:
        return None
    names = [f.name for f in dataclasses.fields(CalibrationConfig)]
    _check_keys(d, names, where)
    cal = CalibrationConfig(**d)
    if (cal.K is None) != (cal.dist is None):
        raise HarnessError(f"{where}: give both K and dist (or neither, with file:)")
    if cal.K is not None and np.asarray(cal.K, dtype=float).shape != (3, 3):
        raise HarnessError(f"{where}: K must be 3x3")
    if cal.T_imu_cam is not None and np.asarray(cal.T_imu_cam, dtype=float).shape != (4, 4):
        raise HarnessError(f"{where}: T_imu_cam must be 4x4")
    return cal


def _tonemap(v: Any, where: str) -> TonemapConfig:
    if v is None:
        return TonemapConfig()
    cfg = TonemapConfig(name=v) if isinstance(v, str) else None
    if cfg is None:
        _check_keys(v, ("name", "options"), where)
        cfg = TonemapConfig(**v)
    try:
        from tidy.tonemap import TONEMAPS
    except ImportError:  # tone maps not installed: accept the name, the user of it will fail
        return cfg
    if cfg.name not in TONEMAPS:
        raise HarnessError(f"{where}: unknown tone map {cfg.name!r}; valid: {', '.join(sorted(TONEMAPS))}")
    return cfg


def _topics(d: dict | None, where: str) -> dict:
    d = d or {}
    _check_keys(d, _TOPIC_KEYS, where)
    return dict(d)


def _sequence(name: str, d: dict | None, reader: str, where: str) -> SequenceConfig:
    d = dict(d or {})
    valid = list(_SEQ_KEYS) + (list(SYNTH_PARAMS) if reader == "synthetic" else [])
    _check_keys(d, valid, where)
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
    _check_keys(d, valid, where)
    for req in ("reader", "root"):
        if req not in d:
            raise HarnessError(f"{where}: missing {req!r}")
    if d["reader"] not in READERS:
        raise HarnessError(f"{where}: unknown reader {d['reader']!r}; valid: {', '.join(sorted(READERS))}")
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
        T_body_cam=d.get("T_body_cam"), tonemap=_tonemap(d.get("tonemap"), f"{where}.tonemap"),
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
    _check_keys(data, ("version", "datasets"), str(path))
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

    # -- files --------------------------------------------------------------------------------
    def locate(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None) -> Path:
        """The bag file or folder holding ``seq``; a clear error says where it looked."""
        roots = ds.search_roots(root)
        existing = [r for r in roots if r.is_dir()]
        how = f"get it from {ds.url}" if ds.url else "see datasets.yaml"
        if ds.reader == "synthetic":
            return roots[0]
        if not existing:
            raise HarnessError(
                f"dataset {ds.name}: root not found (looked at {', '.join(map(str, roots))}); set TIDY_DATA, pass "
                f"--root DIR, or add a root in {expand(USER_FILE)}; {how}"
            )
        looked = []
        for r in existing:
            if seq.file:
                idx = bag_index(r)
                for f in seq.file:
                    hits = idx.get(f, [])
                    if len(hits) > 1:
                        raise HarnessError(f"{ds.name}/{seq.name}: {f} found more than once: {', '.join(map(str, hits))}")
                    if hits:
                        return hits[0]
                looked.append(f"{' or '.join(seq.file)} anywhere under {r}")
            if ds.reader == "obv":  # the toolkit's extracted folder, named after the sequence or the bag
                for name in [seq.folder, seq.name, *(Path(f).stem for f in seq.file)]:
                    if name and (r / name / "thermal").is_dir():
                        return r / name
                continue
            if ds.reader not in ("ms2", "vivid_folder", "scantir_raw"):
                continue
            sub = r / "sync_data" / seq.name if ds.reader == "ms2" else r / (seq.folder or seq.name)
            if sub.is_dir():
                return r if ds.reader == "ms2" else sub
            looked.append(str(sub))
        raise HarnessError(f"{ds.name}/{seq.name}: not found (looked for {'; '.join(looked)}); {how}")

    def present(self, ds: DatasetConfig, seq: SequenceConfig, root: str | Path | None = None) -> bool:
        """Whether the sequence is on disk (synthetic: whether it is in the cache)."""
        if ds.reader == "synthetic":
            return (synthetic_dir(ds, seq, root) / f"{seq.name}.bag").is_file()
        try:
            self.locate(ds, seq, root)
            return True
        except HarnessError:
            return False


_BAG_INDEX: dict[str, dict[str, list[Path]]] = {}


def bag_index(root: Path) -> dict[str, list[Path]]:
    """``file name -> paths`` of every ``*.bag`` under ``root`` (one recursive scan per root and process)."""
    key = str(Path(root).resolve())
    if key not in _BAG_INDEX:
        idx: dict[str, list[Path]] = {}
        for p in sorted(Path(root).rglob("*.bag")):
            if not p.name.startswith("."):
                idx.setdefault(p.name, []).append(p)
        _BAG_INDEX[key] = idx
    return _BAG_INDEX[key]


def clear_caches() -> None:
    _BAG_INDEX.clear()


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


# ---------------------------------------------------------------------------------------------
# Readers
# ---------------------------------------------------------------------------------------------

def _thermal_calibration(ds: DatasetConfig, seq: SequenceConfig, root: Path):
    from harness.datasets.calib import ThermalCalibration

    cal = seq.calibration or ds.calibration
    if cal is None:
        return None, None, None
    f = Path(expand(cal.file)) if cal.file else None
    g = Path(expand(cal.imu_cam_file)) if cal.imu_cam_file else None
    f = f if f is None or f.is_absolute() else root / f
    g = g if g is None or g.is_absolute() else root / g
    inline = None
    if cal.K is not None:
        inline = ThermalCalibration(
            np.asarray(cal.K, dtype=np.float64), np.asarray(cal.dist, dtype=np.float64),
            None if cal.T_imu_cam is None else np.asarray(cal.T_imu_cam, dtype=np.float64),
            float(cal.imu_time_offset_s), source="datasets.yaml",
        )
    return f, g, inline


def _root_of(ds: DatasetConfig, path: Path, root) -> Path:
    for r in ds.search_roots(root):
        try:
            path.relative_to(r)
            return r
        except ValueError:
            continue
    return path.parent


def _open_obv(reg: Registry, ds: DatasetConfig, seq: SequenceConfig, root, opts: dict) -> Sequence:
    from harness.datasets.obv import (
        ObvBagSequence, ObvExtractedSequence, ObvTopics, body_cam_from_lidar, load_calibration,
    )

    loc = reg.locate(ds, seq, root)
    topics = ObvTopics(**{**ds.topics, **seq.topics})
    f, g, inline = _thermal_calibration(ds, seq, _root_of(ds, loc, root))
    gt_bag, looked = find_gt_bag(seq.gt_bag, loc, _root_of(ds, loc, root))
    lidar = _lidar_file(ds, seq, loc, _root_of(ds, loc, root))
    # calibration text beside an extracted folder: <folder>_thermal.txt / <folder>_imu_cam.txt
    cal = load_calibration(loc.parent / f"{loc.name}.bag" if loc.is_dir() else loc, f, g, inline)
    # T_body_cam: the sequence's own, else composed from an RGB->LiDAR text, else the dataset's inline one
    T_bc = seq.T_body_cam
    if T_bc is None and lidar is not None:
        T_bc = body_cam_from_lidar(lidar, cal)
    if T_bc is None:
        T_bc = ds.T_body_cam
    T_bc = None if T_bc is None else np.asarray(T_bc, dtype=np.float64)
    kind = ObvExtractedSequence if loc.is_dir() else ObvBagSequence
    return kind(loc, cal, topics, name=seq.name, dataset=ds.name, T_body_cam=T_bc, gt_bag=gt_bag, gt_bag_looked=looked)


def _lidar_file(ds: DatasetConfig, seq: SequenceConfig, loc: Path, root: Path) -> Path | None:
    """The RGB->LiDAR text: ``calibration.lidar_file`` (relative to the root), else ``<stem>_lidar.txt`` beside."""
    cal = seq.calibration or ds.calibration
    cands = []
    if cal is not None and cal.lidar_file:
        p = Path(expand(cal.lidar_file))
        cands.append(p if p.is_absolute() else root / p)
    stem = loc.name if loc.is_dir() else loc.stem
    cands.append(loc.parent / f"{stem}_lidar.txt")
    return next((c for c in cands if c.is_file()), None)


def find_gt_bag(rel: str | None, loc: Path, root: Path) -> tuple[Path | None, list[str]]:
    """A sequence's separate GT bag (``gt/gt_<N>.bag``; OBV handheld), and the places looked.

    Looked for beside the sensor bag (or extracted folder), one folder up (``Rosbags/Handheld/gt/``
    next to ``Rosbags/Handheld/<platform>/``), under the dataset root, and by file name anywhere
    under the root.
    """
    if not rel:
        return None, []
    here = loc.parent
    cands = [here / rel, here.parent / rel, root / rel]
    looked = []
    for c in cands:
        if str(c) not in looked:
            looked.append(str(c))
        if c.is_file():
            return c, looked
    hits = bag_index(root).get(Path(rel).name, []) if root.is_dir() else []
    looked.append(f"{Path(rel).name} anywhere under {root}")
    return (hits[0] if hits else None), looked


def _camera_from(cal: CalibrationConfig | None, width: int, height: int) -> CameraModel | None:
    if cal is None or cal.K is None:
        return None
    return CameraModel(width, height, np.asarray(cal.K, dtype=np.float64), np.asarray(cal.dist, dtype=np.float64))


def _open_vivid_bag(reg: Registry, ds: DatasetConfig, seq: SequenceConfig, root, opts: dict) -> Sequence:
    from harness.datasets.rosbag import scan_image_topic
    from harness.datasets.vivid import VividBagSequence, find_calibration_zip, read_calibration_zip

    loc = reg.locate(ds, seq, root)
    topic = opts.get("image_topic") or seq.topics.get("image") or ds.topics.get("image")
    if not topic:
        raise HarnessError(f"{ds.name}: no thermal topic configured (topics.image in datasets.yaml)")
    base = _root_of(ds, loc, root)
    gt, gt_why = None, f"no gt_csv for {ds.name}/{seq.name} in datasets.yaml"
    if seq.gt_csv:
        cands = list(dict.fromkeys([loc.parent / seq.gt_csv, base / seq.gt_csv]))
        gt = next((c for c in cands if c.is_file()), None)
        gt_why = f"ground-truth CSV not found (looked for {'; '.join(map(str, cands))})"
    # intrinsics: inline datasets.yaml, else the official calibration_results.zip, else nominal
    camera, cal_src = None, None
    cal = seq.calibration or ds.calibration
    zpath = None if cal is not None and cal.K is not None else find_calibration_zip(loc, base)
    if cal is not None and cal.K is not None or zpath is not None:
        _n, w, h, _d = scan_image_topic(loc, topic)
        if zpath is None:
            camera, cal_src = _camera_from(cal, w, h), "datasets.yaml"
        else:
            zc = read_calibration_zip(zpath, image_topic=topic, size=(w, h))
            camera, cal_src = CameraModel(w, h, zc.K, zc.dist), zc.source
    T_bc = seq.T_body_cam if seq.T_body_cam is not None else ds.T_body_cam
    return VividBagSequence(loc, topic, camera=camera, gt_csv=gt, name=seq.name, dataset=ds.name, T_body_cam=T_bc,
                            gt_missing_reason=gt_why, calibration_source=cal_src)


def _open_vivid_folder(reg: Registry, ds: DatasetConfig, seq: SequenceConfig, root, opts: dict) -> Sequence:
    from harness.datasets.vivid import DEFAULT_FPS, ShinVividSequence

    loc = reg.locate(ds, seq, root)
    fps = opts.get("fps") or seq.fps or ds.fps or DEFAULT_FPS
    return ShinVividSequence(loc, name=seq.name, dataset=ds.name, fps=fps)


def _open_ms2(reg: Registry, ds: DatasetConfig, seq: SequenceConfig, root, opts: dict) -> Sequence:
    from harness.datasets.ms2 import MS2Sequence

    loc = reg.locate(ds, seq, root)
    return MS2Sequence(loc, seq.name, dataset=ds.name, fps=opts.get("fps") or seq.fps or ds.fps or 15.0)


def _open_scantir(reg: Registry, ds: DatasetConfig, seq: SequenceConfig, root, opts: dict) -> Sequence:
    from harness.datasets.scantir import ScanTirRawSequence

    loc = reg.locate(ds, seq, root)
    fps = opts.get("fps") or seq.fps or ds.fps or 30.0
    s = ScanTirRawSequence(loc, name=seq.name, fps=fps)
    cam = _camera_from(seq.calibration or ds.calibration, s.camera.width, s.camera.height)
    if cam is not None:
        s.camera = cam
    return s


def synthetic_dir(ds: DatasetConfig, seq: SequenceConfig, root=None) -> Path:
    """Cache folder of a synthetic sequence: ``<root>/<name>-<hash of its parameters>``."""
    digest = hashlib.sha1(json.dumps(seq.params, sort_keys=True).encode()).hexdigest()[:10]
    return ds.search_roots(root)[0] / f"{seq.name}-{digest}"


class _NoDepth(Sequence):
    """Wraps a sequence and drops ``gt_depth`` (synthetic params ``depth: false``)."""

    def __init__(self, inner: Sequence):
        self.inner = inner
        for k in ("name", "dataset", "camera", "stereo", "T_imu_cam", "bit_depth", "has_imu", "source",
                  "imu_time_offset_s"):
            if hasattr(inner, k):
                setattr(self, k, getattr(inner, k))
        self.has_depth = False

    def __len__(self) -> int:
        return len(self.inner)

    def frames(self, max_frames=None):
        for fr in self.inner.frames(max_frames):
            fr.gt_depth = None
            yield fr

    def ground_truth(self):
        return self.inner.ground_truth()


def ensure_synthetic(ds: DatasetConfig, seq: SequenceConfig, root=None,
                     progress: Callable[[int, int], None] | None = None) -> Path:
    """Render and write the synthetic bag unless cached; returns the bag path. Atomic (temp + rename)."""
    from harness.datasets.obv import write_obv_bag

    final = synthetic_dir(ds, seq, root)
    bag = final / f"{seq.name}.bag"
    if bag.is_file():
        return bag
    try:
        from harness.datasets.synthetic import SyntheticSequence
    except ImportError as exc:
        raise HarnessError(f"synthetic/{seq.name}: the synthetic world is not available ({exc})") from None
    params = dict(seq.params)
    depth = bool(params.pop("depth", True))
    try:
        src: Sequence = SyntheticSequence(**params)
    except TypeError as exc:
        raise HarnessError(f"{ds.name}/{seq.name}: bad synthetic parameters {params}: {exc}") from None
    if not depth:
        src = _NoDepth(src)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(f".{final.name}.part{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        write_obv_bag(src, tmp / bag.name, progress=progress, compression="lz4")
        (tmp / "params.json").write_text(json.dumps(seq.params, sort_keys=True, indent=1) + "\n")
        try:
            tmp.rename(final)
        except OSError:
            if not bag.is_file():  # another process did not win the race: a real failure
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return bag


def _open_synthetic(reg: Registry, ds: DatasetConfig, seq: SequenceConfig, root, opts: dict) -> Sequence:
    from harness.datasets.obv import ObvBagSequence, ObvTopics, load_calibration

    bag = ensure_synthetic(ds, seq, root, progress=opts.get("progress"))
    cal = load_calibration(bag, None, None, None)  # the calibration text written beside the bag
    # The synthetic bag's GT topic holds the camera pose itself: no body-to-camera transform.
    return ObvBagSequence(bag, cal, ObvTopics(), name=seq.name, dataset=ds.name, T_body_cam=None, gt_frame="camera")


def recognise_layout(path: Path) -> str | None:
    """Which reader's on-disk layout ``path`` has: ``"obv"`` (a bag with the OBV thermal topic,
    or a folder with ``thermal/<ns>.png``), ``"ms2"`` (``sync_data/<seq>`` with ``thr/img_left``),
    ``"vivid_folder"`` (Shin et al.: ``Thermal/`` and ``poses_T.txt``), ``"scantir_raw"``
    (``thermal_14bit_left_image_raw/``); None for anything else (a generic bag or image folder)."""
    from harness.datasets.obv import ObvTopics
    from harness.datasets.rosbag import open_bag

    if path.is_file() and path.suffix == ".bag" or path.is_dir() and (path / "metadata.yaml").is_file():
        try:
            with open_bag(path) as r:
                topics = {c.topic for c in r.connections}
        except HarnessError:
            return None
        return "obv" if ObvTopics().image in topics else None
    if not path.is_dir():
        return None
    if (path / "thermal").is_dir() and any((path / "thermal").glob("*.png")):
        return "obv"
    if (path / "thr" / "img_left").is_dir() and path.parent.name == "sync_data":
        return "ms2"
    if (path / "Thermal").is_dir() and (path / "poses_T.txt").is_file():
        return "vivid_folder"
    if (path / "thermal_14bit_left_image_raw").is_dir():
        return "scantir_raw"
    return None


def _open_path(path: Path, opts: dict, reader: str | None = None, reg: "Registry | None" = None) -> Sequence:
    """A bag or folder given by path, read by the reader its layout calls for (or ``reader``):
    with an OBV bag come the calibration texts beside it, its IMU and its GT topic."""
    from harness.datasets.folder import FolderSequence
    from harness.datasets.rosbag import BagSequence, open_bag

    topic = opts.get("image_topic")
    kind = reader or recognise_layout(path)
    if kind == "obv" and not (topic and topic != "/flir_boson/image_raw"):
        from harness.datasets.obv import ObvBagSequence, ObvExtractedSequence, ObvTopics, load_calibration

        reg = reg or load_registry()
        ds = next((d for d in reg.datasets.values() if d.reader == "obv"), None)
        inline = None
        if ds is not None:
            inline = _thermal_calibration(ds, SequenceConfig(name=path.stem), path.parent)[2]
        topics = ObvTopics(**(ds.topics if ds is not None else {}))
        name = path.stem if path.is_file() else path.name
        if path.is_dir() and not (path / "metadata.yaml").is_file():
            cal = load_calibration(path.parent / f"{path.name}.bag", None, None, inline)
            return ObvExtractedSequence(path, cal, topics, name=name, dataset="obv")
        cal = load_calibration(path, None, None, inline)
        return ObvBagSequence(path, cal, topics, name=name, dataset="obv")
    if kind == "ms2":
        from harness.datasets.ms2 import MS2Sequence

        return MS2Sequence(path.parent.parent, path.name, fps=opts.get("fps") or 15.0)
    if kind == "vivid_folder":
        from harness.datasets.vivid import DEFAULT_FPS, ShinVividSequence

        return ShinVividSequence(path, fps=opts.get("fps") or DEFAULT_FPS)
    if kind == "scantir_raw":
        from harness.datasets.scantir import ScanTirRawSequence

        return ScanTirRawSequence(path, fps=opts.get("fps") or 30.0)
    if kind not in (None, "obv"):
        raise HarnessError(f"{path}: --dataset with reader {kind!r} cannot read a path; give a registered sequence name")
    if path.is_file() and path.suffix == ".bag" or path.is_dir() and (path / "metadata.yaml").is_file():
        if not topic:
            with open_bag(path) as r:
                imgs = sorted({c.topic for c in r.connections if c.msgtype == "sensor_msgs/msg/Image"})
            if len(imgs) != 1:
                raise HarnessError(f"{path}: give the image topic (--topic); image topics there: {', '.join(imgs) or 'none'}")
            topic = imgs[0]
        return BagSequence(path, topic)
    if path.is_dir():
        return FolderSequence(path, timestamps=opts.get("timestamps"), fps=opts.get("fps") or 30.0)
    raise HarnessError(f"{path}: not a bag file, ROS2 bag folder or image folder")


READERS: dict[str, Callable[..., Sequence]] = {
    "obv": _open_obv,
    "vivid_bag": _open_vivid_bag,
    "vivid_folder": _open_vivid_folder,
    "ms2": _open_ms2,
    "scantir_raw": _open_scantir,
    "synthetic": _open_synthetic,
}
OPEN_OPTIONS = ("image_topic", "fps", "timestamps", "progress", "registry")


def open_sequence(name: str, dataset: str | None = None, root: str | Path | None = None, **opts) -> Sequence:
    """The one entry point: a registered sequence (or alias, or a bag/folder path) as a Sequence.

    ``opts``: ``image_topic`` (generic bags, ViViD++), ``fps`` (folders without stamps),
    ``timestamps`` (image folders), ``progress`` (synthetic generation), ``registry`` (a loaded
    :class:`Registry`, default :func:`load_registry`).
    """
    bad = [k for k in opts if k not in OPEN_OPTIONS]
    if bad:
        raise HarnessError(f"open_sequence: unknown option(s) {bad}; valid: {', '.join(OPEN_OPTIONS)}")
    reg = opts.pop("registry", None)
    p = Path(expand(name))
    if ("/" in name or name.endswith(".bag")) and p.exists():
        if dataset is None:
            return _open_path(p, opts, reg=reg)
        reg = reg or load_registry()
        return _open_path(p, opts, reader=reg.dataset(dataset).reader, reg=reg)  # --dataset forces the reader
    reg = reg or load_registry()
    ds, seq = reg.resolve(name, dataset)
    out = READERS[ds.reader](reg, ds, seq, root, opts)
    out.tonemap = ds.tonemap  # the dataset's tone-mapping choice (TonemapConfig), for the runner
    return out
