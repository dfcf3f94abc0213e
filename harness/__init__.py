"""tidy-harness: run thermal frames through denoisers and downstream robotics stages.

``harness.run(pipeline, seq, ...)`` is the library entry point; the ``harness`` CLI is a thin
layer over it. Heavy modules are imported lazily.
"""

from harness.errors import HarnessError

__version__ = "0.1.0"
__all__ = ["HarnessError", "run", "__version__"]


def __getattr__(name):  # PEP 562 lazy attributes
    if name == "run":
        from harness.runner import run

        return run
    raise AttributeError(f"module 'harness' has no attribute {name!r}")
