# tidy-harness dataset registry (loaded by harness/datasets/registry.py).
#
# This file ships inside the package (harness/datasets.yaml, package data), so an installed harness
# finds it without a checkout. Users extend or override it with a file of the same schema at
# ${TIDY_DATASETS:-~/.config/tidy-harness/datasets.yaml}: its datasets are merged key by key over
# these (a dataset's `roots:` list is appended to, so it adds places to look), and every command
# that reads data takes --root DIR to point at another copy.
#
# Paths expand ${VAR} and ${VAR:-default} and a leading ~.
#
# Dataset keys: reader, root, roots, url, description, topics, calibration, T_body_cam, tonemap,
# fps, sequences, aliases.   Sequence keys: file, folder, gt_csv, split, topics, calibration,
# T_body_cam, fps, and for synthetic ones scene, trajectory, noise, frames, seed, stereo, depth,
# width, height.

version: 1

datasets:
  obv:
    reader: obv
    description: OdomBeyondVision (Li et al., IROS 2022), handheld/UGV thermal + IMU + LiDAR-odometry GT
    url: https://github.com/MAPS-Lab/OdomBeyondVision
    root: ${TIDY_DATA:-~/datasets}/OdomBeyondVision
    # Bags are found by file name anywhere under the root. The name -> bag table is partial
    # (from third-party notes); extend it here or in the user file.
    topics:
      image: /flir_boson/image_raw
      imu: /imu/data
      gt: /aft_mapped_to_init
    # Handheld thermal calibration (calibration/Handheld_thermal.txt, Handheld_imu_cam.txt), used
    # when no calibration text lies beside the bag.
    calibration:
      K: [[418.36655225, 0.0, 314.46372441], [0.0, 418.24870226, 249.93661988], [0.0, 0.0, 1.0]]
      dist: [-0.447576491, 0.280040449, -0.000433974174, 0.00000313641216, -0.105753128]
      T_imu_cam:
        - [-0.999272, -0.03814874, -0.00038945, 0.02803435]
        - [0.00081491, -0.01113781, -0.99993764, -0.06177305]
        - [0.03814202, -0.99921, 0.01116079, -0.09881003]
        - [0.0, 0.0, 0.0, 1.0]
      imu_time_offset_s: -0.0288   # t_imu = t_cam + offset (Kalibr timeshift)
    # GT (/aft_mapped_to_init) is the A-LOAM body pose, not the camera: leave T_body_cam unset
    # (trajectory in the LiDAR-odometry body frame) until the LiDAR-camera extrinsic is known.
    tonemap: fieldscale_video
    # UGV (G_*) and UAV sequences use other GT topics and calibration; add them like
    #   G_some_sequence: {file: <start time>.bag, topics: {gt: /odom}, calibration: {file: calibration/UGV_thermal.txt}}
    #   U_some_sequence: {file: <start time>.bag, topics: {gt: /vrpn_client_node/X500_pglite/pose}, calibration: {...}}
    sequences:
      H_atrium_circle_bright_2: {file: 2020-02-07-17-11-56.bag}
      H_hallway_circle_bright_2: {file: 2020-02-07-16-09-47.bag}
      H_viconcorridor_circle_bright_1: {file: 2020-01-28-11-50-54.bag}
    aliases:
      H_atrium: H_atrium_circle_bright_2
      H_hallway: H_hallway_circle_bright_2
      H_viconcorridor: H_viconcorridor_circle_bright_1

  vivid:
    reader: vivid_bag
    description: ViViD++ (Lee et al., RA-L 2022) handheld indoor bags, 14-bit FLIR A65, header stamps
    url: https://visibilitydataset.github.io/
    root: ${TIDY_DATA:-~/datasets}/ViViD++
    topics:
      image: /thermal/image_raw   # handheld topic name not confirmed: change it here if needed
    tonemap: fieldscale_video
    # no calibration shipped here: without one the camera is a nominal pinhole (odometry needs a real one)
    sequences:
      indoor_robust_dark: {file: dark_robust.bag, gt_csv: pose/indoor_robust_dark_gt.csv}
      indoor_robust_global: {file: global_robust.bag, gt_csv: pose/indoor_robust_global_gt.csv}
      indoor_robust_local: {file: local_robust.bag, gt_csv: pose/indoor_robust_local_gt.csv}
      indoor_robust_varying: {file: varying_robust.bag, gt_csv: pose/indoor_robust_varying_gt.csv}
      indoor_unstable_dark: {file: dark_unstable.bag, gt_csv: pose/indoor_unstable_dark_gt.csv}
      indoor_unstable_global: {file: global_unstable.bag, gt_csv: pose/indoor_unstable_global_gt.csv}
      indoor_unstable_local: {file: local_unstable.bag, gt_csv: pose/indoor_unstable_local_gt.csv}
      indoor_aggressive_dark: {file: [dark_aggressive.bag, dark_aggresive.bag], gt_csv: pose/indoor_aggressive_dark_gt.csv}
      indoor_aggressive_global: {file: [global_aggressive.bag, global_aggresive.bag], gt_csv: pose/indoor_aggressive_global_gt.csv}
      indoor_aggressive_local: {file: [local_aggressive.bag, local_aggresive.bag], gt_csv: pose/indoor_aggressive_local_gt.csv}
    aliases:
      indoor_aggresive_dark: indoor_aggressive_dark
      indoor_aggresive_global: indoor_aggressive_global
      indoor_aggresive_local: indoor_aggressive_local

  vivid_shin:
    reader: vivid_folder
    description: ViViD as preprocessed by Shin et al. (Thermal/%06d.png 320x256, Depth_T, poses_T.txt); no stamps, fps assumed
    url: https://github.com/UkcheolShin/ThermalMonoDepth
    root: ${TIDY_DATA:-~/datasets}/ViViD
    fps: 30.0
    tonemap: percentile
    sequences:
      robust_dark: {split: test}
      robust_varying: {split: test}
      aggresive_dark: {split: test}
      unstable_dark: {split: test}
      aggresive_local: {split: test}
      aggresive_global: {split: train}
      unstable_local: {split: train}
      robust_global: {split: train}
      robust_local: {split: train}
      unstable_global: {split: train}

  ms2:
    reader: ms2
    description: MS2 multi-spectral stereo (Shin et al., CVPR 2023), rectified 640x256 thermal, depth, odometry
    url: https://github.com/UkcheolShin/MS2-MultiSpectralStereoDataset
    root: ${TIDY_DATA:-~/datasets}/MS2
    fps: 15.0
    tonemap: percentile
    sequences:
      _2021-08-06-10-59-33: {split: train}
      _2021-08-06-11-37-46: {split: train}
      _2021-08-06-17-21-04: {split: train}
      _2021-08-06-17-44-55: {split: train}
      _2021-08-13-16-50-57: {split: train}
      _2021-08-13-17-06-04: {split: train}
      _2021-08-13-21-36-10: {split: train}
      _2021-08-13-22-36-41: {split: train}
      _2021-08-13-16-08-46: {split: val}
      _2021-08-13-16-14-48: {split: val}
      _2021-08-13-21-58-13: {split: val}
      _2021-08-06-11-23-45: {split: test_day}
      _2021-08-13-15-46-56: {split: test_day}
      _2021-08-13-16-31-10: {split: test_day}
      _2021-08-13-21-18-04: {split: test_night}
      _2021-08-13-22-03-03: {split: test_night}
      _2021-08-13-22-16-02: {split: test_night}
      _2021-08-06-16-19-00: {split: test_rainy}
      _2021-08-06-16-45-28: {split: test_rainy}
      _2021-08-06-16-59-13: {split: test_rainy}

  scantir:
    reader: scantir_raw
    description: SCaN-TIR (TIDY authors) 14-bit raw test folders; training pairs in left_clean/ right_noisy/
    url: https://github.com/ (not public at the time of writing)
    root: ${TIDY_DATA:-~/datasets}/SCaN-TIR
    tonemap: fieldscale_video
    sequences:
      303_floor7: {folder: 303_floor7}

  synthetic:
    reader: synthetic
    description: rendered stand-ins (harness.datasets.synthetic), generated on first use as OBV-style bags
    url: (generated locally)
    root: ${TIDY_CACHE:-~/.cache/tidy-harness}/synthetic
    tonemap: fieldscale_video
    sequences:
      corridor_circle: {scene: corridor, trajectory: circle, noise: indoor_severe, frames: 300, seed: 0}
      atrium_circle: {scene: atrium, trajectory: circle, noise: indoor_severe, frames: 300, seed: 1}
      room_eight: {scene: room, trajectory: eight, noise: indoor_severe, frames: 300, seed: 2}
      corridor_linear: {scene: corridor, trajectory: linear, noise: indoor_severe, frames: 300, seed: 3}
      corridor_circle_mild: {scene: corridor, trajectory: circle, noise: mild, frames: 300, seed: 0}
      corridor_circle_stereo: {scene: corridor, trajectory: circle, noise: indoor_severe, frames: 300, seed: 0, stereo: true}
      # independent camera noise family (harness.datasets.indep_camera, written apart from tidy.noise):
      # held-out evidence for denoiser claims; _nuc has flat-field jumps at 4 s and 8 s
      corridor_circle_indep: {scene: corridor, trajectory: circle, noise: indep_v1, frames: 300, seed: 0}
      atrium_eight_indep_320: {scene: atrium, trajectory: eight, noise: indep_v1_nuc, frames: 300, seed: 3, width: 320, height: 256}
    aliases:
      corridor: corridor_circle
      atrium: atrium_circle
      room: room_eight
