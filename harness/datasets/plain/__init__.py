"""What no registered format recognises: any ROS bag's image topic and any image folder.

:mod:`~harness.datasets.plain.folder` reads an image folder; a bag's image topic is
:class:`harness.datasets.rosbag.BagSequence`; :mod:`~.adapter` holds the ``rosbag`` and ``folder``
path readers (:data:`harness.datasets.reader_registry.PLAIN_READERS`).
"""
