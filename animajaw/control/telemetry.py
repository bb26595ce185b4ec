"""Telemetry of a run: one JSON Lines file, a header, one record per control tick, an end record.

Crash safety: every record is written and flushed as soon as its tick ends (by the control
loop: before it sleeps, or, when it runs flat out, while the next tick's reply is on the wire), so
a crashed or killed process loses at most the last tick; with ``sync=True`` (the default for real
runs) a writer thread also ``fdatasync``s each record, so a power cut loses at most the tick in
flight. A reader tolerates a truncated last line (the tick being written when the power went).

Record kinds (``"type"``): ``header`` (rig, motion, rate, servos, joints), ``tick`` (k, times,
commanded pose and ticks, read-back ticks and pose, tracking error, stale servos, faults,
interventions), ``event`` (start-up steps, faults, stop reasons) and ``end`` (reason, exit code,
counters).
"""

from __future__ import annotations

import json
import logging
import os
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from animajaw.errors import DataFileError

log = logging.getLogger(__name__)
FORMAT = "animajaw-telemetry"
VERSION = 1


class TelemetryWriter:
    """Append-only JSON Lines writer; ``sync`` fdatasyncs each record from a writer thread.

    A record goes to the kernel (``os.write``, no user-space buffer) as it is written, so a
    crashed or killed process loses at most the record being written. The one exception keeps
    the control loop off the disk: while the writer thread is inside ``fdatasync``, an append to
    the same file can block for tens of milliseconds (ext4 makes it wait for the journal commit
    the sync started: 26 ms seen at 200 Hz on this machine), so records written meanwhile are
    handed to the thread, which writes them as soon as the sync returns, in order, before the
    next sync. A kill during a sync therefore loses the records of that sync's duration (one
    tick on a healthy disk); a power cut loses what was not yet synced."""

    def __init__(self, path, *, sync: bool = True, overwrite: bool = False):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and not overwrite:
            # never lose a recorded run by accident
            raise DataFileError(self.path, "telemetry", str(self.path),
                                "a new file (use --overwrite to replace it)")
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644)
        self.sync = sync
        self.records = 0
        self.handed_over = 0  # records written by the thread because a sync was in progress
        self._lock = threading.Lock()
        self._held: list[bytes] = []  # records waiting for the sync in progress to end
        self._syncing = False
        self._wake = threading.Event()
        self._closing = False
        self._error: OSError | None = None
        self._thread = None
        if sync:
            self._thread = threading.Thread(target=self._syncer, name="telemetry-sync", daemon=True)
            self._thread.start()

    def _syncer(self) -> None:
        while True:
            self._wake.wait()
            with self._lock:
                self._wake.clear()
                self._write_held()
                closing = self._closing
                self._syncing = True
            try:
                os.fdatasync(self._fd)
            except OSError as exc:
                self._error = exc
            finally:
                with self._lock:
                    self._syncing = False
                    if self._held:
                        self._wake.set()  # written during the sync: write and sync them now
            if closing or self._error is not None:
                return

    def _write_held(self) -> None:
        held, self._held = self._held, []
        for line in held:
            self._write_all(line)

    def _write_all(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            view = view[os.write(self._fd, view):]

    def write(self, record: dict) -> None:
        if self._fd < 0:
            raise ValueError(f"telemetry {self.path} is closed")
        line = (json.dumps(record, separators=(",", ":"), default=_jsonable) + "\n").encode("utf-8")
        with self._lock:
            if self._syncing or self._held:
                self._held.append(line)  # a sync is in progress: the thread writes it after
                self.handed_over += 1
            else:
                self._write_all(line)
        self.records += 1
        if self._thread is not None:
            self._wake.set()

    def close(self) -> None:
        if self._fd < 0:
            return
        if self._thread is not None:
            with self._lock:
                self._closing = True
            self._wake.set()
            self._thread.join(timeout=5.0)
        with self._lock:
            self._write_held()  # the thread stopped on an error or did not finish in time
        os.fsync(self._fd)
        os.close(self._fd)
        self._fd = -1

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _jsonable(obj):
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


@dataclass
class Telemetry:
    """A telemetry file read back. ``ticks`` is the list of tick records, in order."""

    path: Path
    header: dict
    ticks: list[dict]
    events: list[dict] = field(default_factory=list)
    end: dict | None = None
    truncated: bool = False

    def servo_ids(self) -> list[int]:
        return [int(s["id"]) for s in self.header.get("servos", [])]

    def array(self, key: str) -> np.ndarray:
        """Stack a per-tick field (list-valued, e.g. ``cmd_pose``) into an (N, ...) array; None -> NaN."""
        rows = [t.get(key) for t in self.ticks]
        width = next((len(r) for r in rows if r is not None), 0)
        return np.array([r if r is not None else [np.nan] * width for r in rows], dtype=float)

    def ticks_of(self, key: str, servo_id: int) -> np.ndarray:
        """Per-servo tick values of ``cmd_ticks`` or ``rb_ticks`` (NaN where stale)."""
        sid = str(servo_id)
        return np.array([(t.get(key) or {}).get(sid, np.nan) if (t.get(key) or {}).get(sid) is not None
                         else np.nan for t in self.ticks], dtype=float)

    def times(self) -> np.ndarray:
        return np.array([t["t_s"] for t in self.ticks], dtype=float)


def read_telemetry(path) -> Telemetry:
    """Read a telemetry file; a truncated final line is dropped (and flagged), anything else
    malformed raises DataFileError naming the file, the line and what was expected."""
    path = Path(path)
    if not path.exists():
        raise DataFileError(path, "file", str(path), "an existing telemetry file")
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        raise DataFileError(path, "line 1", "(binary data)", "a telemetry file (JSON Lines text)") from None
    except IsADirectoryError:
        raise DataFileError(path, "file", str(path), "a telemetry file, not a folder") from None
    except PermissionError as exc:
        raise DataFileError(path, "file", str(path), f"a readable file ({exc.strerror})") from None
    header, ticks, events, end, truncated = None, [], [], None, False
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            if n == len(lines):
                truncated = True
                log.warning("%s: last line %d is incomplete (run interrupted?); ignored", path, n)
                continue
            raise DataFileError(path, f"line {n}", line[:40], "one JSON object per line") from None
        kind = record.get("type") if isinstance(record, dict) else None
        if n == 1 or header is None:
            if kind != "header" or record.get("format") != FORMAT:
                raise DataFileError(path, f"line {n}.format", record.get("format") if isinstance(record, dict)
                                    else record, f'a header record with format "{FORMAT}"')
            header = record
        elif kind == "tick":
            for key in ("k", "t_s", "cmd_ticks"):
                if key not in record:
                    raise DataFileError(path, f"line {n}.{key}", None, "a tick record with k, t_s, cmd_ticks")
            ticks.append(record)
        elif kind == "event":
            events.append(record)
        elif kind == "end":
            end = record
        else:
            raise DataFileError(path, f"line {n}.type", kind, "header, tick, event or end")
    if header is None:
        raise DataFileError(path, "line 1", "", "a telemetry header")
    return Telemetry(path, header, ticks, events, end, truncated)
