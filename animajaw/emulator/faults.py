"""Fault injection for the virtual bus: dropped, delayed and corrupted replies, muted servos,
power cuts and hardware errors, each logged exactly once as a :class:`FaultEvent`.

Faults are drawn from a seeded generator, so a run with the same seed and the same traffic
injects the same faults. A spec string (the ``--faults`` option) builds an injector::

    drop=0.02,corrupt=0.01,delay=3ms,mute=3,lose=2@5s,restore=2@8s,error=1:0x20@4s,seed=7

``drop``/``corrupt`` are probabilities per reply (all servos), ``delay`` extra reply latency,
``mute=ID`` silences a servo from the start, ``lose=ID@T`` cuts its power at time T (seconds
from the start of the run), ``restore=ID@T`` powers it again, ``error=ID:BITS@T`` raises
Hardware Error Status bits.

Every event goes to :meth:`FaultInjector.record`: it is counted by kind (``counts``), kept in
``events`` (unless ``keep_events`` is off, for a long-running server), and handed to each
listener (``animajaw virtual-bus --fault-log`` writes them to a file as they happen).
"""

from __future__ import annotations

import random
from collections import Counter
from dataclasses import dataclass, field, fields, replace
from typing import Callable, Iterable

from animajaw.checks import MAX_DURATION_S, Range, did_you_mean
from animajaw.errors import AnimajawError


class FaultSpecError(AnimajawError, ValueError):
    """A ``--faults`` spec could not be parsed (a command-line value: exit status 2)."""

    exit_code = 2


@dataclass(frozen=True)
class FaultEvent:
    """One injected fault. ``kind``: drop, corrupt, delay, mute, power_cut, power_restore,
    hardware_error."""

    t_s: float
    servo_id: int
    kind: str
    detail: str = ""

    def to_json(self) -> dict:
        """The event as telemetry stores it (``injected`` lists of tick and end records)."""
        return {"t_s": self.t_s, "servo": self.servo_id, "kind": self.kind, "detail": self.detail}

    @classmethod
    def from_json(cls, doc: dict) -> "FaultEvent":
        """The inverse of :meth:`to_json`; KeyError/TypeError/ValueError for a malformed one."""
        return cls(float(doc["t_s"]), int(doc["servo"]), str(doc["kind"]), str(doc.get("detail", "")))


@dataclass
class ReplyFaults:
    """Per-reply fault settings for one servo (or for all, as the default)."""

    drop: float = 0.0
    corrupt: float = 0.0
    delay_s: float = 0.0
    muted: bool = False


@dataclass(order=True)
class _Scheduled:
    t_s: float
    seq: int
    kind: str = field(compare=False)
    servo_id: int = field(compare=False)
    action: Callable = field(compare=False)
    detail: str = field(compare=False, default="")


