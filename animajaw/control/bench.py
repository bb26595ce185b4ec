"""Control loop speed: 4 servos on a virtual bus served on a pty, through the real SDK.

``animajaw bench loop`` runs the real control loop (``animajaw.control.runner.prepare`` on the
pty, the session's start-up, the fixed-rate loop with its telemetry) against an
``animajaw virtual-bus`` server started in a separate process (so the emulated servos do not
take the loop's CPU or GIL), and prints:

1. holding a rate (default 200 Hz for 60 s at 1 Mbps): achieved rate, period jitter (median,
   p99 and max of |tick start interval - period|, from the telemetry's ``start_s``), start
   lateness against the absolute deadlines, overruns, skipped ticks, retried, stale and
   fallen-back reads;
2. the wire limit: the bytes one tick puts on the wire (Sync Write of the goals, Fast Sync Read
   request and its combined reply, sizes taken from the packets the SDK really sends, Return
   Delay Time 0) x 10 bits / baud = wire time per tick, hence the wire-limited rate; then the
   loop asked for twice that rate on a bus with wire-time emulation, and the fraction of the
   wire limit it achieves.

Beside each run an idle probe process per core (``stallprobe``, pinned to it) sleeps 1 ms at a
time and records when it was kept off the CPU for more than 3 ms: the machine's own stalls (the
kernel, other programs, the virtual machine's host) on either core. The report says how many of the loop's overruns
overlapped one of them: an overrun during a machine stall longer than the period is not the
loop's doing, and no program on that machine can avoid it.

The issue's targets (200 Hz held for 60 s, p99 jitter < 1 ms, no overrun; at 1 Mbps >= 80 % of
the wire limit) are printed as information: a benchmark never asserts. The pty carries the
host's bytes at once (a pty has no baud rate); the bus's wire-time emulation times the servos'
replies, so only the reply's share of the wire time is emulated.
"""

from __future__ import annotations

import math
import os
import select
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from animajaw.control.stallprobe import MachineStalls, StallProbe, terminate
from animajaw.errors import AnimajawError

DEFAULT_SERVOS = "1:xm430-w350,2:xm430-w350,3:xl330-m288,4:xl330-m288"
BITS_PER_BYTE = 10  # start + 8 data + stop
TARGET_RATE_HZ, TARGET_SECONDS, TARGET_P99_MS, TARGET_WIRE_FRACTION = 200.0, 60.0, 1.0, 0.80
QUICK_SECONDS, QUICK_WIRE_SECONDS = 3.0, 2.0
SERVER_START_S = 30.0
#: The reply latency allowed during a run's start-up (not part of the figures): a virtual bus in
#: another process on a busy machine can be kept off its core for tens of milliseconds, and the
#: start-up gives each ping or EEPROM read three tries.
STARTUP_LATENCY_MS = 100.0
RT_PRIORITY = 10


# -- what one tick puts on the wire -------------------------------------------------------------
@dataclass(frozen=True)
class WireBudget:
    """Bytes of one control tick on the wire and the rate they allow at ``baud_bps``."""

    baud_bps: int
    sync_write_bytes: int
    read_request_bytes: int
    read_reply_bytes: int
    read_method: str

    @property
    def total_bytes(self) -> int:
        return self.sync_write_bytes + self.read_request_bytes + self.read_reply_bytes

    @property
    def tick_s(self) -> float:
        return self.total_bytes * BITS_PER_BYTE / self.baud_bps

    @property
    def max_rate_hz(self) -> float:
        return 1.0 / self.tick_s


def wire_budget(rig, baud_bps: int) -> WireBudget:
    """Count the bytes the SDK really sends and receives for one tick (goals at the rest pose),
    over an in-process virtual bus in virtual time; return delay 0 adds no idle time."""
    from animajaw.clock import VirtualClock
    from animajaw.control.runner import virtual_rig_bus
    from animajaw.hw.sdk import VirtualPortHandler
    from animajaw.hw.servobus import ServoBus
    from animajaw.kinematics.pose import JawPose

    clock = VirtualClock()
    vbus = virtual_rig_bus(rig, baud_bps=baud_bps)
    port = VirtualPortHandler(vbus, clock)
    profiles = {j.servo.servo_id: j.servo.profile for j in rig.joints}
    bus = ServoBus(port, int(rig.joints[0].servo.protocol), profiles, baud_bps=baud_bps)
    bus.open()
    try:
        w0 = port.bytes_written
        bus.write_goals(rig.goal_ticks(JawPose()))
        w1, r1 = port.bytes_written, port.bytes_read
        request = bus.request_state()
        states = bus.collect_state(request)
        w2, r2 = port.bytes_written, port.bytes_read
    finally:
        bus.close()
    if not all(s.fresh for s in states.values()) or request.method != bus.read_method:
        raise AnimajawError(f"wire budget: the group read of rig {rig.name} failed on the virtual bus")
    return WireBudget(baud_bps, w1 - w0, w2 - w1, r2 - r1, bus.read_method)


