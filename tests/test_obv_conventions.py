"""The OBV reader's camera-IMU extrinsic and time shift, pinned to Kalibr's documented conventions.

What Kalibr says (ethz-asl/kalibr: wiki "yaml formats"; ``IccUtil.printResultTxt``, which prints
``T_ci: (imu0 to cam0)`` = ``getResultTrafoImuToCam`` and ``T_ic: (cam0 to imu0)`` = its inverse;
``IccSensors.addCameraErrorTerms``, which evaluates a camera observation stamped ``t_cam`` at IMU
time ``t_cam + shift``):

- ``T_cam_imu`` / ``T_ci`` takes IMU-frame coordinates to camera coordinates; ``T_ic`` takes camera
  coordinates to the IMU frame. The reader's ``T_imu_cam`` (camera points into the IMU frame) is
  ``T_ic``, i.e. ``inv(T_cam_imu)``.
- ``timeshift_cam_imu`` / ``timeshift cam0 to imu0``: ``t_imu = t_cam + shift``. An instant the
  camera stamps ``t`` the IMU stamps ``t + shift``, so IMU stamps come onto the camera clock as
  ``t_imu - shift``.

The truth here is geometry and a clock, not the reader's formulas: the rig is where the camera's
optical centre lies in the IMU frame and which IMU-frame directions its axes point along (a rotation
that is not its own transpose, so reading the extrinsic backwards shows); the IMU stream holds one
gyro pulse, a roll about the optical axis, at a known camera-clock instant. The flipped calibrations
at the end show that the same checks fail by a wide margin when the direction or the sign is turned.
"""

from __future__ import annotations

import csv
import re
from typing import Iterator

import numpy as np
import pytest
from bag_helpers import decoded
from fixtures_formats import DT, H, KALIBR_TXT, T0, THERMAL_TXT, W, pattern

from harness.core.sequence import CameraModel, Frame, ImuBatch, Sequence
from harness.datasets.calib import parse_kalibr_report
from harness.datasets.obv.bag import ObvBagSequence
from harness.datasets.obv.calibration import load_calibration
from harness.datasets.obv.extracted import ObvExtractedSequence
from harness.datasets.obv.writer import write_obv_bag

SHIFT_S = -0.0288  # the handheld rig's Kalibr shift (calibration/Handheld_imu_cam.txt, rounded)
SHIFT_NS = -28_800_000
RATE = 0.7  # rad/s, the camera's roll about its optical axis during the pulse
IMU_DT = 10_000_000  # 100 Hz
T_PULSE = T0 + 7 * IMU_DT  # camera clock; between frame 2 (66.7 ms) and frame 3 (100 ms)
N_FRAMES = 5


def _rig() -> tuple[np.ndarray, np.ndarray]:
    """Camera axes as columns (x, y, z in IMU coordinates) and the optical centre in the IMU frame (m)."""
    axis = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)
    ang = 1.1  # rad; R^T is then a rotation 2.2 rad away from R
    Kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    axes = np.eye(3) + np.sin(ang) * Kx + (1 - np.cos(ang)) * Kx @ Kx
    centre = np.array([0.05, -0.12, 0.20])
    return axes, centre


def _truth() -> np.ndarray:
    axes, centre = _rig()
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = axes, centre
    return T


