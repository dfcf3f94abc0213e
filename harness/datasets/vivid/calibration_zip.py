"""Thermal intrinsics from ViViD++'s official ``calibration_results.zip``, read in place.

Its member names and keys are *unverified* (:data:`CALIBRATION_ZIP` says what is assumed). An
inline ``calibration: {K, dist}`` in ``datasets.yaml`` takes precedence over the archive, and a
nominal pinhole is used when there is neither (:attr:`VividBagSequence.calibration_source
<harness.datasets.vivid.bag.VividBagSequence.calibration_source>` says which).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.datasets.calib import ThermalCalibration
from harness.errors import HarnessError

CALIBRATION_ZIP = "calibration_results.zip"
#: UNVERIFIED: nobody here has seen the inside of calibration_results.zip. What is assumed:
#: 1. Kalibr output ``*camchain*.yaml`` (``camchain-*.yaml`` or ``camchain-imucam-*.yaml``): ``camN:``
#:    mappings with ``rostopic``, ``camera_model: pinhole``, ``intrinsics: [fu, fv, pu, pv]``,
#:    ``distortion_model: radtan|none`` with ``distortion_coeffs: [k1, k2, r1, r2]``, ``resolution:
#:    [w, h]`` (``T_cn_cnm1`` / ``T_cam_imu`` are extrinsics and not used here). The thermal camera is
#:    the ``camN`` whose ``rostopic`` is the configured image topic or names thermal/flir.
#: 2. Otherwise any ``*.yaml`` (files with "therm" in the name first) holding one of the keys in
#:    :data:`THERMAL_K_KEYS` (9 numbers; ``key: n n n ...`` lines as in ViViD's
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
