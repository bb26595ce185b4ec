"""Command-line values, checked where argparse parses them: one set of types for every command.

- :class:`Parser`: an ``ArgumentParser`` whose usage errors are one line
  (``animajaw run: error: --rate = '0': expected a number > 0 and <= 1000 Hz``), exit status 2.
- the argparse types (:mod:`animajaw.argtypes`, re-exported here): :func:`number` /
  :func:`integer` from :class:`animajaw.checks.Range` (finite, within the stated bounds),
  :func:`size` for ``WxH``, :func:`choice_of` for a name with the nearest valid one suggested,
  lists, baud rates; :func:`limits` words a range for a help text ("at most 1000").
- :func:`plain`: a docstring as help text (no reStructuredText markup).

Subcommands get the same class (argparse builds subparsers with the parent's class).
"""

from __future__ import annotations

import argparse
import re
import sys

from animajaw.argtypes import (baud, choice_of, integer, limits, name_list, number,  # noqa: F401
                               number_list, servo_list, servo_spec, size)


class Parser(argparse.ArgumentParser):
    """Usage errors on one line: ``PROG: error: MESSAGE (PROG --help: usage)``; exit 2."""

    def error(self, message: str):
        message = re.sub(r"^argument ([^:]+): ", r"\1 ", " ".join(message.split()))
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def plain(doc: str | None) -> str:
    """A docstring as help text: reStructuredText roles and literals become plain words
    (``:mod:`x``` and ````x```` -> x)."""
    text = doc or ""
    text = re.sub(r":[a-z]+:`~?([^`]+)`", r"\1", text)
    text = re.sub(r"``([^`]+)``", r"\1", text)
    return re.sub(r"`([^`]+)`", r"\1", text).strip()


def say_error(command: str, message: str) -> None:
    """Print a command's error as the one line the CLI prints for any error."""
    print(f"animajaw {command}: error: {' '.join(str(message).split())}", file=sys.stderr)
