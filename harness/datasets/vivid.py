"""ViViD++ (Lee et al., RA-L 2022) bags and ViViD as preprocessed by Shin et al.; folder writer.

Facts below come from ``shared/notes/datasets.md`` ("Checked against the real layouts"); the ones
marked *unverified* are guesses nobody has checked against the real files.

**ViViD++ bags**: ``handheld_indoor/{dark,global,local,varying}_{aggressive|aggresive,robust,unstable}.bag``
(both spellings occur) with ground truth CSVs ``pose/indoor_<motion>_<light>_gt.csv``, the aggressive
ones spelled ``indoor_aggresive_{dark,global,local}_gt.csv`` (one s, the dataset's own spelling).
Thermal is 640x512 14-bit radiometric (FLIR A65) on a topic configured in ``datasets.yaml``
(``/thermal/image_raw`` comes from third-party extractors only: *unverified*). Times are the
**header stamps** (the dataset says so), not bag record times.

The GT is Vicon, poses of the **Vicon body**, not of the thermal camera. With ``T_body_cam`` (the
camera in the body frame, 4x4, ``datasets.yaml``) :meth:`VividBagSequence.ground_truth` returns
``T_world_body @ T_body_cam`` (``gt_frame = "camera"``); without it the body poses as they are
(``gt_frame = "vicon_body"``). The GT CSV columns are not documented (third-party code assumes
``t,x,y,z,qx,qy,qz,qw``: *unverified*); :func:`read_pose_csv` reads named columns when the file has a
header and that order when it has none.

Intrinsics: an inline ``calibration`` in ``datasets.yaml`` first; else the official
``calibration_results.zip`` when it lies beside the bags or under the root
(:func:`read_calibration_zip`: its member names and keys are *unverified*); else a nominal pinhole
(:attr:`VividBagSequence.calibration_source` says which).

**Shin et al.'s folder** (UkcheolShin/ThermalMonoDepth ``prepare_train_data_VIVID.py``):
``<seq>/Thermal/%06d.png`` uint16 320x256, ``Depth_T/%06d.npy`` (metres), ``poses_T.txt`` N x 12
row-major 3x4 ``T_world_cam`` (one row per image), ``cam_T.txt`` 3x3; sequence folders carry the
``indoor_``/``outdoor_`` prefix (``indoor_robust_dark``, ``indoor_aggresive_dark``, ...). It holds **no
timestamps**, and frames were subsampled by camera speed (``get_scene_imgs``, min_speed 0.15 m/s)
while the file number keeps the raw 1-based frame index; so a frame is stamped
``(number - 1) / fps`` (``fps`` from ``datasets.yaml``; the raw rate, 30 Hz, is *unverified*).
``Depth_T`` is saved at its own size, not resized to the thermal frames: frames carry it as it is
and the depth evaluation resizes the prediction to it, as the authors' ``eval_vivid/eval_depth.py``
does (:attr:`ShinVividSequence.resize_depth_prediction_to_gt`).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from harness.core.sequence import CameraModel, Frame, Sequence, Trajectory
from harness.datasets.calib import ThermalCalibration
from harness.datasets.rosbag import BagSequence, check_shape, read_frame_image
from harness.errors import HarnessError
from tidy.fileio import atomic_folder

DEFAULT_FPS = 30.0


#: Column names :func:`read_pose_csv` accepts, best first. A header cell matches a name exactly or
#: ends with ``.name``/``_name``/``/name`` (so ``field.pose.position.x`` is ``x``); two cells matching
#: the same name at the same rank are an ambiguity error, not a guess.
POSE_COLUMNS: dict[str, tuple[str, ...]] = {
    "t": ("field.header.stamp", "header.stamp", "t", "time", "timestamp", "stamp", "time_s", "time_ns", "timestamp_ns", "sec"),
    "x": ("position.x", "x", "px", "tx", "pos_x", "p_x"),
    "y": ("position.y", "y", "py", "ty", "pos_y", "p_y"),
    "z": ("position.z", "z", "pz", "tz", "pos_z", "p_z"),
    "qx": ("orientation.x", "qx", "q_x", "ox", "rx", "x.1"),
    "qy": ("orientation.y", "qy", "q_y", "oy", "ry", "y.1"),
    "qz": ("orientation.z", "qz", "q_z", "oz", "rz", "z.1"),
    "qw": ("orientation.w", "qw", "q_w", "ow", "rw", "w"),
}
#: Column order of a header-less pose file (TUM; what third-party ViViD++ code assumes, unverified).
HEADERLESS_COLUMNS = ("t", "x", "y", "z", "qx", "qy", "qz", "qw")


def _is_number(v: str) -> bool:
    try:
        float(v)
        return True
    except ValueError:
        return False


def _find_column(names: list[str], key: str, path: Path) -> int:
    """Index of the header cell holding ``key`` (see :data:`POSE_COLUMNS`), or a HarnessError."""
    cands = POSE_COLUMNS[key]
    for c in cands:  # exact names first, over every candidate ...
        if c in names:
            return names.index(c)
    for c in cands:  # ... then suffixes, in candidate order
        hits = [j for j, n in enumerate(names) if any(n.endswith(sep + c) for sep in "._/")]
        if len(hits) > 1:
            raise HarnessError(
                f"{path}: column for {key} is ambiguous ({', '.join(names[j] for j in hits)}); "
                f"name the columns {','.join(HEADERLESS_COLUMNS)}"
            )
        if hits:
            return hits[0]
    raise HarnessError(f"{path}: no {key} column (looked for {', '.join(cands)}; columns: {', '.join(names)})")


def read_pose_csv(path: str | Path) -> Trajectory:
    """A pose CSV -> :class:`Trajectory` of the poses as stored (``T_world_<whatever the file holds>``).

    Comma- or whitespace-separated. A first line with any non-numeric cell is a header (a leading
    ``#`` or ``%`` is dropped) and columns are found by name (:data:`POSE_COLUMNS`; other columns are
    ignored); without a header the columns are :data:`HEADERLESS_COLUMNS`. Later ``#`` lines are
    comments. Times >= 1e12 are ns, else seconds. Quaternions must be unit (within 10 %: a wrong
    column order shows there) and are normalised; times must not decrease. Every problem is one
    :class:`HarnessError` naming the file (and the line and column where there is one).
    """
    from harness.datasets.folder import stamp_to_ns

    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise HarnessError(f"{path}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    lines = [(k + 1, ln) for k, ln in enumerate(text.splitlines()) if ln.strip()]
    if not lines:
        raise HarnessError(f"{path}: empty pose file")
    comma = "," in lines[0][1]

    def cells(ln: str) -> list[str]:
        return [c.strip() for c in (next(csv.reader([ln])) if comma else ln.split())]

    first = cells(lines[0][1])
    if all(_is_number(c) for c in first):
        names, body = list(HEADERLESS_COLUMNS), lines
        if len(first) < len(names):
            raise HarnessError(f"{path}: {len(first)} columns and no header; expected {' '.join(names)}")
    else:
        names = [c.lstrip("#%").strip().lower() for c in first]
        body = lines[1:]
    body = [(k, cells(ln)) for k, ln in body if not ln.lstrip().startswith("#")]
    if not body:
        raise HarnessError(f"{path}: no poses (only a header)")
    cols = {key: _find_column(names, key, path) for key in POSE_COLUMNS}

    def cell(k: int, row: list[str], key: str) -> str:
        j = cols[key]
        if j >= len(row):
            raise HarnessError(f"{path}: line {k}: {len(row)} fields, no column {names[j]!r} (column {j + 1})")
        return row[j]

    def numbers(key: str) -> np.ndarray:
        out = np.empty(len(body), dtype=np.float64)
        for i, (k, row) in enumerate(body):
            v = cell(k, row, key)
            try:
                out[i] = float(v)
            except ValueError:
                raise HarnessError(f"{path}: column {names[cols[key]]!r} is not numeric (line {k}: {v!r})") from None
        return out

    t_ns = np.empty(len(body), dtype=np.int64)
    for i, (k, row) in enumerate(body):
        v = cell(k, row, "t")
        try:
            t_ns[i] = stamp_to_ns(v)
        except ValueError:
            raise HarnessError(f"{path}: column {names[cols['t']]!r} is not numeric (line {k}: {v!r})") from None
    xyz = np.column_stack([numbers(c) for c in ("x", "y", "z")])
    q = np.column_stack([numbers(c) for c in ("qw", "qx", "qy", "qz")])
    norm = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(~(np.abs(norm - 1.0) < 0.1))
    if len(bad):
        k = body[bad[0]][0]
        raise HarnessError(f"{path}: line {k}: quaternion norm {norm[bad[0]]:.3g} is not 1; "
                           f"columns used: {', '.join(f'{c}={names[cols[c]]}' for c in POSE_COLUMNS)}")
    back = np.flatnonzero(np.diff(t_ns) < 0)
    if len(back):
        raise HarnessError(f"{path}: line {body[back[0] + 1][0]}: time goes backwards")
    return Trajectory(t_ns, xyz, q / norm[:, None])


def body_cam_matrix(T, where: str) -> np.ndarray | None:
    """``T_body_cam`` from ``datasets.yaml`` (4x4, or None) as float64, or an error naming ``where``."""
    if T is None:
        return None
    try:
        M = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError):
        raise HarnessError(f"{where}: T_body_cam is not a 4x4 matrix of numbers") from None
    if M.shape != (4, 4) or not np.allclose(M[3], [0, 0, 0, 1]):
        raise HarnessError(f"{where}: T_body_cam must be a 4x4 homogeneous matrix, got shape {list(M.shape)}")
    R = M[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-4) or np.linalg.det(R) < 0:
        raise HarnessError(f"{where}: T_body_cam's rotation block is not a rotation")
    return M


# ---------------------------------------------------------------------------------------------
# The official calibration archive (ViViD++ ships calibration_results.zip)
# ---------------------------------------------------------------------------------------------

CALIBRATION_ZIP = "calibration_results.zip"
#: UNVERIFIED: nobody here has seen the inside of calibration_results.zip. What is assumed:
#: 1. Kalibr output ``*camchain*.yaml`` (``camchain-*.yaml`` or ``camchain-imucam-*.yaml``): ``camN:``
#:    mappings with ``rostopic``, ``camera_model: pinhole``, ``intrinsics: [fu, fv, pu, pv]``,
#:    ``distortion_model: radtan|none`` with ``distortion_coeffs: [k1, k2, r1, r2]``, ``resolution:
#:    [w, h]`` (``T_cn_cnm1`` / ``T_cam_imu`` are extrinsics and not used here). The thermal camera is
#:    the ``camN`` whose ``rostopic`` is the configured image topic or names thermal/flir.
#: 2. Otherwise any ``*.yaml`` (files with "therm" in the name first) holding one of the keys in
#:    :data:`THERMAL_K_KEYS` (9 numbers; ``key: n n n ...`` lines as in ViViD's 2019
#:    ``calib_ther_to_rgb.yaml`` ``K_Thermal``), or, in a file named for the thermal camera, a ROS /
#:    OpenCV ``camera_matrix``/``K`` with ``distortion_coefficients``/``D``.
THERMAL_K_KEYS = ("k_thermal", "k_ther", "k_thr", "thermal_k", "k_t")
THERMAL_D_KEYS = ("d_thermal", "d_ther", "d_thr", "dist_thermal", "thermal_d", "d_t")
_GENERIC_K_KEYS = ("camera_matrix", "k", "intrinsic_matrix", "cameramatrix")
_GENERIC_D_KEYS = ("distortion_coefficients", "distortion_coeffs", "d", "dist")
_THERMAL_WORDS = ("thermal", "therm", "flir", "a65", "lwir")


def find_calibration_zip(bag: Path, root: Path) -> Path | None:
    """``calibration_results.zip`` beside the bag, one folder up, or at the dataset root."""
    for d in dict.fromkeys([bag.parent, bag.parent.parent, root]):
        if (d / CALIBRATION_ZIP).is_file():
            return d / CALIBRATION_ZIP
    return None


def _floats(v) -> list[float] | None:
    """Numbers of a YAML value: a (nested) list, a ``{data: [...]}`` mapping or a string of numbers."""
    import re

    if isinstance(v, dict) and "data" in v:
        v = v["data"]
    if isinstance(v, str):
        nums = re.findall(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?", v)
        return [float(x) for x in nums] if nums else None
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return [float(v)]
    if isinstance(v, (list, tuple)):
        out: list[float] = []
        for x in v:
            f = _floats(x)
            if f is None:
                return None
            out += f
        return out
    return None


def _yaml_doc(text: str) -> dict:
    """A YAML mapping, tolerating OpenCV FileStorage (``%YAML:1.0``, ``!!opencv-matrix``); else the
    ``key: numbers`` lines of pykitti-style files."""
    import yaml

    clean = "\n".join(ln for ln in text.splitlines() if not ln.startswith("%YAML")).replace("!!opencv-matrix", "")
    try:
        d = yaml.safe_load(clean)
        if isinstance(d, dict):
            return d
    except yaml.YAMLError:
        pass
    out = {}
    for ln in text.splitlines():
        if ":" in ln:
            k, v = ln.split(":", 1)
            out[k.strip()] = v
    return out


def _flat(d: dict, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for k, v in d.items():
        key = f"{prefix}{str(k).lower()}"
        out[key] = v
        if isinstance(v, dict):
            out.update(_flat(v, key + "."))
    return out


def _kalibr_camera(zpath: Path, member: str, cam: str, c: dict, size) -> ThermalCalibration:
    where = f"{zpath}:{member}: {cam}"
    model = str(c.get("camera_model", "pinhole")).lower()
    intr = _floats(c.get("intrinsics"))
    if model != "pinhole" or intr is None or len(intr) != 4:
        raise HarnessError(f"{where}: expected camera_model pinhole with intrinsics [fu, fv, pu, pv], got {model} {intr}")
    dmodel = str(c.get("distortion_model", "none")).lower()
    coeffs = _floats(c.get("distortion_coeffs")) or []
    if dmodel in ("radtan", "radial-tangential", "plumb_bob") and len(coeffs) in (4, 5):
        dist = np.zeros(5)
        dist[: len(coeffs)] = coeffs
    elif dmodel == "none" or not any(coeffs):
        dist = np.zeros(5)
    else:
        raise HarnessError(f"{where}: distortion model {dmodel!r} {coeffs} is not supported (radtan or none)")
    res = _floats(c.get("resolution"))
    if size is not None and res is not None and tuple(int(r) for r in res) != tuple(size):
        raise HarnessError(f"{where}: calibrated at {int(res[0])}x{int(res[1])}, images are {size[0]}x{size[1]}")
    fu, fv, pu, pv = intr
    K = np.array([[fu, 0, pu], [0, fv, pv], [0, 0, 1]], dtype=np.float64)
    return ThermalCalibration(K, dist, source=f"{zpath.name}:{member} ({cam})")


def read_calibration_zip(path: str | Path, image_topic: str | None = None,
                         size: tuple[int, int] | None = None) -> ThermalCalibration:
    """Thermal intrinsics from ``calibration_results.zip`` (read in place with :mod:`zipfile`).

    What is looked for is an **unverified assumption** (see :data:`CALIBRATION_ZIP`). ``size``
    ``(width, height)`` of the images, checked against a Kalibr ``resolution``. Returns a
    :class:`~harness.datasets.calib.ThermalCalibration` (K, radtan ``dist[5]``, ``source`` naming the
    member); an unreadable archive, or one where nothing matches, is a HarnessError saying what was
    looked for (an inline ``calibration: {K, dist}`` in ``datasets.yaml`` takes precedence over it).
    """
    import re
    import zipfile

    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            members = [n for n in zf.namelist()
                       if n.lower().endswith((".yaml", ".yml")) and "__macosx" not in n.lower()]
            docs = {n: _yaml_doc(zf.read(n).decode("utf-8", "replace")) for n in members}
    except (OSError, zipfile.BadZipFile) as exc:
        raise HarnessError(f"{path}: cannot read the calibration archive: {exc}") from None

    def thermal(text: str) -> bool:
        return any(w in text.lower() for w in _THERMAL_WORDS)

    # 1. Kalibr camera chains
    for n in sorted(m for m in members if "camchain" in Path(m).name.lower()):
        cams = {str(k): v for k, v in docs[n].items() if re.fullmatch(r"cam\d+", str(k)) and isinstance(v, dict)}
        hits = [(k, v) for k, v in cams.items()
                if (image_topic and v.get("rostopic") == image_topic) or thermal(str(v.get("rostopic", "")))]
        if len(hits) > 1:
            raise HarnessError(f"{path}:{n}: several thermal cameras ({', '.join(k for k, _ in hits)}); "
                               f"give calibration K/dist in datasets.yaml")
        if hits:
            return _kalibr_camera(path, n, hits[0][0], hits[0][1], size)
    # 2. any YAML with the thermal camera matrix
    for n in sorted(members, key=lambda m: (not thermal(Path(m).name), m)):
        flat = _flat(docs[n])
        named = thermal(Path(n).name)
        pairs = [(THERMAL_K_KEYS, THERMAL_D_KEYS)] + ([(_GENERIC_K_KEYS, _GENERIC_D_KEYS)] if named else [])
        for kkeys, dkeys in pairs:
            for key, v in flat.items():
                parent, _, last = key.rpartition(".")
                K = _floats(v) if last in kkeys else None
                if K is None or len(K) != 9:
                    continue
                dist = np.zeros(5)
                for dk in dkeys:
                    d = _floats(flat.get(f"{parent}.{dk}" if parent else dk))
                    if d is not None and len(d) in (4, 5):
                        dist[: len(d)] = d
                        break
                return ThermalCalibration(np.asarray(K, dtype=np.float64).reshape(3, 3), dist,
                                          source=f"{path.name}:{n} ({key})")
    raise HarnessError(
        f"{path}: no thermal intrinsics found (looked for Kalibr *camchain*.yaml with a thermal camN, or a "
        f"*.yaml with {'/'.join(THERMAL_K_KEYS)}; YAML files there: {', '.join(members) or 'none'}); "
        f"give calibration K/dist for the dataset in datasets.yaml"
    )


class VividBagSequence(BagSequence):
    """A ViViD++ bag's thermal topic (14-bit, header stamps) with ground truth from a pose CSV.

    ``T_body_cam`` [4, 4]: the thermal camera in the Vicon body frame; applied to the GT when given
    (see the module docstring). ``gt_missing_reason``: why there is no GT when ``gt_csv`` is None
    (the registry says where it looked). ``calibration_source``: where ``camera`` came from.
    """

    def __init__(self, path: str | Path, image_topic: str, camera: CameraModel | None = None,
                 gt_csv: str | Path | None = None, name: str | None = None, dataset: str = "vivid",
                 T_body_cam: np.ndarray | None = None, gt_missing_reason: str | None = None,
                 calibration_source: str | None = None):
        super().__init__(path, image_topic, camera=camera, name=name, dataset=dataset, use_header_stamps=True,
                         bit_depth=14)
        self.gt_csv = Path(gt_csv) if gt_csv else None
        self.T_body_cam = body_cam_matrix(T_body_cam, f"{dataset}/{self.name}")
        #: what the GT poses are poses of: the thermal camera when T_body_cam is known, else the Vicon body
        self.gt_frame = "camera" if self.T_body_cam is not None else "vicon_body"
        self.gt_missing_reason = None if self.gt_csv else (gt_missing_reason or "no ground-truth CSV given")
        self.gt_source = None if self.gt_csv is None else str(self.gt_csv)
        #: "datasets.yaml", "calibration_results.zip:<member> (...)", or nominal when neither was found
        self.calibration_source = calibration_source or ("given" if camera is not None else
                                                         f"nominal pinhole (no calibration in datasets.yaml, no {CALIBRATION_ZIP})")

    def ground_truth(self) -> Trajectory | None:
        """The GT CSV's poses, ``T_world_body @ T_body_cam`` when ``T_body_cam`` is set."""
        if self.gt_csv is None:
            return None
        if not self.gt_csv.is_file():
            raise HarnessError(f"{self.gt_csv}: ground-truth CSV not found")
        traj = read_pose_csv(self.gt_csv)
        if self.T_body_cam is None or len(traj) == 0:
            return traj
        return Trajectory.from_matrices(traj.t_ns, traj.matrices() @ self.T_body_cam)

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        from harness.datasets.poses import check_gt_overlap, interpolate_pose

        gt = self.ground_truth()
        hits, t0, t1 = 0, None, None
        for fr in super().frames(max_frames):
            t0 = fr.t_ns if t0 is None else t0
            t1 = fr.t_ns
            if gt is not None:
                fr.gt_pose = interpolate_pose(gt, fr.t_ns)
                hits += fr.gt_pose is not None
            yield fr
        if gt is not None and len(gt) and t0 is not None and hits == 0:
            check_gt_overlap(gt, t0, t1, self.gt_csv)


