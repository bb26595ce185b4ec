"""The command line: a thin front end over the library.

Each subcommand lives in its own module ``animajaw/cli/<name>.py`` that defines
``register(subparsers)``; the module adds one parser and sets ``func`` to a function taking the
parsed ``args`` and returning an exit code. Add new modules to ``COMMAND_MODULES``.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
import traceback

from animajaw import __version__
from animajaw.cli.args import Parser, say_error
from animajaw.errors import AnimajawError

COMMAND_MODULES = [
    "bench",
    "virtual_bus",
    "run",
    "demo",
    "profiles",
    "motions",
    "trajectory",
    "commands",
    "simulate",
    "scan",
    "calibrate",
    "tune",
    "plot",
    "render",
    "view",
    "bake",
    "face",
]


def build_parser() -> Parser:
    parser = Parser(
        prog="animajaw",
        description="Hardware-in-the-loop controller for an animatronic jaw (Dynamixel servos, "
        "virtual servo bus, spring-mass skin).",
    )
    parser.add_argument("--version", action="version", version=f"animajaw {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"animajaw.cli.{name}")
        module.register(sub)
    return parser


def _innermost(parser: argparse.ArgumentParser, args) -> argparse.ArgumentParser:
    """The parser of the deepest (sub)command ``args`` were parsed for."""
    while True:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        name = getattr(args, subs[0].dest, None) if subs else None
        if name is None:
            return parser
        parser = subs[0].choices[name]


def main(argv: list[str] | None = None) -> int:
    """Run one command; every failure ends as one line on stderr and a non-zero exit status:
    usage errors 2, errors animajaw raises on purpose their ``exit_code`` (1 unless said), an
    interruption 130, and anything unexpected one line naming it (with -v, its traceback)."""
    parser = build_parser()
    try:
        args, extra = parser.parse_known_args(argv)
        if extra:  # refused by the (sub)command they were given to, as its own usage error
            _innermost(parser, args).error(f"unrecognized arguments: {' '.join(extra)}")
    except SystemExit as exc:  # a usage error (one line printed) or --help / --version
        return exc.code if isinstance(exc.code, int) else 2
    logging.basicConfig(
        level=logging.WARNING - 10 * min(args.verbose, 2),
        format="%(levelname)s %(name)s: %(message)s",
    )
    logging.captureWarnings(True)  # library warnings as log lines, not raw warnings
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except AnimajawError as exc:
        say_error(args.command, str(exc))
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"animajaw {args.command}: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        say_error(args.command, "out of memory (ask for less: fewer nodes, frames, samples or "
                  "pixels)")
        return 1
    except Exception as exc:  # noqa: BLE001 - the last net: no traceback reaches a user
        if args.verbose:
            traceback.print_exc()
        first = (str(exc).strip().splitlines() or [""])[0]
        say_error(args.command, f"unexpected {type(exc).__name__}: {first} (a bug in animajaw: "
                  "please report it with the command line; -v shows where)")
        return 1
