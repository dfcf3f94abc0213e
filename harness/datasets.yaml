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
# Dataset keys: reader, root, roots, url, description, topics, calibration, T_body_cam, fps,
# sequences, aliases.   Sequence keys: file, folder, gt_csv, gt_bag, split, topics, calibration,
# T_body_cam, fps, and for synthetic ones scene, trajectory, noise, frames, seed, stereo, depth,
# width, height. `reader:` names a built-in reader (obv, ms2, vivid_folder, scantir_raw, vivid_bag,
# synthetic; harness/datasets/reader_registry.py) or one installed through the `harness.readers`
# entry points. How 16-bit frames become 8-bit is the pipeline's `tonemap:` section, not the dataset's.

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
    # Handheld calibration. The official texts (MAPS-Lab/OdomBeyondVision calibration/) are read
    # when they lie under the root as calibration/Handheld_*.txt (or <bag stem>_thermal.txt,
    # _imu_cam.txt, _lidar.txt beside a bag); else the inline values below, which are those files'
    # numbers put together:
    # - K, dist: Handheld_thermal.txt, exact.
    # - T_imu_cam: Kalibr's cam0 (Handheld_imu_cam.txt, f 585 px) is the RGB camera, not the thermal
    #   one (f 418), so T_imu_thermal = T_ic(cam0 -> imu) @ T_rgb_thermal, with Transformation_RGB_to_Thermal
    #   ([I | 0.0219 -0.0292 -0.0106]) read as the thermal camera's pose in the RGB frame.
    # - T_body_cam (on each handheld sequence below, the &handheld_body_cam anchor; a bag registered
    #   here without it, e.g. a synthetic one, keeps its poses as they are): the GT
    #   (/aft_mapped_to_init, A-LOAM) is the LiDAR body, T_lidar_thermal =
    #   inv(Transformation_RGB_to_LiDAR) @ T_rgb_thermal, a 0.19 m lever arm.
    # Camera-IMU conventions, verified against Kalibr's sources (ethz-asl/kalibr: wiki "yaml formats",
    # IccUtil.py printResultTxt, IccSensors.py addCameraErrorTerms) and pinned by tests/test_obv_conventions.py:
    # T_ic "(cam0 to imu0)" maps camera points into the IMU frame and is T_imu_cam as is (T_ci and a
    # camchain's T_cam_imu map IMU -> camera and are inverted); "timeshift cam0 to imu0 (t_imu = t_cam +
    # shift)" is imu_time_offset_s, and IMU stamps come onto the camera clock as t_imu - shift (-0.0288 s:
    # the IMU's stamp of an instant is 28.8 ms smaller than the camera's). The shift is Kalibr's for
    # cam0 (the RGB camera), used for the thermal camera as is: its own latency is not calibrated.
    # The direction of "RGB_to_X" is not documented; both are read as poses (harness.datasets.calib,
    # EXTRINSIC_CONVENTION), still unverified against the data.
    calibration:
      file: calibration/Handheld_thermal.txt
      imu_cam_file: calibration/Handheld_imu_cam.txt
      lidar_file: calibration/Handheld_lidar.txt
      K: [[418.36655225, 0.0, 314.46372441], [0.0, 418.24870226, 249.93661988], [0.0, 0.0, 1.0]]
      dist: [-0.447576491, 0.280040449, -0.000433974174, 0.00000313641216, -0.105753128]
      T_imu_cam:
        - [-0.999272, -0.03814874, -0.00038945, 0.00726836]
        - [0.00081491, -0.01113781, -0.99993764, -0.05083064]
        - [0.03814202, -0.99921, 0.01116079, -0.06891609]
        - [0.0, 0.0, 0.0, 1.0]
      imu_time_offset_s: -0.0288   # t_imu = t_cam + offset (Kalibr timeshift)
      # The handheld Xsens MTi's white-noise densities as OBV's calibration states them; the bias
      # random walks are not in its files: these are the defaults of harness.core.sequence.ImuNoise.
      imu_noise: {gyro_noise_density: 0.001, accel_noise_density: 0.01, gyro_random_walk: 0.0001, accel_random_walk: 0.001}
    # UGV (G_*) and UAV sequences use other GT topics, calibration and T_body_cam (the values above
    # are the handheld rig's: give each platform its own); UGV /odom is wheel odometry. Add them like
    #   G_some_sequence: {file: <start time>.bag, topics: {gt: /odom}, calibration: {file: calibration/UGV_thermal.txt}}
    #   U_some_sequence: {file: <start time>.bag, topics: {gt: /vrpn_client_node/X500_pglite/pose}, calibration: {...}}
    # The handheld GT may lie in a separate bag, Rosbags/Handheld/gt/gt_<N>.bag, N the sequence
    # number of the official list (third-party readers of the real files; see the notes), read
    # when the sensor bag has no GT topic.
    sequences:
      H_atrium_circle_bright_2:
        file: 2020-02-07-17-11-56.bag
        gt_bag: gt/gt_44.bag
        T_body_cam: &handheld_body_cam
          - [0.999376, -0.0359505, 0.00664663, -0.02166616]
          - [0.03551557, 0.99775226, 0.05630307, 0.19298114]
          - [-0.00868432, -0.05600434, 0.99837129, -0.00829752]
          - [0.0, 0.0, 0.0, 1.0]
      H_hallway_circle_bright_2: {file: 2020-02-07-16-09-47.bag, gt_bag: gt/gt_34.bag, T_body_cam: *handheld_body_cam}
      H_viconcorridor_circle_bright_1: {file: 2020-01-28-11-50-54.bag, gt_bag: gt/gt_14.bag, T_body_cam: *handheld_body_cam}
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
    # Intrinsics: an inline calibration {K, dist} here wins; else the official calibration_results.zip
    # is read when it lies beside the bags, one folder up, or at the root (member names and keys
    # assumed, unverified: see harness/datasets/vivid/calibration_zip.py); else a nominal pinhole (odometry needs a real one).
    # GT is Vicon, in the Vicon body frame: give the thermal camera in that frame to get camera poses,
    #   T_body_cam: [[r, r, r, tx], [r, r, r, ty], [r, r, r, tz], [0, 0, 0, 1]]
    # (not known here; without it GT stays body poses, gt_frame "vicon_body").
    # The aggressive bags and GT CSVs are spelled "aggresive" (one s) by the dataset; both spellings accepted.
    sequences:
      indoor_robust_dark: {file: dark_robust.bag, gt_csv: pose/indoor_robust_dark_gt.csv}
      indoor_robust_global: {file: global_robust.bag, gt_csv: pose/indoor_robust_global_gt.csv}
      indoor_robust_local: {file: local_robust.bag, gt_csv: pose/indoor_robust_local_gt.csv}
      indoor_robust_varying: {file: varying_robust.bag, gt_csv: pose/indoor_robust_varying_gt.csv}
      indoor_unstable_dark: {file: dark_unstable.bag, gt_csv: pose/indoor_unstable_dark_gt.csv}
      indoor_unstable_global: {file: global_unstable.bag, gt_csv: pose/indoor_unstable_global_gt.csv}
      indoor_unstable_local: {file: local_unstable.bag, gt_csv: pose/indoor_unstable_local_gt.csv}
      indoor_aggresive_dark: {file: [dark_aggresive.bag, dark_aggressive.bag], gt_csv: pose/indoor_aggresive_dark_gt.csv}
      indoor_aggresive_global: {file: [global_aggresive.bag, global_aggressive.bag], gt_csv: pose/indoor_aggresive_global_gt.csv}
      indoor_aggresive_local: {file: [local_aggresive.bag, local_aggressive.bag], gt_csv: pose/indoor_aggresive_local_gt.csv}
    aliases:
      indoor_aggressive_dark: indoor_aggresive_dark
      indoor_aggressive_global: indoor_aggresive_global
      indoor_aggressive_local: indoor_aggresive_local

  vivid_shin:
    reader: vivid_folder
    description: ViViD as preprocessed by Shin et al. (<seq>/Thermal/%06d.png 320x256, Depth_T, poses_T.txt); stamps (number - 1) / fps
    url: https://github.com/UkcheolShin/ThermalMonoDepth
    root: ${TIDY_DATA:-~/datasets}/ViViD
    fps: 30.0   # the raw frame rate (unverified); file numbers keep the raw 1-based index of speed-subsampled frames
    # Folder names and splits as common/data_prepare/VIVID_raw_loader.py lists them (indoor_test_list,
    # indoor_train_list, outdoor_*_list); "aggresive" is the dataset's spelling, "aggressive" an alias.
    sequences:
      indoor_robust_dark: {split: test}
      indoor_robust_varying: {split: test}
      indoor_aggresive_dark: {split: test}
      indoor_unstable_dark: {split: test}
      indoor_aggresive_local: {split: test}
      indoor_aggresive_global: {split: train}
      indoor_unstable_local: {split: train}
      indoor_robust_global: {split: train}
      indoor_robust_local: {split: train}
      indoor_unstable_global: {split: train}
      outdoor_robust_day1: {split: train}
      outdoor_robust_day2: {split: train}
      outdoor_robust_night1: {split: test}
      outdoor_robust_night2: {split: test}
    aliases:
      robust_dark: indoor_robust_dark
      robust_varying: indoor_robust_varying
      unstable_dark: indoor_unstable_dark
      unstable_local: indoor_unstable_local
      unstable_global: indoor_unstable_global
      robust_global: indoor_robust_global
      robust_local: indoor_robust_local
      aggresive_dark: indoor_aggresive_dark
      aggresive_local: indoor_aggresive_local
      aggresive_global: indoor_aggresive_global
      aggressive_dark: indoor_aggresive_dark
      aggressive_local: indoor_aggresive_local
      aggressive_global: indoor_aggresive_global
      indoor_aggressive_dark: indoor_aggresive_dark
      indoor_aggressive_local: indoor_aggresive_local
      indoor_aggressive_global: indoor_aggresive_global

  ms2:
    reader: ms2
    description: MS2 multi-spectral stereo (Shin et al., CVPR 2023), rectified 640x256 thermal, depth, odometry
    url: https://github.com/UkcheolShin/MS2-MultiSpectralStereoDataset
    root: ${TIDY_DATA:-~/datasets}/MS2
    fps: 15.0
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
    description: SCaN-TIR (TIDY authors); per sequence left_clean/ right_noisy/ (8-bit pairs) and thermal_14bit_{left,right}_image_raw/
    url: https://huggingface.co/datasets/williamrhee/SCaN-TIR (layout from github.com/williamrheeth/TIDY README)
    root: ${TIDY_DATA:-~/datasets}/SCaN-TIR
    sequences:
      303_floor7: {folder: 303_floor7}
      test_300: {folder: test_300, split: test}
      test_303: {folder: test_303, split: test}

  synthetic:
    reader: synthetic
    description: rendered stand-ins (harness.datasets.synthetic), generated on first use as OBV-style bags
    url: (generated locally)
    root: ${TIDY_CACHE:-~/.cache/tidy-harness}/synthetic
    sequences:
      corridor_circle: {scene: corridor, trajectory: circle, noise: indoor_severe, frames: 300, seed: 0}
      atrium_circle: {scene: atrium, trajectory: circle, noise: indoor_severe, frames: 300, seed: 1}
      room_eight: {scene: room, trajectory: eight, noise: indoor_severe, frames: 300, seed: 2}
      corridor_linear: {scene: corridor, trajectory: linear, noise: indoor_severe, frames: 300, seed: 3}
      corridor_circle_mild: {scene: corridor, trajectory: circle, noise: mild, frames: 300, seed: 0}
      corridor_circle_stereo: {scene: corridor, trajectory: circle, noise: indoor_severe, frames: 300, seed: 0, stereo: true}
      # independent camera noise family (tidy.noise.independent, written apart from the training families):
      # held-out evidence for denoiser claims; _nuc has flat-field jumps at 4 s and 8 s
      corridor_circle_indep: {scene: corridor, trajectory: circle, noise: indep_v1, frames: 300, seed: 0}
      atrium_eight_indep_320: {scene: atrium, trajectory: eight, noise: indep_v1_nuc, frames: 300, seed: 3, width: 320, height: 256}
      # The benchmark suite (split bench, 12 sequences; bench/suite.py runs it, docs/results/suite_tio.md): scene x
      # trajectory x both noise families (tidy.noise's indoor_severe and the independent indep_v1),
      # 320x256 (12 so that a signed-rank test over them survives Holm over a table's pairs), two of them on an OBV-like handheld rig the odometry was not tuned on (20 fps, 100 Hz
      # IMU, strong radial distortion, the Kalibr rotation, a stated -28.8 ms IMU time shift).
      bench_corridor_circle: {split: bench, scene: corridor, trajectory: circle, noise: indoor_severe, frames: 240, seed: 10, width: 320, height: 256}
      bench_atrium_circle: {split: bench, scene: atrium, trajectory: circle, noise: indoor_severe, frames: 240, seed: 11, width: 320, height: 256}
      bench_room_eight: {split: bench, scene: room, trajectory: eight, noise: indoor_severe, frames: 240, seed: 12, width: 320, height: 256}
      bench_corridor_walk_obv: {split: bench, scene: corridor, trajectory: walk, noise: indoor_severe, frames: 200, seed: 13, width: 320, height: 256, fps: 20.0, imu_rate_hz: 100.0, distortion: true, extrinsic: kalibr, imu_time_shift_s: -0.0288, speed_mps: 0.9}
      bench_corridor_circle_indep: {split: bench, scene: corridor, trajectory: circle, noise: indep_v1, frames: 240, seed: 14, width: 320, height: 256}
      bench_atrium_eight_indep: {split: bench, scene: atrium, trajectory: eight, noise: indep_v1_nuc, frames: 240, seed: 15, width: 320, height: 256}
      bench_room_circle_indep: {split: bench, scene: room, trajectory: circle, noise: indep_v1, frames: 240, seed: 16, width: 320, height: 256}
      bench_corridor_walk_obv_indep: {split: bench, scene: corridor, trajectory: walk, noise: indep_v1, frames: 200, seed: 17, width: 320, height: 256, fps: 20.0, imu_rate_hz: 100.0, distortion: true, extrinsic: kalibr, imu_time_shift_s: -0.0288, speed_mps: 0.9}
      bench_corridor_linear: {split: bench, scene: corridor, trajectory: linear, noise: indoor_severe, frames: 240, seed: 18, width: 320, height: 256}
      bench_room_circle: {split: bench, scene: room, trajectory: circle, noise: indoor_severe, frames: 240, seed: 19, width: 320, height: 256}
      bench_atrium_circle_indep: {split: bench, scene: atrium, trajectory: circle, noise: indep_v1, frames: 240, seed: 20, width: 320, height: 256}
      bench_corridor_linear_indep: {split: bench, scene: corridor, trajectory: linear, noise: indep_v1_nuc, frames: 240, seed: 21, width: 320, height: 256}
      # forward walks with stereo depth (the depth pipeline's bench; tio and vo read their left camera)
      bench_corridor_walk_stereo: {split: bench_depth, scene: corridor, trajectory: walk, noise: indoor_severe, frames: 120, seed: 22, width: 320, height: 256, stereo: true, fps: 20.0, imu_rate_hz: 100.0, speed_mps: 0.9}
      bench_corridor_walk_stereo_indep: {split: bench_depth, scene: corridor, trajectory: walk, noise: indep_v1, frames: 120, seed: 23, width: 320, height: 256, stereo: true, fps: 20.0, imu_rate_hz: 100.0, speed_mps: 0.9}
    aliases:
      corridor: corridor_circle
      atrium: atrium_circle
      room: room_eight
