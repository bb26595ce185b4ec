"""The records of a telemetry file, one type per kind, and their JSON form.

A telemetry file (:mod:`animajaw.control.telemetry`) is JSON Lines: a :class:`Header`, then one
:class:`TickRecord` per control tick, :class:`Event` records (start-up steps) and an
:class:`End` record. These types are what the writer (the control loop and the session) writes
and what every reader (plot, render, the live viewer, the loop benchmark, tests) gets back:
``to_json`` gives the line's object, :func:`parse_record` turns one back into its type.

Versions: :data:`VERSION` is written in the header. A new field comes with a default, so a
file written before it existed still reads (the field takes its default) and the version stays;
only a change of meaning raises it. A file of a newer version than this code knows is refused
(one line naming the version), never misread.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

from animajaw.emulator.faults import FaultEvent
from animajaw.kinematics.pose import JawPose

FORMAT = "animajaw-telemetry"
VERSION = 1


class RecordError(ValueError):
    """A record that is not what its kind needs: ``key`` names the field, ``expected`` what it
    should hold (the reader turns it into a DataFileError naming the file and the line)."""

    def __init__(self, key: str, value, expected: str):
        super().__init__(f"{key} = {value!r}: expected {expected}")
        self.key, self.value, self.expected = key, value, expected


class FaultKind(StrEnum):
    """What went wrong with one servo in one tick."""

    STALE = "stale"  # no valid reply (``detail``: why)
    HARDWARE_ERROR = "hardware_error"  # the reply's error byte reports a hardware error


@dataclass(frozen=True, slots=True)
class TickFault:
    """One fault of one servo in one tick."""

    servo: int
    kind: FaultKind
    detail: str = ""

    def to_json(self) -> dict:
        return {"servo": self.servo, "kind": str(self.kind), "detail": self.detail}

    @classmethod
    def from_json(cls, doc: dict) -> "TickFault":
        return cls(int(doc["servo"]), FaultKind(doc["kind"]), str(doc.get("detail") or ""))


@dataclass(frozen=True, slots=True)
class ServoEntry:
    """One servo of the rig as the header lists it."""

    id: int
    model: str
    joint: str
    drives: str

    def to_json(self) -> dict:
        return {"id": self.id, "model": self.model, "joint": self.joint, "drives": self.drives}

    @classmethod
    def from_json(cls, doc: dict) -> "ServoEntry":
        return cls(int(doc["id"]), str(doc.get("model", "")), str(doc.get("joint", f"servo {doc['id']}")),
                   str(doc.get("drives", "")))


@dataclass(frozen=True)
class RunAudio:
    """A run's voice as its header keeps it: the WAV ``file``, the motion time its first sample
    was due (``start_s``: the motion's own start plus ``offset_ms``, what --audio-offset-ms
    asked) and ``output``: "played" or why it was not (no output, virtual time)."""

    file: str
    start_s: float
    offset_ms: float = 0.0
    output: str = ""

    def to_json(self) -> dict:
        return {"file": self.file, "start_s": self.start_s, "offset_ms": self.offset_ms,
                "output": self.output}

    @classmethod
    def from_json(cls, doc) -> "RunAudio":
        try:
            out = cls(str(doc["file"]), float(doc["start_s"]), float(doc.get("offset_ms", 0.0)),
                      str(doc.get("output", "")))
        except (KeyError, TypeError, ValueError, AttributeError):
            raise RecordError("audio", doc, "{file, start_s, offset_ms, output}") from None
        if not (math.isfinite(out.start_s) and math.isfinite(out.offset_ms)):
            raise RecordError("audio", doc, "finite start_s and offset_ms")
        return out


@dataclass(frozen=True)
class Header:
    """The first line: what ran, on what, at which rate. ``parts``: the motion's named parts
    as (name, start_s, end_s, kind) in trajectory time, kind a ``MotionName`` value or "" (a
    file written before parts had kinds reads with ""); ``lead_ms``: how far ahead the loop
    commanded each joint (feed-forward, by joint name; empty without it); ``audio``: the voice
    played with the motion (None: a silent run); ``extra``: keys this
    version does not know, kept as they were."""

    rig: str
    rate_hz: float
    motion: str = "trajectory"
    stop_policy: str = ""
    parts: tuple[tuple[str, float, float, str], ...] = ()
    servos: tuple[ServoEntry, ...] = ()
    port: str = ""
    baud: int | None = None
    virtual: bool | None = None
    lead_ms: dict[str, float] = field(default_factory=dict)
    audio: RunAudio | None = None
    version: int = VERSION
    extra: dict = field(default_factory=dict)

    @property
    def servo_ids(self) -> list[int]:
        return [s.id for s in self.servos]

    def to_json(self) -> dict:
        doc = {"type": "header", "format": FORMAT, "version": self.version, "rig": self.rig,
               "rate_hz": self.rate_hz, "stop_policy": self.stop_policy, "motion": self.motion,
               "parts": [list(p) for p in self.parts], "servos": [s.to_json() for s in self.servos],
               "port": self.port, "baud": self.baud}
        if self.virtual is not None:
            doc["virtual"] = self.virtual
        if self.lead_ms:
            doc["lead_ms"] = dict(self.lead_ms)
        if self.audio is not None:
            doc["audio"] = self.audio.to_json()
        return {**doc, **self.extra}

    _KNOWN = ("type", "format", "version", "rig", "rate_hz", "stop_policy", "motion", "parts",
              "servos", "port", "baud", "virtual", "lead_ms", "audio")

    @classmethod
    def from_json(cls, doc: dict) -> "Header":
        if doc.get("format") != FORMAT or doc.get("type") != "header":
            raise RecordError("format", doc.get("format"), f'a header record with format "{FORMAT}"')
        version = doc.get("version")
        if not isinstance(version, int) or isinstance(version, bool) or not 1 <= version <= VERSION:
            raise RecordError("version", version, f"a telemetry format version from 1 to {VERSION} "
                              "(a file written by a newer animajaw?)")
        rate = _number(doc, "rate_hz", positive=True)
        parts = []
        for item in doc.get("parts") or ():
            try:  # a part of an unknown layout is left out: the file still reads
                parts.append(part_tuple(item))
            except (KeyError, TypeError, ValueError):
                continue
        try:
            servos = tuple(ServoEntry.from_json(s) for s in doc.get("servos") or ())
        except (KeyError, TypeError, ValueError):
            raise RecordError("servos", doc.get("servos"), "a list of {id, model, joint, drives}") from None
        baud = doc.get("baud")
        leads = doc.get("lead_ms") or {}
        if not isinstance(leads, dict) or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                              for v in leads.values()):
            raise RecordError("lead_ms", leads, "a table of joint name: lead in ms")
        return cls(rig=str(doc.get("rig", "")), rate_hz=rate, motion=str(doc.get("motion", "trajectory")),
                   stop_policy=str(doc.get("stop_policy", "")), parts=tuple(parts), servos=servos,
                   port=str(doc.get("port", "")), baud=int(baud) if isinstance(baud, (int, float)) else None,
                   virtual=doc.get("virtual"), lead_ms={str(k): float(v) for k, v in leads.items()},
                   audio=None if doc.get("audio") is None else RunAudio.from_json(doc["audio"]),
                   version=version,
                   extra={k: v for k, v in doc.items() if k not in cls._KNOWN})


@dataclass(slots=True)
class TickRecord:
    """One control tick.

    k: tick number (deadlines ``t0 + k / rate``; a jump means skipped deadlines). t_s: motion
    time of the tick (negative during the blend-in from the start pose). deadline_s, start_s,
    end_s: the loop clock's seconds. want_pose: the trajectory's pose at ``t_s``; ahead_pose:
    the pose asked of the safety envelope, the trajectory ahead by each joint's feed-forward lead
    (None without feed-forward, and in a file written before it); cmd_pose: the pose the
    safety envelope let through; rb_pose: the read-back pose (forward kinematics of
    the last good read-back of each servo; None in a file that lacks it). cmd_ticks / rb_ticks /
    current_raw: per servo ID (rb_ticks None where this tick's read was stale). stale: servo IDs
    with no valid reply. faults: what went wrong, per servo. interventions: the envelope's, as
    text. read: how the state was read (a ``ReadMethod`` value). injected: faults the virtual
    bus injected during the tick (None when not emulated). retries: reads retried within the
    tick (after a lost or corrupt reply).
    """

    k: int
    t_s: float
    cmd_ticks: dict[int, int]
    deadline_s: float | None = None
    start_s: float | None = None
    end_s: float | None = None
    want_pose: JawPose | None = None
    ahead_pose: JawPose | None = None
    cmd_pose: JawPose | None = None
    rb_pose: JawPose | None = None
    rb_ticks: dict[int, int | None] = field(default_factory=dict)
    current_raw: dict[int, int | None] = field(default_factory=dict)
    stale: list[int] = field(default_factory=list)
    faults: list[TickFault] = field(default_factory=list)
    interventions: list[str] = field(default_factory=list)
    read: str = ""
    injected: list[FaultEvent] | None = None
    retries: int = 0  # reads retried within the tick (a file written before it reads 0)

    @property
    def err_ticks(self) -> dict[int, int | None]:
        """Read-back minus commanded ticks per servo (None where either is missing)."""
        cmd = self.cmd_ticks
        return {s: (v - cmd[s]) if v is not None and s in cmd else None for s, v in self.rb_ticks.items()}

    def pose(self, name: str) -> JawPose | None:
        """``want_pose``, ``cmd_pose`` or ``rb_pose`` by name."""
        if name not in POSE_FIELDS:
            raise ValueError(f"pose {name!r}: expected one of {POSE_FIELDS}")
        return getattr(self, name)

    def to_json(self) -> dict:
        cmd, rb = self.cmd_ticks, self.rb_ticks
        doc = {
            "type": "tick", "k": self.k, "t_s": self.t_s, "deadline_s": self.deadline_s,
            "start_s": self.start_s, "end_s": self.end_s,
            "want_pose": _pose_json(self.want_pose), "cmd_pose": _pose_json(self.cmd_pose),
            "cmd_ticks": {str(s): v for s, v in cmd.items()},
            "rb_ticks": {str(s): v for s, v in rb.items()},
            "rb_pose": _pose_json(self.rb_pose),
            "err_ticks": {str(s): (v - cmd[s]) if v is not None and s in cmd else None for s, v in rb.items()},
            "current_raw": {str(s): v for s, v in self.current_raw.items()},
            "stale": self.stale, "faults": [f.to_json() for f in self.faults],
            "interventions": self.interventions, "read": self.read, "retries": self.retries,
        }
        if self.ahead_pose is not None:
            doc["ahead_pose"] = _pose_json(self.ahead_pose)
        if self.injected is not None:
            doc["injected"] = [e.to_json() for e in self.injected]
        return doc

    @classmethod
    def from_json(cls, doc: dict) -> "TickRecord":
        for key in ("k", "t_s", "cmd_ticks"):
            if key not in doc:
                raise RecordError(key, None, "a tick record with k, t_s, cmd_ticks")
        injected = doc.get("injected")
        try:
            return cls(
                k=int(doc["k"]), t_s=float(doc["t_s"]), cmd_ticks=_by_servo(doc["cmd_ticks"]),
                deadline_s=_opt_float(doc.get("deadline_s")), start_s=_opt_float(doc.get("start_s")),
                end_s=_opt_float(doc.get("end_s")),
                want_pose=_pose(doc.get("want_pose"), "want_pose"),
                ahead_pose=_pose(doc.get("ahead_pose"), "ahead_pose"),
                cmd_pose=_pose(doc.get("cmd_pose"), "cmd_pose"),
                rb_pose=_pose(doc.get("rb_pose"), "rb_pose"), rb_ticks=_by_servo(doc.get("rb_ticks")),
                current_raw=_by_servo(doc.get("current_raw")),
                stale=[int(s) for s in doc.get("stale") or ()],
                faults=[TickFault.from_json(f) for f in doc.get("faults") or ()],
                interventions=[str(i) for i in doc.get("interventions") or ()],
                read=str(doc.get("read") or ""),
                injected=None if injected is None else [FaultEvent.from_json(e) for e in injected],
                retries=int(doc.get("retries") or 0))
        except RecordError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise RecordError("tick", str(exc), "a tick record as animajaw writes it") from None


POSE_FIELDS = ("want_pose", "ahead_pose", "cmd_pose", "rb_pose")


@dataclass(frozen=True)
class Event:
    """A start-up step or other event: ``kind`` (ping, configure, armed, start) and its details."""

    t_s: float
    kind: str
    detail: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"type": "event", "t_s": self.t_s, "kind": self.kind, **self.detail}

    @classmethod
    def from_json(cls, doc: dict) -> "Event":
        return cls(float(doc.get("t_s", math.nan)), str(doc.get("kind", "")),
                   {k: v for k, v in doc.items() if k not in ("type", "t_s", "kind")})


@dataclass(frozen=True)
class End:
    """The last line: why the run ended, the exit code, the stop policy applied, the loop's
    counters (``LoopStats.as_dict``) and, on a virtual bus, the injected faults no tick
    recorded (before the loop or after it)."""

    t_s: float
    reason: str
    message: str
    exit_code: int
    stop_policy: str = ""
    stats: dict = field(default_factory=dict)
    injected: list[FaultEvent] | None = None

    def to_json(self) -> dict:
        doc = {"type": "end", "t_s": self.t_s, "reason": self.reason, "message": self.message,
               "exit_code": self.exit_code, "stop_policy": self.stop_policy, "stats": self.stats}
        if self.injected is not None:
            doc["injected"] = [e.to_json() for e in self.injected]
        return doc

    @classmethod
    def from_json(cls, doc: dict) -> "End":
        injected = doc.get("injected")
        try:
            return cls(float(doc.get("t_s", math.nan)), str(doc.get("reason", "")), str(doc.get("message", "")),
                       int(doc.get("exit_code", -1)), str(doc.get("stop_policy", "")), dict(doc.get("stats") or {}),
                       None if injected is None else [FaultEvent.from_json(e) for e in injected])
        except (KeyError, TypeError, ValueError) as exc:
            raise RecordError("end", str(exc), "an end record as animajaw writes it") from None


def part_tuple(item) -> tuple[str, float, float, str]:
    """A motion part as (name, start_s, end_s, kind) from a list (kind optional) or a table."""
    if isinstance(item, dict):
        return str(item["name"]), float(item["start_s"]), float(item["end_s"]), str(item.get("kind", ""))
    name, start, end, *kind = item
    if len(kind) > 1:
        raise ValueError(f"part {item!r}: expected (name, start_s, end_s[, kind])")
    return str(name), float(start), float(end), str(kind[0]) if kind else ""


Record = Header | TickRecord | Event | End
_KINDS = {"tick": TickRecord, "event": Event, "end": End, "header": Header}


def parse_record(doc) -> Record:
    """One line's object as its record type; RecordError for an unknown kind or a bad record."""
    kind = doc.get("type") if isinstance(doc, dict) else None
    if kind not in _KINDS:
        raise RecordError("type", kind, "header, tick, event or end")
    return _KINDS[kind].from_json(doc)


# -- field helpers -------------------------------------------------------------------------------
def _pose_json(pose: JawPose | None):
    return None if pose is None else list(pose.values)


def _pose(value, key: str = "pose") -> JawPose | None:
    """A pose from its six numbers; None when absent (null: the writer writes null for a pose it
    could not compute). Anything else that is not six finite numbers: RecordError naming it."""
    if value is None:
        return None
    if (not isinstance(value, list) or len(value) != 6
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                       for v in value)):
        raise RecordError(key, value, "six finite numbers (or null)")
    return JawPose.from_values(value)


def pose_or_none(pose: JawPose) -> JawPose | None:
    """``pose`` if every value is finite, else None (what the writer records for it)."""
    return pose if all(math.isfinite(v) for v in pose.values) else None


def _by_servo(doc) -> dict:
    return {int(s): (None if v is None else int(v)) for s, v in (doc or {}).items()}


def _opt_float(value) -> float | None:
    return None if value is None else float(value)


def _number(doc: dict, key: str, *, positive: bool = False) -> float:
    value = doc.get(key)
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (positive and value <= 0):
        raise RecordError(key, value, "a positive number" if positive else "a number")
    return float(value)
