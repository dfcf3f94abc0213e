"""The pipeline stages: adapters, one a file, around the algorithms of the layers below.

* :mod:`harness.stages.base` - what a stage is (``Stage``, ``StageContext``, the trial hooks).
* :mod:`harness.stages.denoise` - the denoiser variants.
* :mod:`harness.stages.klt_stage`, :mod:`harness.stages.odometry_stage` - the tracker and the
  odometry of :mod:`harness.vo`.
* :mod:`harness.stages.depth_stage` - the depth estimators of :mod:`harness.depth`.
* :mod:`harness.stages.registry` - name -> stage class (sinks have :mod:`harness.sinks.registry`).
"""
