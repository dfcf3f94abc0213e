"""``tidy`` command line: a thin layer over the library.

Each subcommand lives in its own module under ``tidy/commands/`` exposing ``add_arguments(parser)``
and ``run(args) -> int``; modules are imported only when their command runs, so ``--help`` is fast.
Library errors (:class:`tidy.errors.TidyError`) become one line on stderr and exit code 1.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

# name -> (module, one-line help). Add a command by adding one line here.
COMMANDS: dict[str, tuple[str, str]] = {
    "metrics": ("tidy.commands.metrics", "print WE and WDSI (and PSNR/SSIM against references) per image"),
    "train": ("tidy.commands.train", "train a TIDY model from a YAML config"),
    "denoise": ("tidy.commands.denoise", "denoise an image or a folder of images"),
    "export-onnx": ("tidy.commands.export_onnx", "export a TIDY model to ONNX with dynamic height and width"),
}


def _build_parser(argv: list[str]) -> tuple[argparse.ArgumentParser, dict]:
    from tidy import __version__

    parser = argparse.ArgumentParser(prog="tidy", description="TIDY thermal-infrared denoiser")
    parser.add_argument("--version", action="version", version=f"tidy {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules = {}
    # Only import the module of the command being run (or none for plain --help).
    wanted = next((a for a in argv if not a.startswith("-")), None)
    for name, (modname, help_) in COMMANDS.items():
        if importlib.util.find_spec(modname) is None:  # command not built yet: do not advertise it
            continue
        p = sub.add_parser(name, help=help_, description=help_)
        if name == wanted:
            mod = importlib.import_module(modname)
            mod.add_arguments(p)
            modules[name] = mod
    return parser, modules


def main(argv: list[str] | None = None) -> int:
    from tidy.errors import TidyError, TidyUsageError

    argv = list(sys.argv[1:] if argv is None else argv)
    parser, modules = _build_parser(argv)
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(modules[args.command].run(args) or 0)
    except TidyUsageError as exc:
        print(f"tidy {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except TidyError as exc:
        print(f"tidy {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"tidy {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
