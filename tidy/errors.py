"""The one exception base of the ``tidy`` package.

The CLI turns a :class:`TidyError` into a single line on stderr and exit code 1 (2 for bad usage);
anything else escaping is a bug.
"""


class TidyError(Exception):
    """A problem with the user's input, files or configuration, described in one line."""


class TidyUsageError(TidyError):
    """Invalid command-line usage (exit code 2)."""
