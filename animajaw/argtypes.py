"""argparse types for command-line values, built from :class:`animajaw.checks.Range`: finite
numbers within stated bounds, integers, ``WxH`` sizes, lists, names with the nearest valid one
suggested, baud rates. One set for every command (the CLI's and the benchmarks' options).

A type raises ``argparse.ArgumentTypeError("= '0': expected ...")``; the CLI's parser prints it
as one line, ``animajaw run: error: --rate = '0': expected a number > 0 and <= 1000 Hz``.
A leaf module (argparse and :mod:`animajaw.checks` only), so any layer's benchmark may use it.
"""

from __future__ import annotations

import argparse
import math

from animajaw.checks import IMAGE_PX, Range, did_you_mean


def _value_error(text: str, expected: str) -> argparse.ArgumentTypeError:
    return argparse.ArgumentTypeError(f"= {text!r}: expected {expected}")


def number(rng: Range):
    """An argparse type: a float in ``rng`` (NaN and infinities refused)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise _value_error(text, rng.expected()) from None
        if rng.integer:
            if not math.isfinite(value) or value != int(value):
                raise _value_error(text, rng.expected())
        if rng.problem(value):
            raise _value_error(text, rng.expected())
        return value

    parse.__name__ = "number"
    return parse


def integer(rng: Range):
    """An argparse type: an int in ``rng`` (written as an integer: "5", not "5.5" or "1e3")."""
    rng = Range(rng.lo, rng.hi, rng.unit, rng.lo_open, rng.hi_open, True)

    def parse(text: str) -> int:
        try:
            value = int(text, 10)
        except ValueError:
            raise _value_error(text, rng.expected()) from None
        if rng.problem(value):
            raise _value_error(text, rng.expected())
        return value

    parse.__name__ = "integer"
    return parse


def size(side: Range = IMAGE_PX, example: str = "640x480"):
    """An argparse type: ``WIDTHxHEIGHT`` in pixels, each side in ``side``."""

    def parse(text: str) -> tuple[int, int]:
        w, sep, h = text.lower().partition("x")
        try:
            wh = (int(w), int(h)) if sep else None
        except ValueError:
            wh = None
        expected = f"WIDTHxHEIGHT, e.g. {example}, each side {side.expected()}"
        if wh is None or side.problem(wh[0]) or side.problem(wh[1]):
            raise _value_error(text, expected)
        return wh

    parse.__name__ = "size"
    return parse


def choice_of(choices, what: str = "a name"):
    """An argparse type: one of ``choices`` (a list, or a function returning one), else the
    nearest valid name is suggested."""

    def parse(text: str) -> str:
        valid = list(choices() if callable(choices) else choices)
        if text not in valid:
            raise _value_error(text, f"{what}: one of {', '.join(valid)}{did_you_mean(text, valid)}")
        return text

    parse.__name__ = "choice"
    return parse


def number_list(rng: Range, most: int = 20):
    """An argparse type: comma-separated numbers (ints when ``rng.integer``), each in ``rng``."""

    def parse(text: str) -> list:
        items = [t.strip() for t in text.split(",") if t.strip()]
        one = integer(rng) if rng.integer else number(rng)
        if not items or len(items) > most:
            raise _value_error(text, f"1 to {most} comma-separated values, each {rng.expected()}")
        try:
            return [one(t) for t in items]
        except argparse.ArgumentTypeError:
            raise _value_error(text, f"comma-separated values, each {rng.expected()}") from None

    parse.__name__ = "list"
    return parse


def name_list(choices):
    """An argparse type: comma-separated names, each one of ``choices``."""

    def parse(text: str) -> list[str]:
        items = [t.strip() for t in text.split(",") if t.strip()]
        for item in items or [""]:
            if item not in choices:
                raise _value_error(text, f"comma-separated names from {', '.join(choices)}"
                                   + did_you_mean(item, choices))
        return items

    parse.__name__ = "names"
    return parse


def baud(text: str) -> int:
    """An argparse type: a baud rate the SDK can set (bit/s)."""
    from animajaw.hw.sdk import SDK_BAUD_RATES

    try:
        value = int(text)
    except ValueError:
        value = None
    if value not in SDK_BAUD_RATES:
        raise _value_error(text, "a baud rate in bit/s: one of " + ", ".join(map(str, SDK_BAUD_RATES)))
    return value


def limits(rng: Range) -> str:
    """Help-text words for a range's bounds: "at most 1000 Hz"."""
    if rng.hi is None:
        return rng.expected()
    unit = f" {rng.unit}" if rng.unit else ""
    hi = f"{int(rng.hi)}" if float(rng.hi).is_integer() else f"{rng.hi:g}"
    return f"at most {hi}{unit}"


def servo_spec(text: str) -> tuple[int, str]:
    """An argparse type: ``ID:MODEL`` (ID 0-252, MODEL a firmware profile's key or model number)."""
    from animajaw.profiles import available_profiles

    sid, sep, model = text.partition(":")
    if not sep or not sid.strip().isdigit() or not model.strip():
        raise _value_error(text, "ID:MODEL, e.g. 1:xm430-w350")
    value = int(sid)
    if not 0 <= value <= 252:
        raise _value_error(text, "an ID from 0 to 252")
    known = list(available_profiles())
    if model.strip().lower() not in known and not model.strip().isdigit():
        raise _value_error(text, "a MODEL of animajaw profiles: " + ", ".join(known)
                           + did_you_mean(model.strip(), known))
    return value, model.strip()


def servo_list(text: str) -> list[tuple[int, str]]:
    """An argparse type: comma-separated ``ID:MODEL`` servos (see :func:`servo_spec`)."""
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise _value_error(text, "ID:MODEL,... e.g. 1:xm430-w350,2:xl330-m288")
    try:
        return [servo_spec(t) for t in items]
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"= {text!r}: {str(exc).split(': ', 1)[-1]}") from None
