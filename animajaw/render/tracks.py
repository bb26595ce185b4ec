"""What to draw: the jaw poses of a run or a trajectory, per sample, with the overlay's figures.

A ``PoseTrack`` holds, per sample (a control tick of a telemetry file, or a trajectory sample):
the trajectory time, the commanded pose and (telemetry only) the read-back pose, the loop rate
and a one-line fault summary. Poses are rows ``[hinge_rad, tx_m, ty_m, tz_m, throat_up_m,
throat_forward_m]`` as in the telemetry (``JawPose.as_array``).

Resampling to a frame rate is sample-and-hold: the frame at time t shows the last sample at or
before t (never an interpolation), so a rendered frame is exactly the pose the controller
logged. Read-back rows missing from the file (a stale read) hold the last good read-back.
Pure numpy; no drawing library.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from animajaw.errors import DataFileError
from animajaw.kinematics.pose import JawPose
from animajaw.motions.audiosync import AudioTrack, audio_of
from animajaw.motions.shapes import MotionName

SOURCES = ("readback", "commanded", "both")
LOOP_RATE_WINDOW_S = 1.0


@dataclass(frozen=True)
class Part:
    """A named part of a motion (e.g. "eat", "chew", "swallow"), trajectory seconds; ``kind``:
    the kind of motion it is (a ``MotionName`` value, "" unknown)."""

    name: str
    start_s: float
    end_s: float
    kind: str = ""


@dataclass(frozen=True)
class PoseTrack:
    """Poses per sample. t_s (N,) trajectory seconds; commanded (N, 6); readback (N, 6) or None
    (a trajectory has no read-back); loop_hz (N,) measured control rate over the last second
    (NaN when unknown); fault_count (N,) faults so far; faults (N,) one-line summaries ("" none);
    parts: the motion's parts when known; kind "telemetry" or "trajectory"."""

    t_s: np.ndarray
    commanded: np.ndarray
    readback: np.ndarray | None
    loop_hz: np.ndarray
    fault_count: np.ndarray
    faults: tuple
    parts: tuple = ()
    path: str = ""
    kind: str = "telemetry"
    rate_hz: float = float("nan")
    audio: AudioTrack | None = None  # the voice, its start in this track's time (a movie's sound)

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def has_readback(self) -> bool:
        return self.readback is not None

    def poses(self, source: str) -> np.ndarray:
        """(N, 6) pose rows of ``source`` ("commanded" or "readback"). DataFileError when a
        trajectory is asked for its read-back."""
        if source == "commanded":
            return self.commanded
        if source == "readback":
            if self.readback is None:
                raise DataFileError(self.path, "source", source,
                                    "commanded (a trajectory file has no read-back; "
                                    "render a telemetry file for readback/both)")
            return self.readback
        raise ValueError(f"source = {source!r}: expected commanded or readback")

    def pose(self, source: str, i: int) -> JawPose:
        return JawPose.from_array(self.poses(source)[i])

    def kind_at(self, t_s: float) -> str:
        """Kind of the part containing ``t_s`` ("" when unknown)."""
        for part in self.parts:
            if part.start_s - 1e-9 <= t_s <= part.end_s + 1e-9:
                return part.kind
        return ""

    def select(self, index) -> "PoseTrack":
        """The samples at ``index`` (an int array), in that order."""
        idx = np.asarray(index, dtype=int)
        return replace(
            self, t_s=self.t_s[idx], commanded=self.commanded[idx],
            readback=None if self.readback is None else self.readback[idx],
            loop_hz=self.loop_hz[idx], fault_count=self.fault_count[idx],
            faults=tuple(self.faults[i] for i in idx))

    def frame_indices(self, fps: float, start_s: float | None = None,
                      end_s: float | None = None) -> np.ndarray:
        """Sample index shown at each frame of a ``fps`` movie from ``start_s`` to ``end_s``
        (defaults: the whole track): the last sample at or before each frame time."""
        if len(self) == 0:
            return np.zeros(0, dtype=int)
        if fps <= 0:
            raise ValueError(f"fps = {fps}: expected a positive frame rate")
        t0 = self.frame_start_s(start_s)
        t1 = self.t_s[-1] if end_s is None else min(float(end_s), self.t_s[-1])
        if t1 < t0:
            return np.zeros(0, dtype=int)
        frame_t = t0 + np.arange(int(np.floor((t1 - t0) * fps + 1e-9)) + 1) / fps
        idx = np.searchsorted(self.t_s, frame_t + 1e-9, side="right") - 1
        return np.clip(idx, 0, len(self) - 1)

    def frame_start_s(self, start_s: float | None = None) -> float:
        """The time of a movie's first frame from ``start_s`` (default: the track's start)."""
        return float(self.t_s[0] if start_s is None else max(float(start_s), self.t_s[0]))

    def resample(self, fps: float, start_s=None, end_s=None) -> "PoseTrack":
        return self.select(self.frame_indices(fps, start_s, end_s))


