"""The plain adapters: any ROS bag (one image topic) and any image folder, for paths no format recognises.

They open paths only (:data:`harness.datasets.reader_registry.PLAIN_READERS`); a dataset in
``datasets.yaml`` names one of the format readers instead.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from harness.datasets.reader import OpenOptions
from harness.errors import HarnessError

if TYPE_CHECKING:
    from harness.core.sequence import Sequence
    from harness.datasets.schema import DatasetConfig

DEFAULT_FPS = 30.0  #: frame rate of an image folder without a stamp file


class BagReader:
    """A ROS1 ``.bag`` file or ROS2 bag folder: ``options.image_topic``, else its only image topic."""

    def recognise(self, path: Path) -> bool:
        return path.is_file() and path.suffix == ".bag" or path.is_dir() and (path / "metadata.yaml").is_file()

    def open_path(self, path: Path, options: OpenOptions, ds: DatasetConfig | None = None) -> Sequence:
        from harness.datasets.rosbag import BagSequence, open_bag

        topic = options.image_topic
        if not topic:
            with open_bag(path) as r:
                imgs = sorted({c.topic for c in r.connections if c.msgtype == "sensor_msgs/msg/Image"})
            if len(imgs) != 1:
                raise HarnessError(f"{path}: give the image topic (--topic); image topics there: {', '.join(imgs) or 'none'}")
            topic = imgs[0]
        return BagSequence(path, topic)


class FolderReader:
    """A folder of images, stamped by ``options.timestamps`` or by their names, else at ``options.fps``."""

    def recognise(self, path: Path) -> bool:
        return path.is_dir()

    def open_path(self, path: Path, options: OpenOptions, ds: DatasetConfig | None = None) -> Sequence:
        from harness.datasets.plain.folder import FolderSequence

        return FolderSequence(path, timestamps=options.timestamps, fps=options.fps or DEFAULT_FPS)
