"""SCaN-TIR (the TIDY authors' data): 8-bit clean/noisy training pairs and 14-bit raw folders.

The layout as the TIDY authors' README describes it (williamrheeth/TIDY; the data are public as
the Hugging Face dataset williamrhee/SCaN-TIR)::

    <root>/<seq>/left_clean/frame_00000.png                    8-bit clean target
    <root>/<seq>/right_noisy/frame_00000.png                   8-bit noisy input
    <root>/<seq>/thermal_14bit_left_image_raw/frame_00000.png  14-bit counts in uint16
    <root>/<seq>/thermal_14bit_right_image_raw/frame_00000.png

Every sequence (``303_floor7`` included) has that shape; the test sets are ``test_300`` and
``test_303``. Pairs: ``<seq>/left_clean/<name>`` and ``<seq>/right_noisy/<name>`` with equal names
(:class:`~harness.datasets.scantir.pairs.PairDataset` yields ``(clean, noisy, name)``; training
uses it). The raw frames of one camera are read as a sequence with
:class:`~harness.datasets.scantir.raw.ScanTirRawSequence` (a folder of raw images directly, the
older guess, is still accepted). :func:`~harness.datasets.scantir.writer.write_pairs` writes a
sequence's clean and noisy frames in the pair layout; :mod:`~harness.datasets.scantir.adapter` is
the ``scantir_raw`` reader of the dataset registry. Not verified against the real files: the frame
rate (30 frames/s is assumed; the README gives none) and that the raw PNGs hold the 14-bit counts
unshifted.
"""
