"""Tracking: how closely the read-back jaw follows the wanted pose, at the same tick.

Per joint, in the unit of the channel it drives (degrees for the hinge, millimetres for the
rest): the read-back pose's channel (forward kinematics of the servos' positions) minus the
wanted pose's (the trajectory at the tick's own time), RMS and 99th percentile of its size
over the ticks that have both. Where the rig moves the jaw's translation, one more figure,
``translation``: the size of the 3-D translation error over the channels the rig drives.

The one definition used by the control loop (the run summary and the end record's
``stats["tracking"]``) and by ``animajaw plot`` (from the tick records), so they agree.
"""

from __future__ import annotations

import math
from array import array
from dataclasses import dataclass

import numpy as np

from animajaw.kinematics.pose import Channel

TRANSLATION = "translation"
_TRANSLATION_CHANNELS = (Channel.TX, Channel.TY, Channel.TZ)


@dataclass(frozen=True)
class Tracking:
    """One joint's (or the translation's) tracking: RMS and p99 of |read-back - wanted|."""

    name: str
    unit: str  # "deg" or "mm"
    rms: float
    p99: float
    samples: int

    def to_json(self) -> dict:
        return {"name": self.name, "unit": self.unit, "rms": self.rms, "p99": self.p99,
                "samples": self.samples}

    @classmethod
    def from_json(cls, doc: dict) -> "Tracking":
        return cls(str(doc["name"]), str(doc["unit"]), float(doc["rms"]), float(doc["p99"]),
                   int(doc["samples"]))


def _scale(channel: Channel) -> tuple[str, float]:
    return ("deg", math.degrees(1.0)) if channel.unit == "rad" else ("mm", 1e3)


class TrackingStats:
    """Collects read-back minus wanted per joint, tick by tick. ``joints``: (name, drives)
    pairs: a rig's joints or a telemetry header's servos."""

    def __init__(self, joints):
        self.joints = [(str(name), Channel(drives)) for name, drives in joints if drives]
        self._errors = {name: array("d") for name, _ in self.joints}
        self._translation = [c.index for _, c in self.joints if c in _TRANSLATION_CHANNELS]
        self._trans = array("d")

    @classmethod
    def of_rig(cls, rig) -> "TrackingStats":
        return cls((j.name, j.drives) for j in rig.joints)

    @classmethod
    def of_header(cls, header) -> "TrackingStats":
        return cls((s.joint, s.drives) for s in header.servos)

    def add(self, tick) -> None:
        want, rb = tick.want_pose, tick.rb_pose
        if want is None or rb is None:
            return
        w, r = want.values, rb.values
        for name, channel in self.joints:
            i = channel.index
            self._errors[name].append(r[i] - w[i])
        if self._translation:
            self._trans.append(math.sqrt(sum((r[i] - w[i]) ** 2 for i in self._translation)))

    def result(self) -> list[Tracking]:
        out = []
        for name, channel in self.joints:
            unit, scale = _scale(channel)
            out.append(_figures(name, unit, np.abs(np.frombuffer(self._errors[name])) * scale))
        if self._translation:
            out.append(_figures(TRANSLATION, "mm", np.frombuffer(self._trans) * 1e3))
        return out


def _figures(name: str, unit: str, size: np.ndarray) -> Tracking:
    if size.size == 0:
        return Tracking(name, unit, math.nan, math.nan, 0)
    return Tracking(name, unit, float(np.sqrt(np.mean(size ** 2))), float(np.percentile(size, 99)),
                    int(size.size))


def tracking_of(header, ticks) -> list[Tracking]:
    """The tracking of a telemetry file's ticks (its header names the joints)."""
    stats = TrackingStats.of_header(header)
    for tick in ticks:
        stats.add(tick)
    return stats.result()


def words(tracking: list[Tracking]) -> str:
    """The summary's words: "tracking (read-back vs wanted): jaw_hinge 0.031 deg RMS, 0.072
    p99; ...". "" when nothing was tracked."""
    items = [f"{t.name} {t.rms:.3f} {t.unit} RMS, {t.p99:.3f} p99" for t in tracking if t.samples]
    return "tracking (read-back vs wanted, same tick): " + "; ".join(items) if items else ""
