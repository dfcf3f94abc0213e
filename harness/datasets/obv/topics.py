"""The topic names of an OdomBeyondVision bag, and the toolkit's CSV file name for a topic."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ObvTopics:
    """Topic names of one OBV platform. Optional topics are used when the bag has them."""

    image: str = "/flir_boson/image_raw"
    imu: str | None = "/imu/data"
    gt: str | None = "/aft_mapped_to_init"
    clean: str | None = "/flir_boson/image_clean"
    right: str | None = "/flir_boson_right/image_raw"
    clean_right: str | None = "/flir_boson_right/image_clean"
    depth: str | None = "/thermal/depth"


def topic_csv_name(topic: str) -> str:
    """``/imu/data`` -> ``_slash_imu_slash_data.csv`` (the OBV toolkit's naming)."""
    return topic.replace("/", "_slash_") + ".csv"
