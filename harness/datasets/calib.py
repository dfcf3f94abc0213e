"""Calibration text: numpy-style array dumps (OdomBeyondVision) and Kalibr camera-IMU reports.

OdomBeyondVision ships ``calibration/<Platform>_thermal.txt`` holding printed numpy arrays (a 3x3
camera matrix and the 5 distortion coefficients ``k1 k2 p1 p2 k3``), and Kalibr reports
(``results-imucam-*.txt``) with ``T_ic: (cam0 to imu0)`` and ``timeshift cam0 to imu0: [s]
(t_imu = t_cam + shift)``. The parsers here read the arrays by their labels when present and by
their shapes otherwise, so small layout differences do not matter.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.errors import HarnessError

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


@dataclass(frozen=True)
class ThermalCalibration:
    """Intrinsics ``K [3, 3]``, distortion ``[5]`` and optionally camera->IMU extrinsics and time shift."""

    K: np.ndarray
    dist: np.ndarray
    T_imu_cam: np.ndarray | None = None  # [4, 4] maps camera points into the IMU frame
    imu_time_offset_s: float = 0.0  # t_imu = t_cam + offset
    source: str = ""
    stereo_R: np.ndarray | None = None  # [3, 3] right from left (X_right = R X_left + t)
    stereo_t: np.ndarray | None = None  # [3] metres
    T_rgb_cam: np.ndarray | None = None  # [4, 4] pose of the thermal camera in the RGB camera's frame (OBV)
    notes: tuple[str, ...] = ()  # how the extrinsics were put together, for `harness info`


def array_blocks(text: str) -> list[tuple[str, np.ndarray]]:
    """Every bracketed numpy-style array in ``text`` with the label text just before it.

    ``[[1 2 3] [4 5 6]]`` -> a 2x3 array; ``[1, 2, 3]`` -> a 1-D array. The label is the text
    between the previous array (or line start) and the opening bracket, lower-cased.
    """
    out: list[tuple[str, np.ndarray]] = []
    i, n, last_end = 0, len(text), 0
    while i < n:
        if text[i] != "[":
            i += 1
            continue
        depth, j = 0, i
        while j < n:
            if text[j] == "[":
                depth += 1
            elif text[j] == "]":
                depth -= 1
                if depth == 0:
                    break
            j += 1
        block = text[i : j + 1]
        rows = re.findall(r"\[([^\[\]]*)\]", block)
        vals = [[float(v) for v in re.findall(_NUM, r)] for r in rows]
        vals = [r for r in vals if r]
        label = text[last_end:i].strip().lower()
        if vals and all(len(r) == len(vals[0]) for r in vals):
            arr = np.array(vals, dtype=np.float64)
            if "[[" not in block.replace(" ", "").replace("\n", ""):
                arr = arr.reshape(-1)
            out.append((label, arr))
        last_end = j + 1
        i = j + 1
    return out


def parse_thermal_txt(path: str | Path) -> ThermalCalibration:
    """A numpy-dump calibration file -> K and distortion (first 3x3 block = K, first 4/5-vector = dist)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise HarnessError(f"{path}: cannot read calibration: {exc.strerror}") from None
    K = dist = sR = st = None
    for label, arr in array_blocks(text):
        flat = arr.reshape(-1)
        last = label.splitlines()[-1] if label else ""
        if "stereo r" in last and arr.size == 9:
            sR = arr.reshape(3, 3)
        elif "stereo t" in last and arr.size == 3:
            st = flat
        elif K is None and arr.size == 9 and ("dist" not in label):
            K = arr.reshape(3, 3)
        elif dist is None and flat.size in (4, 5) and ("dist" in label or K is not None or "k1" in label):
            dist = np.concatenate([flat, np.zeros(5 - flat.size)]) if flat.size == 4 else flat
    if K is None or dist is None:
        raise HarnessError(
            f"{path}: no camera matrix (3x3) and distortion (5 values) found in this calibration file"
        )
    if abs(K[2, 2] - 1.0) > 1e-6 or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise HarnessError(f"{path}: the 3x3 array found is not a camera matrix: {K.tolist()}")
    imu = None
    try:
        imu = parse_kalibr_report(path)
    except HarnessError:
        pass
    T_rgb = parse_rgb_to(path, "thermal", text=text)
    return ThermalCalibration(
        K=K, dist=dist, T_imu_cam=None if imu is None else imu[0],
        imu_time_offset_s=0.0 if imu is None else imu[1], source=str(path), stereo_R=sR, stereo_t=st,
        T_rgb_cam=None if T_rgb is None else rgb_extrinsic_as_pose(T_rgb),
    )


