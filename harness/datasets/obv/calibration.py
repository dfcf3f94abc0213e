"""An OdomBeyondVision sequence's calibration: the thermal text, the Kalibr camera-IMU report, and
the thermal camera in the GT body frame.

**Clocks and extrinsic (Kalibr's conventions, checked against its sources; pinned by
tests/test_obv_conventions.py).** OBV's ``calibration/<Platform>_imu_cam.txt`` are Kalibr result
texts; Kalibr prints ``T_ci: (imu0 to cam0)`` (IMU -> camera coordinates; a camchain's
``T_cam_imu``) and ``T_ic: (cam0 to imu0)``, its inverse (ethz-asl/kalibr,
``kalibr_imu_camera_calibration/IccUtil.py`` ``printResultTxt``; wiki "yaml formats"). ``T_ic`` maps
camera points into the IMU frame and is ``T_imu_cam`` as is. Its ``timeshift cam0 to imu0`` is
``t_imu = t_cam + shift`` (an observation stamped ``t_cam`` sits at IMU time ``t_cam + shift``:
``IccSensors.py`` ``addCameraErrorTerms``), so IMU stamps come onto the camera clock as
``t_cam = t_imu - offset`` (a negative offset: the IMU's stamp of an instant is smaller than the
camera's). OBV's Kalibr cam0 is the RGB camera; the thermal camera's extrinsic is composed with
RGB->thermal and the shift is used as is (see :func:`load_calibration`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from harness.datasets.calib import ThermalCalibration, parse_thermal_txt
from harness.errors import HarnessError


def calibration_beside(bag: Path) -> list[Path]:
    """Where a calibration text for ``bag`` may lie: ``<stem>_thermal.txt`` and ``<stem>_imu_cam.txt``."""
    return [bag.with_name(bag.stem + "_thermal.txt"), bag.with_name(bag.stem + "_imu_cam.txt")]


def load_calibration(bag: Path, calib_file: str | Path | None, imu_cam_file: str | Path | None,
                     inline: ThermalCalibration | None) -> ThermalCalibration:
    """Calibration from an explicit file, else the text beside the bag, else the inline values.

    Raises :class:`HarnessError` naming every place it looked when none is found.
    """
    from harness.datasets.calib import parse_kalibr_report

    looked: list[str] = []
    cal = None
    cands = [Path(calib_file)] if calib_file else []
    cands.append(calibration_beside(bag)[0])
    for c in cands:
        looked.append(str(c))
        if c.is_file():
            cal = parse_thermal_txt(c)
            break
    if cal is None and inline is not None:
        cal = inline
    if cal is None:
        raise HarnessError(
            f"{bag}: no thermal calibration found (looked at {', '.join(looked)} and datasets.yaml inline "
            f"'calibration'); put the OBV calibration/*_thermal.txt there or give K and dist in datasets.yaml"
        )
    imu_files = [Path(imu_cam_file)] if imu_cam_file else []
    imu_files.append(calibration_beside(bag)[1])
    for f in imu_files:
        if f.is_file():
            T, shift = parse_kalibr_report(f)
            cal = dataclasses.replace(cal, T_imu_cam=T, imu_time_offset_s=shift,
                                      notes=cal.notes + (f"T_imu_cam from {f.name}",))
            cal = _thermal_in_imu(cal, f)
            break
    return cal


def _thermal_in_imu(cal: ThermalCalibration, kalibr: Path) -> ThermalCalibration:
    """Kalibr's cam0 in OBV's ``Handheld_imu_cam.txt`` is the RGB camera, not the thermal one, and
    its focal length says so. When that focal length differs from the thermal K's by more than 10 %
    and the thermal calibration gives the RGB->thermal transform, compose:
    ``T_imu_thermal = T_imu_rgb T_rgb_thermal``."""
    from harness.datasets.calib import kalibr_cam0_focal

    f0 = kalibr_cam0_focal(kalibr)
    fx = 0.5 * (float(cal.K[0, 0]) + float(cal.K[1, 1]))
    if f0 is None or abs(f0 - fx) <= 0.1 * fx:
        return cal  # cam0 is the thermal camera (or the report does not say)
    if cal.T_rgb_cam is None:
        return dataclasses.replace(cal, notes=cal.notes + (
            f"{kalibr.name}: cam0 (f {f0:.0f} px) is not the thermal camera (f {fx:.0f} px) and no "
            f"RGB->thermal transform was found: T_imu_cam is cam0's",))
    return dataclasses.replace(cal, T_imu_cam=cal.T_imu_cam @ cal.T_rgb_cam, notes=cal.notes + (
        f"{kalibr.name}: cam0 (f {f0:.0f} px) is the RGB camera; T_imu_cam = T_imu_rgb T_rgb_thermal",))


def body_cam_from_lidar(lidar_txt: Path, cal: ThermalCalibration) -> np.ndarray | None:
    """``T_body_cam`` for the handheld GT (the A-LOAM body is the LiDAR): ``T_lidar_rgb T_rgb_thermal``
    from ``Handheld_lidar.txt``'s RGB->LiDAR and the thermal text's RGB->thermal; None without both."""
    from harness.datasets.calib import parse_rgb_to, rgb_extrinsic_as_pose

    if cal.T_rgb_cam is None or not lidar_txt.is_file():
        return None
    T = parse_rgb_to(lidar_txt, "lidar")
    if T is None:
        return None
    return np.linalg.inv(rgb_extrinsic_as_pose(T)) @ cal.T_rgb_cam
