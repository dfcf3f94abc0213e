"""ViViD++ (Lee et al., RA-L 2022) bags and ViViD as preprocessed by Shin et al., and a folder writer.

Facts in these modules come from ``shared/notes/datasets.md`` ("Checked against the real layouts");
the ones marked *unverified* are guesses nobody has checked against the real files.

One module per job: :mod:`~harness.datasets.vivid.bag` (a ViViD++ bag with its Vicon GT),
:mod:`~.pose_csv` (the GT CSV), :mod:`~.calibration_zip` (the official calibration archive),
:mod:`~.shin` (Shin et al.'s preprocessed folder), :mod:`~.writer` (any sequence in that folder
layout) and :mod:`~.adapter` (the ``vivid_bag`` and ``vivid_folder`` readers of the dataset registry).
"""