# -- the virtual bus in its own process ---------------------------------------------------------
class BusProcess:
    """``python -m animajaw virtual-bus`` in a child process; ``device`` is its pty."""

    def __init__(self, servos: list[str], baud_bps: int, *, wire_time: bool, log_path: Path):
        cmd = [sys.executable, "-m", "animajaw", "virtual-bus", "--baud", str(baud_bps)]
        for spec in servos:
            cmd += ["--servo", spec]
        if wire_time:
            cmd.append("--wire-time")
        self.log_path = log_path
        self._log = open(log_path, "w", encoding="utf-8")
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self._log, text=True)
        ready, _, _ = select.select([self.proc.stdout], [], [], SERVER_START_S)
        line = self.proc.stdout.readline().strip() if ready else ""
        if not line.startswith("/dev/"):
            self.close()
            raise AnimajawError(f"virtual bus did not start (first line {line!r}); see {log_path}")
        self.device = line

    def close(self) -> None:
        terminate(self.proc)
        self._log.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# -- one run of the loop ------------------------------------------------------------------------
@dataclass(frozen=True)
class LoopFigures:
    """What one run of the loop achieved (times in ms unless named otherwise)."""

    requested_hz: float
    achieved_hz: float
    ticks: int
    span_s: float
    jitter_median_ms: float
    jitter_p99_ms: float
    jitter_max_ms: float
    late_median_ms: float
    late_p99_ms: float
    late_max_ms: float
    busy_median_ms: float
    busy_p99_ms: float
    overruns: int
    skipped: int
    retries: int
    stale_reads: int
    fallback_reads: int
    exit_code: int
    message: str
    longest_gap_ms: float = math.nan  # longest time between two tick starts
    tracking_p99_ticks: float = math.nan  # |read-back - commanded| over all servos and ticks
    tracking_max_ticks: float = math.nan
    loop_cpu_ms: float = math.nan  # CPU time of the loop's process per tick
    bus_cpu_ms: float = math.nan  # CPU time of the virtual bus's process per tick
    machine: MachineStalls | None = None  # what an idle probe process saw during the run
    overruns_in_stalls: int = 0  # overruns whose tick overlapped one of the probe's stalls


def chewing(seconds: float):
    """A chewing trajectory exactly ``seconds`` long (habitual 1.4 Hz cycles, 200 Hz samples)."""
    from animajaw.motions.chewing import HABITUAL_RATE_HZ, chew
    from animajaw.motions.trajectory import Trajectory

    traj = chew(cycles=max(1, math.ceil(seconds * HABITUAL_RATE_HZ)))
    keep = traj.t_s <= traj.t_s[0] + seconds + 1e-9
    return Trajectory.from_values(traj.t_s[keep], traj.values[keep], {**traj.meta, "name": "chew"})


def _process_cpu_s(pid: int) -> float:
    """User + system CPU time of a process from /proc (Linux), NaN where unavailable."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return math.nan


class _CpuMarks:
    """CPU time of this process and of the bus process between the first tick and the latest
    sampled one. The bus process's time is read from /proc every ``every`` ticks only: a read
    is not free next to a tick's work, and the benchmark must not load the loop."""

    def __init__(self, bus_pid: int, every: int = 64):
        self.bus_pid = bus_pid
        self.every = every
        self.first = self.last = None
        self.ticks = 0
        self.last_tick = 0

    def mark(self) -> None:
        self.ticks += 1
        if self.first is not None and (self.ticks - 1) % self.every:
            return
        now = (time.process_time(), _process_cpu_s(self.bus_pid))
        if self.first is None:
            self.first = now
        self.last, self.last_tick = now, self.ticks

    def per_tick_ms(self) -> tuple[float, float]:
        n = self.last_tick - 1
        if self.first is None or n < 1:
            return math.nan, math.nan
        return ((self.last[0] - self.first[0]) / n * 1e3, (self.last[1] - self.first[1]) / n * 1e3)


