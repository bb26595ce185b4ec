"""The motion registry: every parametric motion by name, with its parameters.

``MOTIONS["chew"].build(rate=1.6, cycles=4)`` -> Trajectory. ``animajaw motions`` lists them;
``animajaw trajectory NAME --param k=v`` builds one. File-based motions (keyframe files, WAV,
Rhubarb tracks, scenes) are read by :mod:`animajaw.motions.io` and listed by the CLI too.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Callable

from animajaw.checks import MAX_DURATION_S, did_you_mean
from animajaw.errors import ParameterError
from animajaw.motions.audiosync import audio_of
from animajaw.motions.chewing import chew
from animajaw.motions.eating import eat, swallow
from animajaw.motions.ops import blend_duration, blend_matrix
from animajaw.motions.shapes import MotionName
from animajaw.motions.trajectory import DEFAULT_RATE_HZ, Trajectory

import numpy as np


@dataclass(frozen=True)
class Param:
    """One motion parameter: name, default value (its type is the parameter's type), unit
    and a one-line description."""

    name: str
    default: float | int
    unit: str
    help: str

    def parse(self, text: str):
        """Parse a command-line value into the parameter's type. ParameterError if it is not
        one (the builder checks the range)."""
        kind = type(self.default)
        try:
            return kind(text) if kind is not float else float(text)
        except ValueError:
            words = "an integer" if kind is int else "a number"
            raise ParameterError(f"parameter {self.name} = {text!r}: expected {words}") from None


@dataclass(frozen=True)
class Motion:
    """A registered motion: ``build(**params)`` -> Trajectory."""

    name: str
    summary: str
    params: tuple[Param, ...]
    builder: Callable[..., Trajectory]

    def build(self, **params) -> Trajectory:
        """The trajectory for ``params`` (defaults for the rest). Raises ValueError for an
        unknown parameter or an out-of-range value (the builder's message)."""
        known = [p.name for p in self.params]
        unknown = sorted(set(params) - set(known))
        if unknown:
            raise ParameterError(f"motion {self.name}: parameter {unknown[0]!r}: expected a known "
                                 f"one{did_you_mean(unknown[0], known)}; known: {', '.join(known)}")
        return self.builder(**params)

    def parse_params(self, pairs: list[str]) -> dict:
        """``["k=v", ...]`` -> typed parameters. ParameterError for a bad pair or unknown name."""
        by_name = {p.name: p for p in self.params}
        out = {}
        for pair in pairs:
            key, sep, value = pair.partition("=")
            if not sep or key not in by_name:
                raise ParameterError(f"motion {self.name}: --param {pair!r}: expected K=V with K one "
                                     f"of {', '.join(by_name)}"
                                     + ("" if key in by_name else did_you_mean(key, by_name)))
            if key in out:  # a second value would silently win
                raise ParameterError(f"motion {self.name}: --param {pair!r}: expected {key} given once")
            out[key] = by_name[key].parse(value)
        return out


def _params(func, units: dict[str, tuple[str, str]]) -> tuple[Param, ...]:
    sig = inspect.signature(func)
    return tuple(Param(n, sig.parameters[n].default, u, h) for n, (u, h) in units.items())


def sequence(parts: list[Trajectory], rate_hz: float = DEFAULT_RATE_HZ, name: str = "sequence") -> Trajectory:
    """Concatenate trajectories; where one ends away from where the next starts, a
    minimum-jerk blend joins them. meta["parts"] lists (motion, start_s, end_s, kind), kind
    the part's ``meta["kind"]`` ("" when it has none)."""
    if not parts:
        raise ParameterError("sequence: no parts")
    total = sum(p.duration_s for p in parts)
    if total > MAX_DURATION_S:
        raise ParameterError(f"{name}: {len(parts)} parts lasting {total:.6g} s: expected at most "
                             f"{MAX_DURATION_S:g} s in all")
    t_all, v_all, spans = [], [], []
    t_next = 0.0
    prev = None
    audio = None  # the first part with a voice gives the sequence's, at that part's place
    for part in parts:
        part = part.resample(rate_hz)
        if prev is not None:
            end, start = prev.pose(len(prev) - 1), part.pose(0)
            if np.max(np.abs(end.as_array() - start.as_array())) > 1e-9:
                tb, vb = blend_matrix(end, start, blend_duration(end, start), rate_hz)
                t_all.append(t_next + tb)
                v_all.append(vb)
                t_next += tb[-1] + 1.0 / rate_hz
        t_part = part.t_s - part.t_s[0] + t_next
        track = audio_of(part.meta)
        if track is not None and audio is None:
            audio = track.shifted(t_next - float(part.t_s[0]))
        spans.append((part.meta.get("motion", "?"), float(t_part[0]), float(t_part[-1]),
                      str(part.meta.get("kind", ""))))
        t_all.append(t_part)
        v_all.append(part.values)
        t_next = t_part[-1] + 1.0 / rate_hz
        prev = part
    meta = {"motion": name, "parts": spans, "rate_hz": rate_hz}
    if audio is not None:
        meta["audio"] = audio.to_json()
    return Trajectory.from_values(np.concatenate(t_all), np.concatenate(v_all), meta)


def default_scene(rate_hz: float = DEFAULT_RATE_HZ, cycles: int = 8) -> Trajectory:
    """The default scene of the paper: eat, chew (``cycles``), swallow."""
    return sequence([eat(rate_hz=rate_hz), chew(cycles=cycles, rate_hz=rate_hz),
                     swallow(rate_hz=rate_hz)], rate_hz, MotionName.SCENE)


MOTIONS: dict[str, Motion] = {
    m.name: m
    for m in (
        Motion(MotionName.EAT, "open to take the food, hold, close (paper section 4)", _params(eat, {
            "gape_mm": ("mm", "incisal opening to take the food"),
            "open_s": ("s", "opening time"), "hold_s": ("s", "hold open"),
            "close_s": ("s", "closing time"), "rest_s": ("s", "rest before and after"),
            "rate_hz": ("Hz", "sample rate")}), eat),
        Motion(MotionName.CHEW, "periodic chewing with a tear-drop frontal path, sides alternating",
               _params(chew, {
                   "rate": ("Hz", "chewing cycles per second (human 1.3-1.5, < 3)"),
                   "gape_mm": ("mm", "incisal gape per cycle (human 15-20)"),
                   "cycles": ("", "number of cycles"),
                   "lateral_mm": ("mm", "shift toward the working side while closing (2-6)"),
                   "side_every": ("", "cycles per working side before switching"),
                   "first_side": ("", "+1 subject's left, -1 right"),
                   "rate_hz": ("Hz", "sample rate")}), chew),
        Motion(MotionName.SWALLOW, "Adam's apple up and forward and back, jaw braced, under 1 s",
               _params(swallow, {
                   "up_mm": ("mm", "throat rise (human 10-15)"),
                   "forward_mm": ("mm", "throat forward (human 7-12)"),
                   "duration_s": ("s", "burst duration (< 1)"),
                   "brace_mm": ("mm", "incisal opening held during the swallow"),
                   "rest_s": ("s", "rest before and after"), "rate_hz": ("Hz", "sample rate")}),
               swallow),
        Motion(MotionName.SCENE, "the default scene: eat, chew, swallow",
               _params(default_scene, {"rate_hz": ("Hz", "sample rate"),
                                       "cycles": ("", "chewing cycles")}), default_scene),
    )
}


def get_motion(name: str) -> Motion:
    """The registered motion ``name``. KeyError naming the known motions."""
    try:
        return MOTIONS[name]
    except KeyError:
        raise KeyError(f"no motion {name!r}; registered: {', '.join(MOTIONS)}") from None