class FaultInjector:
    """Decides the fate of each reply and runs scheduled faults against a bus."""

    def __init__(self, seed: int = 0, *, keep_events: bool = True, spec: str = ""):
        self._rng = random.Random(seed)
        self.default = ReplyFaults()
        # per servo, only the settings given for it: the rest follow the default as it changes
        self.per_servo: dict[int, dict[str, object]] = {}
        self.events: list[FaultEvent] = []
        self.keep_events = keep_events
        self.counts: Counter = Counter()  # injected events by kind
        self.listeners: list[Callable[[FaultEvent], None]] = []
        self.spec = spec  # the --faults text this came from, for messages
        self._schedule: list[_Scheduled] = []
        self._seq = 0
        self.t0_s: float | None = None

    def record(self, event: FaultEvent) -> None:
        """One injected fault: counted, kept (``keep_events``), passed to the listeners."""
        self.counts[event.kind] += 1
        if self.keep_events:
            self.events.append(event)
        for listener in self.listeners:
            listener(event)

    def named_servos(self) -> set[int]:
        """The servo IDs this injector's faults name (mute, power, hardware errors, settings)."""
        return set(self.per_servo) | {item.servo_id for item in self._schedule}

    def check_servos(self, ids: Iterable[int]) -> None:
        """FaultSpecError when a fault names a servo that is not among ``ids`` (the bus's)."""
        ids = sorted(ids)
        for sid in sorted(self.named_servos()):
            if sid not in ids:
                raise FaultSpecError(f"--faults {self.spec!r}: servo {sid}: expected a servo of the "
                                     f"bus ({', '.join(map(str, ids))})")

    def summary(self) -> str:
        """"12 drop, 3 corrupt" (by kind, most first), or "none"."""
        return ", ".join(f"{n} {kind}" for kind, n in self.counts.most_common()) or "none"

    # -- configuration ------------------------------------------------------------------
    def settings(self, servo_id: int) -> ReplyFaults:
        override = self.per_servo.get(servo_id)
        return replace(self.default, **override) if override else self.default

    def configure(self, servo_id: int | None = None, **values) -> None:
        """Set drop/corrupt/delay_s/muted for one servo, or for all when ``servo_id`` is None.

        A setting given for one servo overrides the default for it; its other settings keep
        following the default, whenever that is changed."""
        known = {f.name for f in fields(ReplyFaults)}
        for key in values:
            if key not in known:
                raise FaultSpecError(f"unknown fault setting {key!r} (expected one of {sorted(known)})")
        if servo_id is None:
            for key, value in values.items():
                setattr(self.default, key, value)
        else:
            self.per_servo.setdefault(servo_id, {}).update(values)

    def mute(self, servo_id: int, muted: bool = True, t_s: float = 0.0) -> None:
        self.configure(servo_id, muted=muted)
        self.record(FaultEvent(t_s, servo_id, "mute", "on" if muted else "off"))

    def at(self, t_s: float, kind: str, servo_id: int, action: Callable, detail: str = "") -> None:
        """Schedule ``action(bus, t_s)`` at ``t_s`` seconds after the first traffic."""
        self._seq += 1
        self._schedule.append(_Scheduled(t_s, self._seq, kind, servo_id, action, detail))
        self._schedule.sort()

    def cut_power_at(self, t_s: float, servo_id: int) -> None:
        self.at(t_s, "power_cut", servo_id, lambda bus, now: bus.servo_any(servo_id).cut_power())

    def restore_power_at(self, t_s: float, servo_id: int) -> None:
        self.at(t_s, "power_restore", servo_id,
                lambda bus, now: bus.servo_any(servo_id).restore_power(now))

    def hardware_error_at(self, t_s: float, servo_id: int, bits: int) -> None:
        self.at(t_s, "hardware_error", servo_id,
                lambda bus, now: bus.servo_any(servo_id).raise_hardware_error(bits), f"0x{bits:02X}")

    # -- at run time --------------------------------------------------------------------
    def run_due(self, bus, t_s: float) -> None:
        """Run the scheduled faults that are due at ``t_s``."""
        if self.t0_s is None:
            self.t0_s = t_s
        while self._schedule and self.t0_s + self._schedule[0].t_s <= t_s:
            item = self._schedule.pop(0)
            when = self.t0_s + item.t_s
            item.action(bus, when)
            self.record(FaultEvent(when, item.servo_id, item.kind, item.detail))

    def on_reply(self, servo_id: int, data: bytes, t_s: float) -> tuple[bytes | None, float]:
        """Fate of one reply: (bytes to send or None if dropped, extra delay in seconds)."""
        cfg = self.settings(servo_id)
        if cfg.muted:
            return None, 0.0
        if cfg.drop and self._rng.random() < cfg.drop:
            self.record(FaultEvent(t_s, servo_id, "drop"))
            return None, 0.0
        if cfg.corrupt and self._rng.random() < cfg.corrupt:
            data = self._corrupt(data)
            self.record(FaultEvent(t_s, servo_id, "corrupt"))
        if cfg.delay_s:
            self.record(FaultEvent(t_s, servo_id, "delay", f"{cfg.delay_s * 1e3:.1f} ms"))
        return data, cfg.delay_s

    def _corrupt(self, data: bytes) -> bytes:
        """Flip one bit past the header, so the packet is recognised but its CRC fails."""
        out = bytearray(data)
        start = 4 if len(out) > 6 else 0
        k = self._rng.randrange(start, len(out))
        out[k] ^= 1 << self._rng.randrange(8)
        return bytes(out)

    def count(self, kind: str | None = None, servo_id: int | None = None) -> int:
        return sum(1 for e in self.events
                   if (kind is None or e.kind == kind) and (servo_id is None or e.servo_id == servo_id))


