"""Checking input before work starts: numeric ranges with stated maxima, strict keys, versions.

One set of checks serves the command line (:mod:`animajaw.cli.args` builds argparse types from
the same :class:`Range` objects) and every file loader (rig, keyframes, scene, trajectory,
profile, telemetry, Rhubarb, WAV), so a number is refused with the same words wherever it comes
from. Pure: no I/O.

- :class:`Range`: finite, optionally an integer, within [lo, hi] (either end open or absent);
  ``expected()`` says so in words, ``problem(value)`` says what is wrong with a value.
- :func:`number` / :func:`integer`: a value from a file, checked, or a DataFileError naming the
  file, the key, the value and the range.
- :func:`check_keys`: unknown keys refused with the nearest valid name (difflib).
- :func:`check_version`: unsupported format versions refused.
- The stated maxima (``MAX_*``): what animajaw is made for, written once.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Iterable, Mapping

from animajaw.errors import DataFileError

#: The longest motion, trajectory, recording or run: one hour.
MAX_DURATION_S = 3600.0
#: The highest sample rate of a trajectory and the highest control rate: a Dynamixel bus at
#: 1 Mbps needs about a millisecond for one servo's goal and read-back.
MAX_RATE_HZ = 1000.0
#: The most samples a trajectory may hold (an hour at the highest rate, and a blend-in).
MAX_SAMPLES = int(MAX_DURATION_S * MAX_RATE_HZ) + 100_000
#: Pose values a file may give (the safety envelope clamps far inside these): the hinge
#: within half a turn, the jaw's translation and the throat within 100 mm of rest.
MAX_HINGE_RAD = math.pi
MAX_TRANSLATION_M = 0.1
#: Skin nodes of the default head (the head generator needs 300 for a mouth).
MIN_SKIN_NODES, MAX_SKIN_NODES = 300, 100_000
#: Picture sides in pixels (renders, the live window) and frame rates.
MIN_IMAGE_PX, MAX_IMAGE_PX = 16, 4096
MAX_FPS = 120.0


@dataclass(frozen=True)
class Range:
    """A finite number within [lo, hi]: ``lo``/``hi`` None for no bound, ``lo_open`` /
    ``hi_open`` to exclude the end, ``integer`` for whole numbers; ``unit`` for the words."""

    lo: float | None = None
    hi: float | None = None
    unit: str = ""
    lo_open: bool = False
    hi_open: bool = False
    integer: bool = False

    def expected(self) -> str:
        """What a valid value is, in words: "a number > 0 and <= 1000 Hz"."""
        kind = "an integer" if self.integer else "a number"
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {_fmt(self.lo)}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {_fmt(self.hi)}")
        text = kind + (" " + " and ".join(parts) if parts else "")
        return text + (f" {self.unit}" if self.unit else "")

    def problem(self, value) -> str | None:
        """None if ``value`` is valid, else what is expected (the words of :meth:`expected`)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return self.expected()
        if not math.isfinite(value):
            return self.expected()
        if self.integer and float(value) != int(value):
            return self.expected()
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            return self.expected()
        if self.hi is not None and (value > self.hi or (self.hi_open and value == self.hi)):
            return self.expected()
        return None

    def contains(self, value) -> bool:
        return self.problem(value) is None


def _fmt(v: float) -> str:
    return f"{int(v)}" if float(v).is_integer() and abs(v) < 1e15 else f"{v:g}"


#: Ranges used in more than one place.
RATE_HZ = Range(0.0, MAX_RATE_HZ, "Hz", lo_open=True)
DURATION_S = Range(0.0, MAX_DURATION_S, "s")
SKIN_NODES = Range(MIN_SKIN_NODES, MAX_SKIN_NODES, integer=True)
FPS = Range(0.0, MAX_FPS, "fps", lo_open=True)
IMAGE_PX = Range(MIN_IMAGE_PX, MAX_IMAGE_PX, "px", integer=True)
#: The Bus Watchdog counts up to 127 units of 20 ms; a USB adapter's latency timer is 1-255 ms.
WATCHDOG_MS = Range(0, 2540, "ms", integer=True)
LATENCY_MS = Range(0.0, 255.0, "ms")
#: How far a run's voice may be moved against its motion (--audio-offset-ms).
AUDIO_OFFSET_MS = Range(-2000.0, 2000.0, "ms")


def number(path, key: str, value, rng: Range = Range()) -> float:
    """``value`` (from a file) as a float, or DataFileError naming the file, the key, the value
    and the range."""
    problem = rng.problem(value)
    if problem:
        raise DataFileError(path, key, value, problem)
    return float(value)


def integer(path, key: str, value, rng: Range = Range(integer=True)) -> int:
    """``value`` (from a file) as an int (a float with a fraction, or a bool, is refused)."""
    if isinstance(value, float) or isinstance(value, bool):
        raise DataFileError(path, key, value, Range(rng.lo, rng.hi, rng.unit, rng.lo_open,
                                                    rng.hi_open, True).expected())
    return int(number(path, key, value, Range(rng.lo, rng.hi, rng.unit, rng.lo_open,
                                              rng.hi_open, True)))


def nearest(word: str, choices: Iterable[str]) -> str | None:
    """The valid name closest to ``word`` (difflib), or None when none is close."""
    close = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=0.5)
    return close[0] if close else None


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """" (did you mean 'x'?)" for the nearest valid name, or ""."""
    best = nearest(word, choices)
    return f" (did you mean {best!r}?)" if best else ""


def check_keys(path, table: Mapping, allowed: Iterable[str], prefix: str = "") -> None:
    """Refuse a key of ``table`` not in ``allowed``: DataFileError naming it, the nearest valid
    name and the valid ones. ``prefix`` is the table's own dotted key (``"keys[2]."``)."""
    allowed = list(allowed)
    for key in table:
        if key not in allowed:
            raise DataFileError(path, f"{prefix}{key}", table[key],
                                f"a known key{did_you_mean(key, allowed)}; known: "
                                + ", ".join(allowed))


def check_choice(path, key: str, value, choices: Iterable[str]) -> str:
    """``value`` if it is one of ``choices``, else DataFileError with the nearest one."""
    choices = list(choices)
    if not isinstance(value, str) or value not in choices:
        hint = did_you_mean(value, choices) if isinstance(value, str) else ""
        raise DataFileError(path, key, value, f"one of {', '.join(choices)}{hint}")
    return value


def check_version(path, value, supported: Iterable[int], key: str = "version") -> int:
    """``value`` if it is a supported format version, else DataFileError."""
    supported = list(supported)
    if isinstance(value, bool) or not isinstance(value, int) or value not in supported:
        raise DataFileError(path, key, value, "a supported format version ("
                            + ", ".join(map(str, supported)) + ")")
    return value
