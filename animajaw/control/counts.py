"""What a run counts, from its tick records (:class:`TickCounts`): the one definition the control
loop, the end record, the run summary, the plot and the render overlay all use."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from animajaw.control.records import FaultKind

if TYPE_CHECKING:
    from animajaw.control.records import End, TickRecord


def is_overrun(deadline_s: float | None, end_s: float | None, period_s: float) -> bool:
    """The one definition of an overrun: a tick that ended after the next tick's deadline."""
    return deadline_s is not None and end_s is not None and end_s - deadline_s > period_s


@dataclass
class TickCounts:
    """What a run counts, from its tick records: the one definition the control loop, the end
    record, the run summary, the plot and the render overlay all use.

    ticks: tick records. overruns: ticks that ended after the next tick's deadline
    (:func:`is_overrun`). skipped: deadlines passed over after overruns (the jumps in ``k``: the
    motion keeps real time). stale_reads: servo reads with no valid reply after the retries
    (one per servo per tick). retries: reads retried within a tick. hardware_errors: replies
    reporting a hardware error. injected: faults a virtual bus injected, by kind (those of the
    ticks, and the end record's from before and after the loop).
    """

    ticks: int = 0
    overruns: int = 0
    skipped: int = 0
    stale_reads: int = 0
    retries: int = 0
    hardware_errors: int = 0
    injected: Counter = field(default_factory=Counter)
    _last_k: int | None = field(default=None, repr=False, compare=False)

    FIELDS = ("ticks", "overruns", "skipped", "stale_reads", "retries", "hardware_errors")

    def add(self, tick: TickRecord, period_s: float) -> None:
        self.ticks += 1
        self.overruns += is_overrun(tick.deadline_s, tick.end_s, period_s)
        if self._last_k is not None and tick.k > self._last_k + 1:
            self.skipped += tick.k - self._last_k - 1
        self._last_k = tick.k
        self.stale_reads += len(tick.stale)
        self.retries += tick.retries
        self.hardware_errors += sum(1 for f in tick.faults if f.kind is FaultKind.HARDWARE_ERROR)
        self.add_injected(tick.injected or ())

    def add_injected(self, events) -> None:
        for event in events:
            self.injected[event.kind] += 1

    @classmethod
    def of(cls, ticks, period_s: float, end: "End | None" = None) -> "TickCounts":
        """The counts of a telemetry file's ticks (and its end record's injected faults)."""
        counts = cls()
        for tick in ticks:
            counts.add(tick, period_s)
        if end is not None:
            counts.add_injected(end.injected or ())
        return counts

    @property
    def injected_total(self) -> int:
        return sum(self.injected.values())

    def as_dict(self) -> dict:
        """The fields the end record's ``stats`` carries (``injected`` by kind)."""
        return {**{name: getattr(self, name) for name in self.FIELDS}, "injected": dict(self.injected)}

    @classmethod
    def from_dict(cls, stats: dict) -> "TickCounts":
        """The counts an end record's ``stats`` holds (missing ones 0)."""
        return cls(**{name: int(stats.get(name) or 0) for name in cls.FIELDS},
                   injected=Counter({str(k): int(v) for k, v in (stats.get("injected") or {}).items()}))

    def words(self) -> str:
        """The run summary's words: every count named, none left out."""
        kinds = ", ".join(f"{n} {kind}" for kind, n in self.injected.most_common())
        injected = f"{self.injected_total} injected faults" + (f" ({kinds})" if kinds else "")
        hardware = f", {self.hardware_errors} hardware errors" if self.hardware_errors else ""
        return (f"{self.ticks} ticks, {self.overruns} overruns, {self.skipped} skipped ticks, "
                f"{self.stale_reads} stale reads, {self.retries} retries{hardware}, {injected}")

    def overlay(self, stale_now=()) -> str:
        """One short line for a picture's overlay ("" while nothing has gone wrong)."""
        parts = []
        if self.injected_total:
            parts.append(f"injected faults {self.injected_total}")
        if self.stale_reads:
            parts.append(f"stale reads {self.stale_reads}")
        if self.retries:
            parts.append(f"retries {self.retries}")
        if self.hardware_errors:
            parts.append(f"hardware errors {self.hardware_errors}")
        if self.overruns:
            parts.append(f"overruns {self.overruns} ({self.skipped} skipped)")
        line = ", ".join(parts)
        if stale_now:
            line += ("; " if line else "") + f"stale now: servo {', '.join(str(s) for s in stale_now)}"
        return line
