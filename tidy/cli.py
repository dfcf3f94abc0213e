"""``tidy`` command line: a thin layer over the library.

Each subcommand lives in its own module under ``tidy/commands/`` (``add_arguments(parser)``,
``run(args) -> int``), imported only when it runs (:mod:`tidy.cli_common`), so ``--help`` is fast.
Library errors (:class:`tidy.errors.TidyError`) become one line on stderr and exit code 1.
"""

from __future__ import annotations

import sys

# name -> (module, one-line help). Add a command by adding one line here.
COMMANDS: dict[str, tuple[str, str]] = {
    "metrics": ("tidy.commands.metrics", "print WE and WDSI (and PSNR/SSIM against references) per image"),
    "train": ("tidy.commands.train", "train a TIDY model from a YAML config"),
    "denoise": ("tidy.commands.denoise", "denoise an image or a folder of images"),
    "export-onnx": ("tidy.commands.export_onnx", "export a TIDY model to ONNX with dynamic height and width"),
}


def main(argv: list[str] | None = None) -> int:
    from tidy import __version__
    from tidy.errors import TidyError, TidyUsageError
    from tidy.cli_common import run_cli

    return run_cli("tidy", "TIDY thermal-infrared denoiser", __version__, COMMANDS, TidyError, TidyUsageError, argv)


if __name__ == "__main__":
    sys.exit(main())