class _PulseRig(Sequence):
    """Five 64x48 frames at ``T0 + i*DT``; IMU at 100 Hz on the camera clock, at rest except one
    sample at :data:`T_PULSE` where the camera rolls about its optical axis at :data:`RATE` (the
    gyro reads that rate in the IMU frame: ``RATE * camera z axis``)."""

    name = "rig"
    dataset = "test"
    has_imu = True
    bit_depth = 16
    n_frames = N_FRAMES

    def __init__(self, shift_s: float = SHIFT_S):
        self.camera = CameraModel(W, H, np.array([[50.0, 0, 31.5], [0, 50.0, 23.5], [0, 0, 1]]), np.zeros(5))
        self.T_imu_cam = _truth()
        self.imu_time_offset_s = shift_s

    def imu_stamps(self) -> np.ndarray:
        return np.arange(T0 - 3 * IMU_DT, T0 + (N_FRAMES - 1) * DT + 1, IMU_DT, dtype=np.int64)

    def gyro(self, t: int) -> np.ndarray:
        return RATE * _rig()[0][:, 2] if t == T_PULSE else np.zeros(3)

    def frames(self, max_frames: int | None = None) -> Iterator[Frame]:
        t_imu = self.imu_stamps()
        n = N_FRAMES if max_frames is None else min(N_FRAMES, max_frames)
        for i in range(n):
            t = T0 + i * DT
            sel = t_imu[(t_imu <= t) & ((t_imu > t - DT) if i else True)]
            imu = ImuBatch(sel.copy(), np.array([self.gyro(int(s)) for s in sel]).reshape(-1, 3),
                           np.tile([0.0, 0.0, 9.81], (len(sel), 1)))
            yield Frame(index=i, t_ns=t, image=pattern(i), bit_depth=16, imu=imu)

    def ground_truth(self):
        return None


def _fmt(M: np.ndarray) -> str:
    return np.array2string(np.asarray(M, np.float64), precision=12, suppress_small=True, max_line_width=200)


def _kalibr_txt(T_imu_cam: np.ndarray, shift_s: float) -> str:
    """A result text laid out as Kalibr prints it (and as OBV ships it): T_ci first, then T_ic."""
    return (
        "Calibration results\n===================\n\nTransformation (cam0):\n-----------------------\n"
        f"T_ci:  (imu0 to cam0): \n{_fmt(np.linalg.inv(T_imu_cam))}\n\n"
        f"T_ic:  (cam0 to imu0): \n{_fmt(T_imu_cam)}\n\n"
        f"timeshift cam0 to imu0: [s] (t_imu = t_cam + shift)\n{shift_s!r}\n"
    )


def _camchain(T_imu_cam: np.ndarray, shift_s: float) -> str:
    """A ``camchain-imucam.yaml``: ``T_cam_imu`` (IMU -> camera coordinates) and ``timeshift_cam_imu``."""
    rows = "\n".join(f"  - [{', '.join(repr(float(v)) for v in r)}]" for r in np.linalg.inv(T_imu_cam))
    return f"cam0:\n  camera_model: pinhole\n  T_cam_imu:\n{rows}\n  timeshift_cam_imu: {shift_s!r}\n"


def _matrix_after(text: str, label: str) -> np.ndarray:
    """The 4x4 printed right after ``label`` (read here by regex, not by the reader's parser)."""
    m = re.search(re.escape(label) + r"[^\[]*(\[\[.*?\]\])", text, re.S)
    assert m, f"no {label!r} block"
    return np.array([float(v) for v in re.findall(r"[-+]?\d*\.?\d+(?:[eE][-+]?\d+)?", m.group(1))]).reshape(4, 4)


def _errors(T: np.ndarray, frames: list[Frame]) -> tuple[float, float, float, float]:
    """How far a delivered extrinsic and IMU stream are from the rig: (optical-centre error m,
    rotation error rad, pulse stamp error s, camera-frame roll-rate error rad/s)."""
    axes, centre = _rig()
    pos = float(np.linalg.norm(T[:3, 3] - centre))
    cos = (np.trace(T[:3, :3].T @ axes) - 1) / 2
    rot = float(np.arccos(np.clip(cos, -1, 1)))
    t = np.concatenate([f.imu.t_ns for f in frames])
    g = np.concatenate([f.imu.gyro for f in frames])
    k = int(np.argmax(np.linalg.norm(g, axis=1)))
    dt = (int(t[k]) - T_PULSE) * 1e-9
    rate = float(np.linalg.norm(T[:3, :3].T @ g[k] - [0, 0, RATE]))  # the roll, back in the camera frame
    return pos, rot, dt, rate