def _hold(rows: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Rows containing NaN replaced by the last complete row before them (``fallback``, (6,)
    or (N, 6), before any)."""
    bad = ~np.all(np.isfinite(rows), axis=1)
    if not bad.any():
        return rows.copy()
    last_good = np.maximum.accumulate(np.where(bad, -1, np.arange(len(rows))))
    held = rows[np.maximum(last_good, 0)]
    return np.where((last_good >= 0)[:, None], held, np.broadcast_to(fallback, rows.shape))


def _loop_rate(start_s: np.ndarray) -> np.ndarray:
    """Control ticks per second over the trailing ``LOOP_RATE_WINDOW_S`` at each tick."""
    n = len(start_s)
    rate = np.full(n, np.nan)
    if n < 2:
        return rate
    j = np.searchsorted(start_s, start_s - LOOP_RATE_WINDOW_S, side="left")
    i = np.arange(n)
    span = start_s - start_s[j]
    ok = (i > j) & (span > 0)
    rate[ok] = (i - j)[ok] / span[ok]
    return rate


def _fault_summaries(ticks, period_s: float, end=None) -> tuple[np.ndarray, tuple]:
    """Per tick: faults the controller saw so far (stale reads and hardware errors), and the
    overlay's line naming injected faults, stale reads, retries and overruns apart
    (:meth:`~animajaw.control.records.TickCounts.overlay`, the counts of the run summary). The
    end record's injected faults count from the first tick (those of the start-up) or at the
    last (those after the loop), so the last frame says what the run summary says."""
    from animajaw.control.counts import TickCounts

    counts = TickCounts()
    count, text = [], []
    extra = list(end.injected or ()) if end is not None else []
    if ticks and extra:
        first = ticks[0].start_s if ticks[0].start_s is not None else float("inf")
        counts.add_injected(e for e in extra if e.t_s <= first)
        extra = [e for e in extra if e.t_s > first]
    for i, tick in enumerate(ticks):
        counts.add(tick, period_s)
        if i == len(ticks) - 1:
            counts.add_injected(extra)
        count.append(counts.stale_reads + counts.hardware_errors)
        text.append(counts.overlay(tick.stale))
    return np.asarray(count, dtype=int), tuple(text)


def _parts(meta_parts) -> tuple:
    """Parts from a trajectory's meta or a telemetry header: (name, start, end) triples or
    {name, start_s, end_s} tables."""
    from animajaw.control.records import part_tuple

    out = []
    for item in meta_parts or ():
        try:
            out.append(Part(*part_tuple(item)))
        except (KeyError, TypeError, ValueError):
            continue  # an unknown layout of parts: render without them
    return tuple(out)


def _pose_rows(ticks, name: str) -> np.ndarray:
    rows = np.full((len(ticks), 6), np.nan)
    for i, tick in enumerate(ticks):
        pose = tick.pose(name)
        if pose is not None:
            rows[i] = pose.values
    return rows


def track_from_ticks(ticks, header=None, path="", end=None) -> PoseTrack:
    """A track from telemetry tick records (``TickRecord``, as ``read_telemetry`` or the
    follower gives them), the file's ``Header`` (None: no parts, rate unknown) and its ``End``
    record (its injected faults join the overlay's counts)."""
    t_s = np.array([t.t_s for t in ticks], dtype=float).reshape(-1)
    cmd = _hold(_pose_rows(ticks, "cmd_pose"), np.zeros(6))
    rb_raw = _pose_rows(ticks, "rb_pose")
    # before the first good read-back, show the command (nothing better is known)
    rb = _hold(rb_raw, cmd)
    start = np.array([t.t_s if t.start_s is None else t.start_s for t in ticks], dtype=float)
    rate = header.rate_hz if header is not None else float("nan")
    count, text = _fault_summaries(ticks, 1.0 / rate if rate > 0 else float("inf"), end)
    parts = _parts(header.parts) if header is not None else ()
    return PoseTrack(t_s=t_s, commanded=cmd, readback=rb, loop_hz=_loop_rate(start),
                     fault_count=count, faults=text, parts=parts, path=str(path),
                     kind="telemetry", rate_hz=header.rate_hz if header is not None else float("nan"),
                     audio=None if header is None or header.audio is None
                     else AudioTrack(header.audio.file, header.audio.start_s))


def track_from_trajectory(traj, path="") -> PoseTrack:
    """A commanded-only track from an ``animajaw.motions.trajectory.Trajectory``."""
    t_s = np.asarray(traj.t_s, dtype=float)
    cmd = np.column_stack([traj.hinge_rad, traj.translation_m, traj.throat_m]).astype(float)
    n = len(t_s)
    return PoseTrack(t_s=t_s, commanded=cmd, readback=None, loop_hz=np.full(n, np.nan),
                     fault_count=np.zeros(n, dtype=int), faults=("",) * n,
                     parts=_parts(traj.parts()), path=str(path),
                     kind="trajectory", rate_hz=float((traj.meta or {}).get("rate_hz", np.nan)),
                     audio=audio_of(traj.meta or {}))


def is_telemetry(path) -> bool:
    """True when the file's first line is an animajaw telemetry header."""
    from animajaw.control.telemetry import FORMAT

    try:
        with open(path, encoding="utf-8") as fh:
            first = fh.readline()
        record = json.loads(first)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(record, dict) and record.get("format") == FORMAT


def check_poses(track: PoseTrack, source: str) -> None:
    """DataFileError naming the first sample of ``source`` (commanded, readback or both) whose
    pose the skin is not made for (see :func:`animajaw.skin.limits.pose_problem`)."""
    from animajaw.skin.limits import pose_problem

    for name in (("commanded", "readback") if source == "both" else (source,)):
        bad = pose_problem(track.poses(name))
        if bad is not None:
            i, expected = bad
            raise DataFileError(track.path, f"{name} pose at t = {track.t_s[i]:.4g} s",
                                [round(float(v), 6) for v in track.poses(name)[i]], expected)


def load_track(path) -> PoseTrack:
    """A telemetry file (JSON Lines) or a trajectory file (CSV/JSON). DataFileError for a
    missing or unreadable file, or a telemetry file without ticks."""
    path = Path(path)
    if not path.exists():
        raise DataFileError(path, "file", str(path), "an existing telemetry or trajectory file")
    # a trajectory is .csv or .json; anything else is read as telemetry, whose reader names
    # what is wrong with it (binary, empty, no header) rather than its extension
    if is_telemetry(path) or path.suffix.lower() not in (".csv", ".json"):
        from animajaw.control.telemetry import read_telemetry

        tel = read_telemetry(path)
        if not tel.ticks:
            raise DataFileError(path, "ticks", 0, "a telemetry file with at least one tick")
        return track_from_ticks(tel.ticks, tel.header, path, tel.end)
    from animajaw.motions.io import load_trajectory

    return track_from_trajectory(load_trajectory(path), path)


def key_frames(track: PoseTrack, source: str = "commanded") -> list[tuple[str, int]]:
    """Sample indices of the demo's key frames: [("mouth open", i), ("mid-chew", j),
    ("swallowing", k)]. With the motion's parts known: the largest hinge in the eating part,
    the largest lateral swing in the middle half of the chewing part, the highest throat in the
    swallowing part; without them, the same extremes over the whole track (the lateral swing
    and the throat lift happen only while chewing and swallowing in these motions)."""
    poses = track.poses(source)
    t = track.t_s
    everywhere = np.ones(len(track), dtype=bool)

    def within(kind: str, middle: bool = False) -> np.ndarray:
        for part in track.parts:
            if part.kind == kind:
                a, b = part.start_s, part.end_s
                if middle:
                    a, b = a + 0.25 * (b - a), b - 0.25 * (b - a)
                mask = (t >= a) & (t <= b)
                if mask.any():
                    return mask
        return everywhere

    def arg_max(values: np.ndarray, mask: np.ndarray) -> int:
        return int(np.flatnonzero(mask)[np.argmax(values[mask])])

    return [
        ("mouth open", arg_max(poses[:, 0], within(MotionName.EAT))),
        ("mid-chew", arg_max(np.abs(poses[:, 1]) + 1e-3 * poses[:, 0], within(MotionName.CHEW, True))),
        ("swallowing", arg_max(poses[:, 4], within(MotionName.SWALLOW))),
    ]
