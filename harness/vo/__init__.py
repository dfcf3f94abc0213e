"""The tracking and odometry algorithms, independent of the stage machinery.

* :mod:`harness.vo.klt` - the KLT feature tracker (images in, :class:`~harness.core.tracks.TrackFrame` out).
* :mod:`harness.vo.odometry` - the monocular visual odometry on KLT tracks (never sees ground truth).
* :mod:`harness.vo.ransac` - the seeded robust estimators both use.
* :mod:`harness.vo.vio` - the sliding-window visual-inertial odometry on gtsam (a fixed-lag smoother of
  IMU and projection factors), initialised by the monocular front-end and
  :mod:`harness.vo.vi_init` (gyro bias, gravity, scale); :mod:`harness.vo.imu_buffer` holds its IMU samples.

Plain data in and out: nothing here imports
the stages, the evaluation or the sinks (checked by import-linter, see pyproject.toml); the pipeline
adapters around these classes live in :mod:`harness.stages`.
"""
