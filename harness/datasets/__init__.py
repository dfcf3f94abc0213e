"""Dataset readers: real on-disk formats (OdomBeyondVision, ViViD++, MS2, folders, ROS bags) and the synthetic world, all yielding :mod:`harness.core.sequence` frames."""