class ShinVividSequence(Sequence):
    """``<seq>/Thermal/%06d.png`` + ``Depth_T/%06d.npy`` + ``poses_T.txt`` + ``cam_T.txt`` (Shin et al.).

    Frame ``i`` is file ``Thermal/<number>.png`` (sorted by number) stamped ``(number - base) / fps``:
    ``base`` is 1 (the raw 1-based index the preparation script keeps), or 0 when the folder holds
    ``000000.png`` (a 0-based folder, e.g. one :func:`write_vivid` wrote), see :attr:`number_base`.
    ``gt_depth`` is ``Depth_T/<number>.npy`` at its own size (often not the thermal frame's).
    """

    #: Depth GT is stored at its own size; the depth stage resizes the prediction to it (inverse
    #: depth, bilinear), as ThermalMonoDepth's eval_vivid/eval_depth.py does.
    resize_depth_prediction_to_gt = True

    def __init__(self, folder: str | Path, name: str | None = None, dataset: str = "vivid_shin",
                 fps: float = DEFAULT_FPS, bit_depth: int = 14):
        import cv2

        self.folder = Path(folder)
        self.name = name or self.folder.name
        self.dataset = dataset
        self.source = str(self.folder)
        if not (float(fps) > 0):
            raise HarnessError(f"{self.folder}: fps must be > 0, got {fps}")
        self.fps = float(fps)
        tdir = self.folder / "Thermal"
        numbered = []
        for p in tdir.glob("*.png") if tdir.is_dir() else []:
            try:
                numbered.append((int(p.stem), p))
            except ValueError:
                raise HarnessError(f"{p}: thermal image name is not a frame number (Thermal/%06d.png)") from None
        if not numbered:
            raise HarnessError(f"{tdir}: no Thermal/%06d.png images")
        numbered.sort()
        dup = [a for a, b in zip(numbered, numbered[1:]) if a[0] == b[0]]
        if dup:
            raise HarnessError(f"{tdir}: frame number {dup[0][0]} appears twice ({dup[0][1].name})")
        self._numbers = [n for n, _ in numbered]
        self._files = [p for _, p in numbered]
        #: 1: file numbers are the raw 1-based frame index (the real layout); 0: a 0-based folder
        self.number_base = 0 if self._numbers[0] == 0 else 1
        first = cv2.imread(str(self._files[0]), cv2.IMREAD_UNCHANGED)
        if first is None or first.ndim != 2:
            raise HarnessError(f"{self._files[0]}: unreadable or not single-channel")
        self._shape = first.shape
        self.bit_depth = bit_depth if first.dtype == np.uint16 else 8
        cam = self.folder / "cam_T.txt"
        if not cam.is_file():
            raise HarnessError(f"{cam}: camera intrinsics (3x3) not found")
        try:
            K = np.loadtxt(cam, dtype=np.float64).reshape(3, 3)
        except ValueError as exc:
            raise HarnessError(f"{cam}: not a 3x3 matrix: {exc}") from None
        self.camera = CameraModel(first.shape[1], first.shape[0], K)
        self.depth_dir = self.folder / "Depth_T"
        self.has_depth = self.depth_dir.is_dir() and any(self.depth_dir.glob("*.npy"))
        self._gt: Trajectory | None | bool = False

    def __len__(self) -> int:
        return len(self._files)

    def _stamp(self, i: int) -> int:
        return int(round((self._numbers[i] - self.number_base) * 1e9 / self.fps))

    def ground_truth(self) -> Trajectory | None:
        """``poses_T.txt`` (one row per image, in file-number order), or None with :attr:`gt_missing_reason`."""
        if self._gt is False:
            p = self.folder / "poses_T.txt"
            if not p.is_file():
                self._gt = None
                self.gt_missing_reason = (f"no poses_T.txt in {self.folder} (the preparation script writes it "
                                          f"only with --with-pose)")
            else:
                try:
                    rows = np.loadtxt(p, dtype=np.float64, ndmin=2)
                except ValueError as exc:
                    raise HarnessError(f"{p}: cannot parse poses: {exc}") from None
                if rows.shape[1] != 12:
                    raise HarnessError(f"{p}: expected N x 12 (row-major 3x4) poses, found {rows.shape[1]} columns")
                if len(rows) != len(self._files):
                    raise HarnessError(f"{p}: {len(rows)} poses for {len(self._files)} thermal images")
                T = np.tile(np.eye(4), (len(rows), 1, 1))
                T[:, :3, :] = rows.reshape(-1, 3, 4)
                self._gt = Trajectory.from_matrices(np.array([self._stamp(i) for i in range(len(rows))]), T)
                self.gt_source = str(p)
        return self._gt  # type: ignore[return-value]

    def _depth(self, f: Path) -> np.ndarray | None:
        dp = self.depth_dir / (f.stem + ".npy")
        if not (self.has_depth and dp.is_file()):
            return None
        try:
            depth = np.load(dp)
        except (ValueError, OSError, EOFError) as exc:
            raise HarnessError(f"{dp}: cannot read depth: {exc}") from None
        depth = np.squeeze(depth) if depth.ndim == 3 and 1 in (depth.shape[0], depth.shape[-1]) else depth
        if depth.ndim != 2 or not np.issubdtype(depth.dtype, np.number):
            raise HarnessError(f"{dp}: depth must be a numeric [H, W] array, got {depth.dtype} {list(depth.shape)}")
        return depth.astype(np.float32)

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        gt = self.ground_truth()
        for i, f in enumerate(self._files):
            if max_frames is not None and i >= max_frames:
                return
            img = read_frame_image(f, self._shape, i)
            yield Frame(index=i, t_ns=self._stamp(i), image=img, bit_depth=self.bit_depth,
                        gt_pose=None if gt is None else gt.pose_at(i), gt_depth=self._depth(f))