def _pulse_frame(frames: list[Frame]) -> int:
    return next(f.index for f in frames if np.any(f.imu.gyro != 0))


@pytest.fixture
def bag(tmp_path):
    return write_obv_bag(_PulseRig(), tmp_path / "rig.bag")


def test_writer_states_kalibr_conventions(bag):
    """The writer's bag and text say what Kalibr's would: IMU stamps ``t_cam + shift``, ``T_ic``
    taking camera points (the optical centre, a point ahead) into the IMU frame, ``T_ci`` back."""
    text = (bag.parent / "rig_imu_cam.txt").read_text()
    axes, centre = _rig()
    T_ic = _matrix_after(text, "T_ic:  (cam0 to imu0)")
    T_ci = _matrix_after(text, "T_ci:  (imu0 to cam0)")
    np.testing.assert_allclose(T_ic @ [0, 0, 0, 1], [*centre, 1], atol=1e-9)  # the camera's origin
    np.testing.assert_allclose(T_ic @ [0, 0, 2, 1], [*(centre + 2 * axes[:, 2]), 1], atol=1e-9)  # 2 m ahead
    np.testing.assert_allclose(T_ci @ [*centre, 1], [0, 0, 0, 1], atol=1e-9)
    shift = re.search(r"timeshift cam0 to imu0: \[s\] \(t_imu = t_cam \+ shift\)\n(\S+)", text)
    assert shift and float(shift.group(1)) == SHIFT_S
    msgs = decoded(bag, "/imu/data")
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs])
    gyro = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z] for m in msgs])
    moving = np.linalg.norm(gyro, axis=1) > 0
    assert stamps[moving].tolist() == [T_PULSE + SHIFT_NS]  # t_imu = t_cam + shift
    np.testing.assert_allclose(gyro[moving], [RATE * axes[:, 2]])  # in the IMU frame


@pytest.mark.parametrize("calibration", ["writer", "kalibr_txt", "camchain"])
def test_reader_delivers_rig_extrinsic_and_camera_clock(bag, calibration):
    """From the writer's text, a Kalibr result text or a camchain yaml, the reader gives the rig's
    ``T_imu_cam`` and the pulse at its camera-clock instant, in the frame after it."""
    if calibration == "kalibr_txt":
        (bag.parent / "rig_imu_cam.txt").write_text(_kalibr_txt(_truth(), SHIFT_S))
    elif calibration == "camchain":
        (bag.parent / "rig_imu_cam.txt").write_text(_camchain(_truth(), SHIFT_S))
    cal = load_calibration(bag, None, None, None)
    assert cal.imu_time_offset_s == SHIFT_S
    seq = ObvBagSequence(bag, cal)
    frames = list(seq.frames())
    pos, rot, dt, rate = _errors(seq.T_imu_cam, frames)
    assert pos < 1e-9 and rot < 1e-6 and dt == 0.0 and rate < 1e-9
    assert _pulse_frame(frames) == 3
    np.testing.assert_array_equal(np.concatenate([f.imu.t_ns for f in frames]), _PulseRig().imu_stamps())


