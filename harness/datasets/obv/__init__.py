"""OdomBeyondVision (Li et al., IROS 2022): ROS1 sensor bags, the toolkit's extracted folders, and a writer.

One module per job: :mod:`~harness.datasets.obv.topics` (topic names), :mod:`~.calibration` (the
thermal text, the Kalibr camera-IMU report and their conventions), :mod:`~.gt` (GT topics, the
separate GT bag, what the poses are of), :mod:`~.bag` (a sensor bag as a sequence), :mod:`~.sync`
(pairing a bag's images with their IMU samples and auxiliary images), :mod:`~.extracted` (the
toolkit's extracted folder), :mod:`~.writer` (any sequence as an OBV-style bag) and
:mod:`~.adapter` (the ``obv`` reader of the dataset registry).
"""