def write_vivid(seq: Sequence, folder: str | Path, progress: Callable[[int, int], None] | None = None,
                max_frames: int | None = None) -> Path:
    """Write ``seq`` in Shin et al.'s ViViD layout (``Thermal/``, ``Depth_T/``, ``poses_T.txt``,
    ``cam_T.txt``); written to a temporary folder renamed at the end. Stamps are not stored: files are
    numbered 0, 1, 2, ... (0-based, which :class:`ShinVividSequence` recognises by ``000000.png``)."""
    import cv2

    folder = Path(folder)
    if folder.exists():
        raise HarnessError(f"{folder}: already exists; remove it or choose another folder")
    try:
        total = len(seq)
    except TypeError:
        total = 0
    poses = []
    n = 0
    with atomic_folder(folder) as tmp:
        (tmp / "Thermal").mkdir(parents=True)
        for fr in seq.frames(max_frames=max_frames):
            if not cv2.imwrite(str(tmp / "Thermal" / f"{n:06d}.png"), fr.image):
                raise HarnessError(f"{tmp}: cannot write image {n}")
            if fr.gt_depth is not None:
                (tmp / "Depth_T").mkdir(exist_ok=True)
                np.save(tmp / "Depth_T" / f"{n:06d}.npy", np.asarray(fr.gt_depth, np.float32))
            if fr.gt_pose is not None:
                poses.append(fr.gt_pose.matrix()[:3].reshape(-1))
            n += 1
            if progress is not None:
                progress(n, max(total, n))
        if n == 0:
            raise HarnessError(f"{folder}: sequence {seq.name!r} yielded no frames; nothing written")
        if poses:
            if len(poses) != n:
                raise HarnessError(f"{folder}: {len(poses)} of {n} frames have a pose; poses_T.txt needs all")
            np.savetxt(tmp / "poses_T.txt", np.array(poses), fmt="%.9e")
        np.savetxt(tmp / "cam_T.txt", np.asarray(seq.camera.K), fmt="%.9f")
    return folder
