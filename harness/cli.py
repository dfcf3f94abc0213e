"""``harness`` command line: a thin layer over the library.

Each subcommand lives in its own module under ``harness/commands/`` exposing ``add_arguments(parser)``
and ``run(args) -> int``; modules are imported only when their command runs, so ``--help`` is fast.
Library errors (:class:`harness.errors.HarnessError`) become one line on stderr and exit code 1.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

# name -> (module, one-line help). Add a command by adding one line here.
COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("harness.commands.run", "run a pipeline (tio, depth, ...) on a sequence and compare denoiser variants"),
    "synth": ("harness.commands.synth", "render a synthetic thermal sequence and write it in a dataset format"),
    "list": ("harness.commands.list_datasets", "list registered datasets and sequences, and which are on disk"),
    "info": ("harness.commands.info", "describe one sequence: frames, resolution, bit depth, duration, GT, IMU"),
    "regress": ("harness.commands.regress", "run the regression suite and compare metrics with a baseline"),
    "denoise-bag": ("harness.commands.denoise_bag", "write a copy of a ROS bag with a denoised image topic"),
}


def _build_parser(argv: list[str]) -> tuple[argparse.ArgumentParser, dict]:
    from harness import __version__

    parser = argparse.ArgumentParser(prog="harness", description="Evaluate thermal denoisers on downstream robotics tasks")
    parser.add_argument("--version", action="version", version=f"harness {__version__}")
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
    from harness.errors import HarnessError, HarnessUsageError

    argv = list(sys.argv[1:] if argv is None else argv)
    parser, modules = _build_parser(argv)
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(modules[args.command].run(args) or 0)
    except HarnessUsageError as exc:
        print(f"harness {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except HarnessError as exc:
        print(f"harness {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"harness {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
