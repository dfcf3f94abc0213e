"""The bottom layer of the harness: the plain data every other layer passes around.

* :mod:`harness.core.sequence` - what readers yield (``Frame``, ``CameraModel``, ``Pose``,
  ``Trajectory``, ``ImuBatch``) and the ``Sequence`` interface.
* :mod:`harness.core.run_types` - ``FrameData`` (one frame through one variant) and ``RunContext``.
* :mod:`harness.core.results` - ``RunResult`` and ``VariantResult``, what a run returns.
* :mod:`harness.core.run_table` - the run's plain-text table (``format_table``).
* :mod:`harness.core.tracks` - ``TrackFrame`` and the feature status codes.
* :mod:`harness.core.so3` - the SO(3) exponential and gyro integration.

Nothing here imports another harness layer (checked by import-linter, see pyproject.toml).
"""
