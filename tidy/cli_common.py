"""The lazy subcommand machinery shared by the ``tidy`` and ``harness`` command lines.

Each subcommand is a module exposing ``add_arguments(parser)`` and ``run(args) -> int``; a module is
imported only when its command runs (``--help`` stays fast), and a command whose module is not in
this build is not advertised. An ``error`` exception becomes one line on stderr and exit code 1, a
``usage_error`` exit code 2; anything else escaping is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys


def run_cli(prog: str, description: str, version: str, commands: dict[str, tuple[str, str]],
            error: type[Exception] | tuple[type[Exception], ...], usage_error: type[Exception], argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``), run the chosen command and return its exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--version", action="version", version=f"{prog} {version}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules = {}
    # Only import the module of the command being run (or none for plain --help).
    wanted = next((a for a in argv if not a.startswith("-")), None)
    for name, (modname, help_) in commands.items():
        if importlib.util.find_spec(modname) is None:  # command not built yet: do not advertise it
            continue
        p = sub.add_parser(name, help=help_, description=help_)
        if name == wanted:
            mod = importlib.import_module(modname)
            mod.add_arguments(p)
            modules[name] = mod
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(modules[args.command].run(args) or 0)
    except usage_error as exc:
        print(f"{prog} {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except error as exc:
        print(f"{prog} {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prog} {args.command}: interrupted", file=sys.stderr)
        return 130