def figures(telemetry, rate_hz: float, result, cpu_ms: tuple[float, float] = (math.nan, math.nan),
            machine: MachineStalls | None = None) -> LoopFigures:
    """The figures of a run from its telemetry (tick times) and its RunResult (counters); with
    ``machine``, how many of the overruns (ticks ending after the next deadline) overlapped a
    stall of the machine seen by the probe."""
    period = 1.0 / rate_hz
    ticks = telemetry.ticks
    k = np.array([t.k for t in ticks], dtype=np.int64)
    start = np.array([t.start_s for t in ticks])
    end = np.array([t.end_s for t in ticks])
    deadline = np.array([t.deadline_s for t in ticks])
    consecutive = np.diff(k) == 1  # intervals across skipped deadlines are not jitter
    jitter_ms = np.abs(np.diff(start)[consecutive] - period) * 1e3
    late_ms = (start - deadline) * 1e3
    busy_ms = (end - start) * 1e3
    span = float(start[-1] - start[0]) if len(start) > 1 else 0.0
    gaps_ms = np.diff(start) * 1e3
    errors = np.abs([v for t in ticks for v in t.err_ticks.values() if v is not None])
    stats = result.stats
    overran = end > deadline + period
    in_stalls = 0 if machine is None else sum(
        1 for d, e in zip(deadline[overran], end[overran]) if machine.overlapping(d, e))

    def q(a, p):
        return float(np.percentile(a, p)) if a.size else math.nan

    return LoopFigures(
        requested_hz=rate_hz, achieved_hz=(len(start) - 1) / span if span > 0 else math.nan,
        ticks=len(ticks), span_s=span,
        jitter_median_ms=q(jitter_ms, 50), jitter_p99_ms=q(jitter_ms, 99), jitter_max_ms=q(jitter_ms, 100),
        late_median_ms=q(late_ms, 50), late_p99_ms=q(late_ms, 99), late_max_ms=q(late_ms, 100),
        busy_median_ms=q(busy_ms, 50), busy_p99_ms=q(busy_ms, 99),
        overruns=int(stats.get("overruns", 0)), skipped=int(stats.get("skipped", 0)),
        retries=int(stats.get("retries", 0)), stale_reads=int(stats.get("stale_reads", 0)),
        fallback_reads=int(stats.get("fallback_reads", 0)),
        exit_code=result.exit_code, message=result.message, longest_gap_ms=q(gaps_ms, 100),
        tracking_p99_ticks=q(errors, 99), tracking_max_ticks=q(errors, 100),
        loop_cpu_ms=cpu_ms[0], bus_cpu_ms=cpu_ms[1], machine=machine, overruns_in_stalls=in_stalls)


class _Realtime:
    """SCHED_FIFO for this process (the loop) and the bus process while a run lasts; the
    previous policy of this process is restored afterwards. ``status`` says what was done."""

    def __init__(self, pids: list[int]):
        self.pids = pids
        self._saved = None
        self.status = ""

    def __enter__(self):
        try:
            self._saved = (os.sched_getscheduler(0), os.sched_getparam(0))
            for pid in self.pids:
                os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(RT_PRIORITY))
            self.status = f"SCHED_FIFO priority {RT_PRIORITY}"
        except (AttributeError, OSError) as exc:  # not Linux, or not permitted
            self.status = f"normal scheduling (real-time refused: {exc})"
            self.__exit__()
        return self

    def __exit__(self, *exc):
        if self._saved is not None:
            try:
                os.sched_setscheduler(0, *self._saved)
            except OSError:
                pass
            self._saved = None


def run_loop(rig, servos: list[str], *, baud_bps: int, rate_hz: float, seconds: float,
             wire_time: bool, latency_ms: float, workdir: Path, name: str,
             startup_latency_ms: float = STARTUP_LATENCY_MS, watchdog_ms: int,
             realtime: bool = False, say=None) -> LoopFigures:
    """Serve the servos on a pty in a child process and run the rig's loop on it.

    Start-up runs with the reply timeout of ``startup_latency_ms``; from the first tick on the
    port's latency is ``latency_ms`` (the first tick is not counted in the figures)."""
    from animajaw.control.runner import prepare, run_setup
    from animajaw.control.session import RunOptions
    from animajaw.control.telemetry import read_telemetry

    path = workdir / f"{name}.jsonl"
    with BusProcess(servos, baud_bps, wire_time=wire_time, log_path=workdir / f"{name}-bus.log") as server:
        setup = prepare(rig, port=server.device, baud_bps=baud_bps, latency_ms=startup_latency_ms,
                        telemetry_path=path, overwrite=True,
                        options=RunOptions(rate_hz=rate_hz, configure=True, watchdog_ms=watchdog_ms))
        port = setup.bus.port
        cpu = _CpuMarks(server.proc.pid)

        def on_tick(record):
            port.latency_ms = latency_ms
            cpu.mark()

        with StallProbe(workdir, name) as probe:
            if realtime:
                with _Realtime([0, server.proc.pid]) as rt:
                    if say is not None:
                        say(f"  ({name} run: loop and virtual bus under {rt.status})")
                    result = run_setup(setup, chewing(seconds), on_tick=on_tick)
            else:
                result = run_setup(setup, chewing(seconds), on_tick=on_tick)
    telemetry = read_telemetry(path)
    if len(telemetry.ticks) < 3:
        raise AnimajawError(f"bench loop ({name}): the loop ran {len(telemetry.ticks)} ticks: "
                            f"{result.message}; telemetry: {path}")
    telemetry.ticks = telemetry.ticks[1:]  # the first tick ran with the start-up timeout
    return figures(telemetry, rate_hz, result, cpu.per_tick_ms(), probe.result)
