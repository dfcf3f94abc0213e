"""The synthetic dataset: rendered thermal sequences with exact ground truth, IMU and depth.

:mod:`~harness.datasets.synthetic.sequence` streams a rendered sequence (the world itself is
:mod:`tidy.sim`), :mod:`~.imu_sim` simulates its IMU, :mod:`~.cache` writes it once as an OBV-style
bag, and :mod:`~.adapter` is the ``synthetic`` reader of the dataset registry, which reads that bag
back through the OBV reader.
"""
