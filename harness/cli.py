"""``harness`` command line: a thin layer over the library.

Each subcommand lives in its own module under ``harness/commands/`` (``add_arguments(parser)``,
``run(args) -> int``), imported only when it runs (:mod:`tidy.cli_common`), so ``--help`` is fast.
Library errors (:class:`harness.errors.HarnessError`, and :class:`tidy.errors.TidyError` from the
denoiser and the synthetic world underneath) become one line on stderr and exit code 1.
"""

from __future__ import annotations

import sys

# name -> (module, one-line help). Add a command by adding one line here.
COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("harness.commands.run", "run a pipeline (tio, depth, ...) on a sequence and compare denoiser variants"),
    "synth": ("harness.commands.synth", "render a synthetic thermal sequence and write it in a dataset format"),
    "list": ("harness.commands.list_datasets", "list registered datasets and sequences, and which are on disk"),
    "info": ("harness.commands.info", "describe one sequence: frames, resolution, bit depth, duration, GT, IMU"),
    "sweep": ("harness.commands.sweep", "run a pipeline over many sequences on a process pool or Ray; tables across them"),
    "regress": ("harness.commands.regress", "run the regression suite and compare metrics with a baseline"),
    "denoise-bag": ("harness.commands.denoise_bag", "write a copy of a ROS bag with a denoised image topic"),
}


def main(argv: list[str] | None = None) -> int:
    from harness import __version__
    from harness.errors import HarnessError, HarnessUsageError
    from tidy.cli_common import run_cli
    from tidy.errors import TidyError

    return run_cli("harness", "Evaluate thermal denoisers on downstream robotics tasks", __version__, COMMANDS,
                   (HarnessError, TidyError), HarnessUsageError, argv)


if __name__ == "__main__":
    sys.exit(main())
