"""A probe of the machine's own scheduling stalls, run beside a benchmark in its own process.

``python -m animajaw.control.stallprobe OUT [THRESHOLD_MS [CPU]]`` sleeps 1 ms at a time and
records every wake-up that came more than THRESHOLD_MS (default 3) after the previous one: the
process was kept off the CPU (by the kernel, other programs or the virtual machine's host)
although it asked for almost no work. With CPU it runs on that core alone, so one probe per
core sees a stall of either (one probe catches only the stalls of the core it happens to be on). On SIGTERM it writes ``{"wakeups": n, "stalls": [[from_s, to_s], ...]}``
to OUT (``time.monotonic`` seconds, the clock of the control loop) and exits. A stall the
probe sees while the control loop overran is the machine's, not the loop's.

The parent side: :class:`StallProbe` runs one probe per core beside a benchmark run and
gathers what they saw into :class:`MachineStalls`.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from animajaw.errors import AnimajawError

SLEEP_S = 1e-3
START_S = 30.0  # how long a probe may take to start (a busy machine imports slowly)


def probe(out_path: str, threshold_s: float) -> None:
    stalls: list[list[float]] = []
    running = [True]

    def stop(signum, frame):
        running[0] = False

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    sys.stdout.write("ready\n")  # the parent waits for this line
    sys.stdout.flush()
    wakeups = 0
    prev = time.monotonic()
    while running[0]:
        time.sleep(SLEEP_S)
        now = time.monotonic()
        if now - prev > threshold_s:
            stalls.append([prev, now])
        prev = now
        wakeups += 1
    with open(out_path, "w", encoding="utf-8") as f:
        json.dump({"wakeups": wakeups, "threshold_s": threshold_s, "stalls": stalls}, f)


def terminate(proc: subprocess.Popen) -> None:
    """SIGTERM (the child's own clean exit), SIGKILL after 5 s; its stdout pipe closed."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    proc.stdout.close()


@dataclass(frozen=True)
class MachineStalls:
    """The stalls an idle process sleeping 1 ms at a time saw (``stallprobe``): the machine's own
    delays, which no program running on it can ride through at a period shorter than them."""

    wakeups: int
    threshold_ms: float
    stalls_s: tuple  # ((from_s, to_s), ...) in time.monotonic seconds

    @property
    def count(self) -> int:
        return len(self.stalls_s)

    @property
    def longest_ms(self) -> float:
        return max(((b - a) * 1e3 for a, b in self.stalls_s), default=0.0)

    def longer_than(self, ms: float) -> int:
        return sum(1 for a, b in self.stalls_s if (b - a) * 1e3 > ms)

    def overlapping(self, start_s: float, end_s: float) -> bool:
        return any(a < end_s and b > start_s for a, b in self.stalls_s)


class StallProbe:
    """``python -m animajaw.control.stallprobe`` in one child process per core (each pinned to
    its core) while a run lasts; ``result`` merges what they saw."""

    def __init__(self, workdir: Path, name: str, threshold_ms: float = 3.0):
        self.threshold_ms = threshold_ms
        self.result: MachineStalls | None = None
        cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else [None]
        self.outs = [workdir / f"{name}-stalls{'' if cpu is None else f'-cpu{cpu}'}.json" for cpu in cpus]
        self.procs = []
        for cpu, out in zip(cpus, self.outs):
            cmd = [sys.executable, "-m", "animajaw.control.stallprobe", str(out), str(threshold_ms)]
            self.procs.append(subprocess.Popen(cmd + ([] if cpu is None else [str(cpu)]),
                                               stdout=subprocess.PIPE, text=True))
        for proc in self.procs:
            ready, _, _ = select.select([proc.stdout], [], [], START_S)
            if not ready or proc.stdout.readline().strip() != "ready":
                self.__exit__()
                raise AnimajawError("the machine-stall probe did not start")

    @property
    def proc(self) -> subprocess.Popen:
        return self.procs[0]

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for proc in self.procs:
            terminate(proc)
        try:
            wakeups, stalls = 0, []
            for out in self.outs:
                data = json.loads(out.read_text())
                wakeups += int(data["wakeups"])
                stalls += [(float(a), float(b)) for a, b in data["stalls"]]
            self.result = MachineStalls(wakeups, self.threshold_ms, tuple(sorted(stalls)))
        except (OSError, ValueError, KeyError, TypeError):
            self.result = None  # the figures then say the probe gave nothing


if __name__ == "__main__":
    if len(sys.argv) > 3 and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {int(sys.argv[3])})
    probe(sys.argv[1], float(sys.argv[2]) / 1e3 if len(sys.argv) > 2 else 3e-3)