EXTRINSIC_CONVENTION = "pose"
"""How OBV's ``Transformation_RGB_to_<X>`` is read (the dataset does not say): ``"pose"`` = the
pose of sensor X in the RGB camera's frame (it maps X-frame points into the RGB frame), the reading
that the thermal file's own comment, "Thermal camera's orientation (quaternion) in rgb camera's
system", suggests; ``"points"`` = it maps RGB-frame points into X's frame. Unverified against the
data (the rotations are nearly the identity, so only the translations' signs differ)."""


def parse_rgb_to(path: str | Path, target: str, text: str | None = None) -> np.ndarray | None:
    """OBV's ``Transformation_RGB_to_<target>`` array (3x4 or 4x4) as written, as a 4x4; None when absent.

    ``calibration/Handheld_thermal.txt`` holds ``Transformation_RGB_to_Thermal [m]`` (3x4) and
    ``Handheld_lidar.txt`` ``Transformation_RGB_to_LiDAR [m]`` (4x4) (MAPS-Lab/OdomBeyondVision).
    """
    path = Path(path)
    if text is None:
        try:
            text = path.read_text()
        except OSError as exc:
            raise HarnessError(f"{path}: cannot read calibration: {exc.strerror}") from None
    m = re.search(rf"rgb_to_{re.escape(target)}", text, flags=re.IGNORECASE)
    if m is None:
        return None
    rest = re.sub(r"\[\s*[a-zA-Z]+\s*\]", "", text[m.end():])  # units such as "[m]" are not arrays
    blocks = array_blocks(rest)
    if not blocks:
        raise HarnessError(f"{path}: Transformation_RGB_to_{target} has no array after it")
    arr = blocks[0][1]
    if arr.shape == (3, 4):
        arr = np.vstack([arr, [0.0, 0.0, 0.0, 1.0]])
    if arr.shape != (4, 4):
        raise HarnessError(f"{path}: Transformation_RGB_to_{target} is {arr.shape}, expected 3x4 or 4x4")
    return arr.astype(np.float64)


def rgb_extrinsic_as_pose(T: np.ndarray, convention: str = EXTRINSIC_CONVENTION) -> np.ndarray:
    """``T_rgb_x`` (pose of X in the RGB frame) from OBV's ``Transformation_RGB_to_X`` (see
    :data:`EXTRINSIC_CONVENTION`)."""
    if convention == "pose":
        return np.asarray(T, dtype=np.float64)
    if convention == "points":
        return np.linalg.inv(T)
    raise HarnessError(f"extrinsic convention must be 'pose' or 'points', got {convention!r}")


def kalibr_cam0_focal(path: str | Path) -> float | None:
    """The mean focal length of cam0 in a Kalibr report (``Focal length: [fx, fy]``); None when absent."""
    try:
        text = Path(path).read_text()
    except OSError:
        return None
    m = re.search(r"Focal length:\s*\[\s*(" + _NUM + r")\s*,\s*(" + _NUM + r")", text)
    return None if m is None else 0.5 * (float(m.group(1)) + float(m.group(2)))


