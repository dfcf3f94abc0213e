"""The built-in readers, one module per format, each implementing :class:`harness.datasets.reader.Reader`
over the format module beside it (``readers/obv.py`` over ``harness/datasets/obv.py``, ...)."""
