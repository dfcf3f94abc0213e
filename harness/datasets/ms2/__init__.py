"""MS2 multi-spectral stereo (Shin et al., CVPR 2023): the thermal folder tree.

Layout under the root::

    sync_data/<seq>/thr/img_left/NNNNNN.png      uint16 raw, rectified 640x256
    sync_data/<seq>/thr/img_right/NNNNNN.png     (stereo right, optional)
    sync_data/<seq>/thr/img_left_timestamp.txt   one stamp per frame (seconds, or integer ns)
    sync_data/<seq>/calib.npy                    pickled dict: K_thrL, K_thrR, R_thrR, T_thrR (mm), ...
    proj_depth/<seq>/thr/depth_filtered/NNNNNN.png  uint16 = metres * 256, 0 = invalid
    odom/<seq>/thr/NNNNNN.txt                    4x4 pose of the left thermal camera w.r.t. the first frame
    train_list.txt, val_list.txt, test_{day,night,rainy}_list.txt

:mod:`~harness.datasets.ms2.reader` reads a sequence, :mod:`~.writer` writes one,
:mod:`~.adapter` is the ``ms2`` reader of the dataset registry.
"""