#: Ranges of the spec's numbers.
PROBABILITY = Range(0.0, 1.0)
DELAY_S = Range(0.0, 1.0, "s")
AT_S = Range(0.0, MAX_DURATION_S, "s")
SERVO_ID = Range(0, 252, integer=True)
BITS = Range(1, 255, integer=True)
SEED = Range(0, 2**63 - 1, integer=True)
SPEC_KEYS = ("drop", "corrupt", "delay", "mute", "lose", "restore", "error", "seed")
ONCE_KEYS = ("drop", "corrupt", "delay", "seed")  # settings; the others are events


def _fail(spec: str, what: str, text: str, expected: str) -> FaultSpecError:
    return FaultSpecError(f"--faults {spec!r}: {what} = {text!r}: expected {expected}")


def _seconds(text: str, spec: str, what: str, rng: Range) -> float:
    body = text.strip()
    scale = 1e-3 if body.endswith("ms") else 1.0
    body = body[:-2] if body.endswith("ms") else body[:-1] if body.endswith("s") else body
    try:
        value = float(body) * scale
    except ValueError:
        value = float("nan")
    if rng.problem(value):
        raise _fail(spec, what, text, f"a time such as 5s or 20ms, {rng.expected()}")
    return value


def _int(text: str, spec: str, what: str, rng: Range) -> int:
    try:
        value = int(text.strip(), 0)
    except ValueError:
        value = None
    if value is None or rng.problem(value):
        raise _fail(spec, what, text, rng.expected())
    return value


def parse_fault_spec(spec: str, *, keep_events: bool = True) -> FaultInjector:
    """Build an injector from a spec such as ``drop=0.02,corrupt=0.01,lose=2@5s``. Every
    number is checked (probabilities 0-1, delays up to 1 s, times up to an hour, IDs 0-252,
    bits 1-255); FaultSpecError names the part and what was expected."""
    pairs = [p for p in (spec or "").split(",") if p.strip()]
    seed = 0
    for p in pairs:
        if p.strip().startswith("seed="):
            seed = _int(p.split("=", 1)[1], spec, "seed", SEED)
    inj = FaultInjector(seed, keep_events=keep_events, spec=spec or "")
    given: set[str] = set()
    for pair in pairs:
        key, sep, value = pair.strip().partition("=")
        if not sep:
            raise _fail(spec, "part", pair, "key=value")
        if key in ONCE_KEYS and key in given:  # a second setting would silently win
            raise _fail(spec, key, value, f"{key} given once (the events lose, restore, error and "
                        "mute may repeat)")
        given.add(key)
        if key in ("drop", "corrupt"):
            try:
                prob = float(value)
            except ValueError:
                prob = float("nan")
            if PROBABILITY.problem(prob):
                raise _fail(spec, key, value, f"a probability, {PROBABILITY.expected()}")
            inj.configure(None, **{key: prob})
        elif key == "delay":
            inj.configure(None, delay_s=_seconds(value, spec, key, DELAY_S))
        elif key == "mute":
            inj.mute(_int(value, spec, "mute servo ID", SERVO_ID))
        elif key in ("lose", "restore", "error"):
            target, at, when = value.partition("@")
            if not at:
                raise _fail(spec, key, value, "ID@TIME, e.g. 2@5s" if key != "error" else "ID:BITS@TIME")
            t_s = _seconds(when, spec, f"{key} time", AT_S)
            if key == "error":
                sid, _, bits = target.partition(":")
                inj.hardware_error_at(t_s, _int(sid, spec, "error servo ID", SERVO_ID),
                                      _int(bits or "0x20", spec, "error bits", BITS))
            elif key == "lose":
                inj.cut_power_at(t_s, _int(target, spec, "lose servo ID", SERVO_ID))
            else:
                inj.restore_power_at(t_s, _int(target, spec, "restore servo ID", SERVO_ID))
        elif key != "seed":
            raise _fail(spec, "key", key, "one of " + ", ".join(SPEC_KEYS) + did_you_mean(key, SPEC_KEYS))
    return inj
