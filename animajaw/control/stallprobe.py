"""A probe of the machine's own scheduling stalls, run beside a benchmark in its own process.

``python -m animajaw.control.stallprobe OUT [THRESHOLD_MS [CPU]]`` sleeps 1 ms at a time and
records every wake-up that came more than THRESHOLD_MS (default 3) after the previous one: the
process was kept off the CPU (by the kernel, other programs or the virtual machine's host)
although it asked for almost no work. With CPU it runs on that core alone, so one probe per
core sees a stall of either (one probe catches only the stalls of the core it happens to be on). On SIGTERM it writes ``{"wakeups": n, "stalls": [[from_s, to_s], ...]}``
to OUT (``time.monotonic`` seconds, the clock of the control loop) and exits. A stall the
probe sees while the control loop overran is the machine's, not the loop's.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time

SLEEP_S = 1e-3


def probe(out_path: str, threshold_s: float) -> None:
    stalls: list[list[float]] = []
    running = [True]

    def stop(signum, frame):
        running[0] = False

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    print("ready", flush=True)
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


if __name__ == "__main__":
    if len(sys.argv) > 3 and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {int(sys.argv[3])})
    probe(sys.argv[1], float(sys.argv[2]) / 1e3 if len(sys.argv) > 2 else 3e-3)
