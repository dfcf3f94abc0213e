"""The one exception base of the ``harness`` package.

Readers, stages and the runner raise :class:`HarnessError` with a one-line message that names
the file and the problem; the CLI prints it and exits with code 1 (2 for bad usage).
"""


class HarnessError(Exception):
    """A problem with a dataset, a pipeline definition or an output location, in one line."""


class HarnessUsageError(HarnessError):
    """Invalid command-line usage (exit code 2)."""