def parse_kalibr_report(path: str | Path) -> tuple[np.ndarray, float]:
    """A Kalibr ``results-imucam`` report (or camchain yaml) -> ``(T_imu_cam [4, 4], t_imu - t_cam in s)``.

    Accepts ``T_ic: (cam0 to imu0)`` (used as is) or ``T_ci: (imu0 to cam0)`` (inverted), a 3x3
    rotation alone (translation zero), and ``timeshift cam0 to imu0: [s] (t_imu = t_cam + shift)``.
    A camchain yaml's ``T_cam_imu`` (imu -> cam) and ``timeshift_cam_imu`` are read too. These are
    Kalibr's own conventions (``IccUtil.printResultTxt`` prints ``T_ci`` = IMU-to-camera and ``T_ic``
    its inverse; wiki "yaml formats": ``T_cam_imu`` "from IMU to camera coordinates",
    ``timeshift_cam_imu`` "t_imu = t_cam + shift"); tests/test_obv_conventions.py pins them.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise HarnessError(f"{path}: cannot read Kalibr report: {exc.strerror}") from None
    chain = _camchain(text)
    if chain is not None:
        return chain
    T = T_inv = None
    for label, arr in array_blocks(text):
        last = label.splitlines()[-1] if label else ""
        if arr.shape in ((4, 4), (3, 3), (3, 4)):
            M = np.eye(4)
            M[: arr.shape[0], : arr.shape[1]] = arr
            if T is None and ("t_ic" in last or "cam0 to imu0" in last):
                T = M
            elif T_inv is None and ("t_ci" in last or "imu0 to cam0" in last or "t_cam_imu" in last):
                T_inv = np.linalg.inv(M)
    T = T if T is not None else T_inv
    if T is None:
        raise HarnessError(f"{path}: no T_ic (cam0 to imu0) or T_ci transform found in this Kalibr report")
    shift = 0.0
    m2 = re.search(r"timeshift_cam_imu\s*:\s*(" + _NUM + ")", text)
    if m2:
        shift = float(m2.group(1))
    else:
        m = re.search(r"timeshift[^\n]*\n\s*(" + _NUM + r")", text, re.I)
        if m:
            shift = float(m.group(1))
    return T, shift


def _camchain(text: str) -> tuple[np.ndarray, float] | None:
    """A Kalibr ``camchain-imucam.yaml``: ``cam0.T_cam_imu`` (imu -> cam, inverted) and ``timeshift_cam_imu``."""
    if "T_cam_imu" not in text:
        return None
    import yaml

    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        return None
    if not isinstance(data, dict):
        return None
    cam = data.get("cam0") or next((v for v in data.values() if isinstance(v, dict) and "T_cam_imu" in v), None)
    if not isinstance(cam, dict) or "T_cam_imu" not in cam:
        return None
    T_cam_imu = np.asarray(cam["T_cam_imu"], dtype=np.float64)
    if T_cam_imu.shape != (4, 4):
        return None
    return np.linalg.inv(T_cam_imu), float(cam.get("timeshift_cam_imu", 0.0))


def format_thermal_txt(K: np.ndarray, dist: np.ndarray, stereo_R: np.ndarray | None = None,
                       stereo_t: np.ndarray | None = None) -> str:
    """The numpy-dump text :func:`parse_thermal_txt` reads (as OdomBeyondVision prints it)."""

    def fmt(a) -> str:
        return np.array2string(np.asarray(a, dtype=np.float64), separator=", ", precision=12,
                               floatmode="maxprec", max_line_width=120)

    text = f"thermal camera matrix K:\n{fmt(K)}\n\ndistortion (k1 k2 p1 p2 k3):\n{fmt(np.reshape(dist, (1, -1)))}\n"
    if stereo_R is not None and stereo_t is not None:
        text += f"\nstereo R (right from left):\n{fmt(stereo_R)}\n\nstereo t (metres):\n{fmt(np.reshape(stereo_t, -1))}\n"
    return text


def format_kalibr_report(T_imu_cam: np.ndarray, shift_s: float) -> str:
    """A minimal Kalibr-style ``results-imucam`` text with ``T_ic`` and the time shift."""
    with np.printoptions(precision=10, suppress=True):
        T = np.asarray(T_imu_cam, dtype=np.float64)
        return (
            "Calibration results\n===================\n\nTransformation (cam0):\n-----------------------\n"
            f"T_ci:  (imu0 to cam0): \n{np.linalg.inv(T)}\n\nT_ic:  (cam0 to imu0): \n{T}\n\n"
            f"timeshift cam0 to imu0: [s] (t_imu = t_cam + shift)\n{shift_s!r}\n"
        )
