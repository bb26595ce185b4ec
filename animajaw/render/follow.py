"""Following a telemetry file while a run writes it (the live viewer's input).

``TelemetryFollower.poll()`` reads whatever was appended since the last call and returns the
new tick records. A last line without its newline is kept back until the rest arrives (the
writer flushes whole records, but a reader can still catch one half written). A line that is
not JSON although complete is logged and skipped: the viewer must never stop a run's display
over one bad record. If the file shrinks (a new run replaced it) the follower starts over.

Only the latest ticks are kept (``keep_s`` seconds of control time) plus running counters, so
following a long run needs constant memory. Pure Python; no drawing library.
"""

from __future__ import annotations

import collections
import json
import logging
from pathlib import Path

import numpy as np

from animajaw.control.counts import TickCounts
from animajaw.control.records import End, Header, RecordError, TickRecord, parse_record
from animajaw.kinematics.pose import JawPose

log = logging.getLogger(__name__)


class TelemetryFollower:
    """Incremental reader of a growing telemetry file. After ``poll()``: ``header`` (Header or
    None), ``latest`` (last tick record or None), ``end`` (end record or None), ``ticks_seen``,
    ``counts`` (the run's :class:`~animajaw.control.records.TickCounts` so far), ``fault_total``
    (stale reads and hardware errors so far), ``loop_hz()``, ``finished``. A file replaced by
    another (a new inode: a new run's telemetry renamed into place) is followed from its start."""

    def __init__(self, path, keep_s: float = 2.0):
        self.path = Path(path)
        self.keep_s = keep_s
        self._reset()

    def _reset(self) -> None:
        self._offset = 0
        self._partial = b""
        self.header: Header | None = None
        self.end: End | None = None
        self.latest: TickRecord | None = None
        self.recent: collections.deque = collections.deque()
        self.ticks_seen = 0
        self.counts = TickCounts()
        self.bad_lines = 0
        self._inode = None

    @property
    def fault_total(self) -> int:
        return self.counts.stale_reads + self.counts.hardware_errors

    @property
    def finished(self) -> bool:
        return self.end is not None

    def poll(self) -> list[TickRecord]:
        """New tick records since the last call (possibly none)."""
        try:
            st = self.path.stat()
            size = st.st_size
            if self._inode is not None and st.st_ino != self._inode:
                log.info("%s was replaced: a new run; following it from the start", self.path)
                self._reset()
            self._inode = st.st_ino
        except FileNotFoundError:
            return []
        if size < self._offset:
            log.info("%s shrank: a new run; following it from the start", self.path)
            self._reset()
        if size == self._offset:
            return []
        with open(self.path, "rb") as fh:
            fh.seek(self._offset)
            data = fh.read(size - self._offset)
        self._offset += len(data)
        lines = (self._partial + data).split(b"\n")
        self._partial = lines.pop()  # b"" when the data ended with a newline
        new = []
        for raw in lines:
            if not raw.strip():
                continue
            try:
                record = parse_record(json.loads(raw))
            except (json.JSONDecodeError, UnicodeDecodeError, RecordError) as exc:
                self.bad_lines += 1
                log.warning("%s: a line that is not a telemetry record was skipped (%r...: %s)",
                            self.path, raw[:40], exc)
                continue
            if isinstance(record, Header):
                self.header = record
            elif isinstance(record, End):
                self.end = record
            elif isinstance(record, TickRecord):
                self._take(record)
                new.append(record)
        return new

    def _take(self, tick: TickRecord) -> None:
        self.latest = tick
        self.ticks_seen += 1
        rate = self.header.rate_hz if self.header is not None else 0.0
        self.counts.add(tick, 1.0 / rate if rate > 0 else float("inf"))
        stamp = tick.t_s if tick.start_s is None else tick.start_s
        self.recent.append(stamp)
        while self.recent and self.recent[0] < stamp - self.keep_s:
            self.recent.popleft()

    def loop_hz(self, window_s: float = 1.0) -> float:
        """Ticks per second over the last ``window_s`` of control time (NaN before two ticks)."""
        if len(self.recent) < 2:
            return float("nan")
        stamps = np.fromiter(self.recent, dtype=float)
        first = int(np.searchsorted(stamps, stamps[-1] - window_s, side="left"))
        span = stamps[-1] - stamps[first]
        return float((len(stamps) - 1 - first) / span) if span > 0 else float("nan")

    def fault_text(self) -> str:
        """The overlay's line: injected faults, stale reads, retries, overruns so far, each
        named, and the servos stale in the latest tick (:meth:`TickCounts.overlay`)."""
        return self.counts.overlay(self.latest.stale if self.latest is not None else ())

    def pose(self, source: str) -> JawPose | None:
        """Latest pose of ``source`` ("commanded" or "readback"; None before the first tick or
        when the latest read-back is missing)."""
        if self.latest is None:
            return None
        return self.latest.cmd_pose if source == "commanded" else self.latest.rb_pose