@pytest.mark.parametrize("flip", ["sign", "direction"])
def test_extracted_folder_same_conventions(tmp_path, flip):
    """The toolkit's folder (``rosbagTimestamp`` on the IMU clock) comes onto the camera clock the same
    way; the flipped text shows the check would see it."""
    import cv2

    d = tmp_path / "H_rig"
    (d / "thermal").mkdir(parents=True)
    for i in range(N_FRAMES):
        cv2.imwrite(str(d / "thermal" / f"{T0 + i * DT}.png"), pattern(i))
    rig = _PulseRig()
    with open(d / "_slash_imu_slash_data.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["rosbagTimestamp", "x", "y", "z", "w", "x", "y", "z", "x", "y", "z"])
        for t in rig.imu_stamps():
            w.writerow([int(t) + SHIFT_NS, 0, 0, 0, 1, *rig.gyro(int(t)), 0, 0, 9.81])
    (tmp_path / "H_rig_thermal.txt").write_text(THERMAL_TXT)
    (tmp_path / "H_rig_imu_cam.txt").write_text(_kalibr_txt(_truth(), SHIFT_S))
    seq = ObvExtractedSequence(d, load_calibration(tmp_path / "H_rig.bag", None, None, None))
    frames = list(seq.frames())
    pos, rot, dt, rate = _errors(seq.T_imu_cam, frames)
    assert pos < 1e-9 and rot < 1e-6 and dt == 0.0 and rate < 1e-9 and _pulse_frame(frames) == 3
    bad = _kalibr_txt(_truth(), -SHIFT_S) if flip == "sign" else _kalibr_txt(np.linalg.inv(_truth()), SHIFT_S)
    (tmp_path / "H_rig_imu_cam.txt").write_text(bad)
    seq = ObvExtractedSequence(d, load_calibration(tmp_path / "H_rig.bag", None, None, None))
    pos, rot, dt, rate = _errors(seq.T_imu_cam, list(seq.frames()))
    assert (abs(dt) > 0.05) if flip == "sign" else (pos > 0.1 and rot > 2.0)


@pytest.mark.parametrize("form", ["kalibr_txt", "camchain"])
@pytest.mark.parametrize("flip", ["sign", "direction"])
def test_flipped_calibration_is_far_from_the_rig(bag, form, flip):
    """A text with the shift's sign turned puts the pulse 2 |shift| = 57.6 ms early (in frame 1);
    one with the extrinsic backwards misplaces the optical centre by decimetres, turns the axes by
    2.2 rad and reads the roll about the wrong axis. The checks above would not pass either."""
    write = _kalibr_txt if form == "kalibr_txt" else _camchain
    bad = write(_truth(), -SHIFT_S) if flip == "sign" else write(np.linalg.inv(_truth()), SHIFT_S)
    (bag.parent / "rig_imu_cam.txt").write_text(bad)
    seq = ObvBagSequence(bag, load_calibration(bag, None, None, None))
    frames = list(seq.frames())
    pos, rot, dt, rate = _errors(seq.T_imu_cam, frames)
    if flip == "sign":
        assert dt == pytest.approx(2 * SHIFT_S, abs=1e-9) and _pulse_frame(frames) == 1
    else:
        assert pos > 0.1 and rot == pytest.approx(2.2, abs=1e-6) and rate > 0.5


def test_handheld_extrinsic_matches_the_rig_drawing(tmp_path):
    """OBV's own handheld result (layout and numbers of calibration/Handheld_imu_cam.txt) read as
    ``T_ic``: the RGB camera's axes against the IMU's as calibration/sensor_coordinate_systems.pdf draws
    them (camera x right, y down, z forward; IMU x left, z up, so y back), the camera below and ahead
    of the IMU, and IMU stamps 28.8 ms smaller than the camera's for one instant (as when the camera
    stamps its frames late). This rotation is nearly
    its own transpose, so the drawing alone cannot tell the direction: the labels do (tests above)."""
    (tmp_path / "imu_cam.txt").write_text(KALIBR_TXT)
    T, shift = parse_kalibr_report(tmp_path / "imu_cam.txt")
    R = T[:3, :3]
    np.testing.assert_allclose(R[:, 0], [-1, 0, 0], atol=0.05)  # camera x (rig right) = -IMU x
    np.testing.assert_allclose(R[:, 1], [0, 0, -1], atol=0.05)  # camera y (down) = -IMU z
    np.testing.assert_allclose(R[:, 2], [0, -1, 0], atol=0.05)  # camera z (forward) = -IMU y
    assert T[2, 3] < -0.05 and T[1, 3] < -0.05  # below (-z) and ahead (-y) of the IMU
    assert shift == pytest.approx(-0.0288)
