"""``animajaw bench loop``: the command and its report; the measurements are in
:mod:`animajaw.control.bench` (its docstring says what is measured and how)."""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from pathlib import Path

from animajaw.argtypes import baud, integer, number, servo_list
from animajaw.checks import LATENCY_MS, MAX_DURATION_S, RATE_HZ, WATCHDOG_MS, Range
from animajaw.control.bench import (BITS_PER_BYTE, DEFAULT_SERVOS, QUICK_SECONDS, QUICK_WIRE_SECONDS,
                                    RT_PRIORITY, STARTUP_LATENCY_MS, TARGET_P99_MS, TARGET_RATE_HZ, TARGET_SECONDS,
                                    TARGET_WIRE_FRACTION, LoopFigures, run_loop, wire_budget)
from animajaw.control.session import DEFAULT_WATCHDOG_MS
from animajaw.errors import AnimajawError
from animajaw.hw.sdk import DEFAULT_BAUD_BPS

HELP = "measure the control loop on a pty: rate, jitter, overruns, the wire limit"
DESCRIPTION = ("Runs the real control loop with the real dynamixel-sdk against a virtual bus served "
               "on a pseudo-terminal by a separate process (4 servos by default), and prints the "
               "rate held, the period jitter, overruns and skipped ticks, retried and stale reads, "
               "the bus's wire limit and the share of it the loop reaches, beside the machine's own "
               "stalls seen by idle probe processes. The defaults take about 75 seconds; --quick "
               "takes a few. Benchmarks print figures; they assert nothing.")


def _servos(text: str) -> str:
    servo_list(text)  # checked: IDs 0-252, known models
    return text


def add_arguments(p) -> None:
    seconds = number(Range(0.0, MAX_DURATION_S, "s", lo_open=True))
    p.add_argument("--rate", type=number(RATE_HZ), default=TARGET_RATE_HZ, metavar="HZ",
                   help="control rate to hold (default 200)")
    p.add_argument("--seconds", type=seconds, default=TARGET_SECONDS,
                   help="length of the rate run (default 60)")
    p.add_argument("--baud", type=baud, default=DEFAULT_BAUD_BPS, help=f"bus baud rate (default {DEFAULT_BAUD_BPS})")
    p.add_argument("--servos", type=_servos, default=DEFAULT_SERVOS, metavar="ID:MODEL,...",
                   help=f"servos of the virtual bus; they must match --rig (default {DEFAULT_SERVOS})")
    p.add_argument("--rig", default="bench-4servo", help="rig file or name (default bench-4servo)")
    p.add_argument("--wire-seconds", type=seconds, default=10.0,
                   help="length of the wire-limit run (default 10)")
    p.add_argument("--wire-factor", type=number(Range(0.0, 10.0, lo_open=True)), default=2.0,
                   help="the wire-limit run asks for this multiple of the wire-limited rate (default 2)")
    p.add_argument("--latency-ms", type=number(LATENCY_MS), default=1.0,
                   help="adapter latency for the SDK's reply timeout in the loop (a pty has none; default 1)")
    p.add_argument("--startup-latency-ms", type=number(LATENCY_MS), default=STARTUP_LATENCY_MS,
                   help="the same during start-up (ping, EEPROM, arming), which a virtual bus on a "
                   f"busy machine may answer slowly; not part of the figures (default {STARTUP_LATENCY_MS:g})")
    p.add_argument("--watchdog-ms", type=integer(WATCHDOG_MS), default=DEFAULT_WATCHDOG_MS,
                   help=f"bus watchdog armed for the runs, as animajaw run does (default {DEFAULT_WATCHDOG_MS}; 0 = off)")
    p.add_argument("--telemetry-dir", type=Path, default=None,
                   help="keep the runs' telemetry here (default: a temporary directory, removed)")
    p.add_argument("--realtime", action="store_true",
                   help="run the loop and the virtual bus under the real-time scheduler (SCHED_FIFO, "
                   f"priority {RT_PRIORITY}; needs root or CAP_SYS_NICE), as a controller in front of an "
                   "audience would: other programs on the machine can then no longer delay a tick")
    p.add_argument("--quick", action="store_true",
                   help=f"a few seconds per run ({QUICK_SECONDS:g} s + {QUICK_WIRE_SECONDS:g} s), for smoke tests")


# -- the command --------------------------------------------------------------------------------
def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def _ms3(a: float, b: float, c: float) -> str:
    if math.isnan(a):
        return "n/a (no two consecutive ticks: every tick overran)"
    return f"{a:.3f} / {b:.3f} / {c:.3f} ms"


def _print_loop(say, title: str, f: LoopFigures, watchdog_ms: int) -> None:
    say(f"\n{title}")
    rows = [
        ("requested rate", f"{f.requested_hz:.1f} Hz"),
        ("achieved rate", f"{f.achieved_hz:.2f} Hz ({f.ticks} ticks over {f.span_s:.2f} s)"),
        ("period jitter median / p99 / max", _ms3(f.jitter_median_ms, f.jitter_p99_ms, f.jitter_max_ms)),
        ("start after deadline median / p99 / max", f"{f.late_median_ms:.3f} / {f.late_p99_ms:.3f} / "
                                                    f"{f.late_max_ms:.3f} ms"),
        ("tick work (start to end) median / p99", f"{f.busy_median_ms:.3f} / {f.busy_p99_ms:.3f} ms"),
        ("longest gap between tick starts", f"{f.longest_gap_ms:.3f} ms" + (
            f" (over the {watchdog_ms} ms bus watchdog: the servos may have stopped)"
            if f.longest_gap_ms > watchdog_ms else "")),
        ("tracking error p99 / max", f"{f.tracking_p99_ticks:.0f} / {f.tracking_max_ticks:.0f} ticks"),
        ("CPU per tick: loop process / bus process", f"{f.loop_cpu_ms:.3f} / {f.bus_cpu_ms:.3f} ms"),
        ("overruns / skipped ticks", f"{f.overruns} / {f.skipped}"),
        ("machine stalls seen by idle probes", _machine(f)),
        ("reads retried / stale / fallen back", f"{f.retries} / {f.stale_reads} / {f.fallback_reads}"),
        ("run ended", f"exit {f.exit_code}: {f.message}"),
    ]
    for label, value in rows:
        say(f"  {label:<42} {value}")


def _machine(f: LoopFigures) -> str:
    m = f.machine
    if m is None:
        return "n/a (the probe gave no result)"
    period_ms = 1e3 / f.requested_hz
    return (f"{m.count} over {m.threshold_ms:g} ms ({m.longer_than(period_ms)} over the {period_ms:.2f} ms "
            f"period), longest {m.longest_ms:.1f} ms; {f.overruns_in_stalls} of the {f.overruns} overruns "
            "during one")


def run(args, say) -> int:
    """Run the benchmark; ``say(line)`` prints the report (the CLI passes ``print``)."""
    from animajaw.kinematics.rigfile import load_rig

    seconds = QUICK_SECONDS if args.quick else args.seconds
    wire_seconds = QUICK_WIRE_SECONDS if args.quick else args.wire_seconds
    servos = [s.strip() for s in args.servos.split(",") if s.strip()]
    rig = load_rig(args.rig)
    rig_servos = sorted(j.servo.servo_id for j in rig.joints)
    bus_servos = sorted(int(s.partition(":")[0]) for s in servos if s.partition(":")[0].isdigit())
    if bus_servos != rig_servos:
        raise AnimajawError(f"--servos {args.servos}: IDs {bus_servos}, rig {rig.name} has servos {rig_servos}")
    if args.telemetry_dir:
        from animajaw.outputs import check_output

        check_output(args.telemetry_dir, key="--telemetry-dir", folder=True)
    workdir = Path(args.telemetry_dir) if args.telemetry_dir else Path(tempfile.mkdtemp(prefix="animajaw-bench-"))
    workdir.mkdir(parents=True, exist_ok=True)
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    say(f"animajaw bench loop: rig {rig.name}, servos {', '.join(servos)}, {args.baud} bps, "
          f"virtual bus on a pty in a separate process, real dynamixel-sdk, latency {args.latency_ms:g} ms")
    say(f"machine: {os.cpu_count()} CPUs, load average {load} (other processes share the cores)")
    try:
        budget = wire_budget(rig, args.baud)
        hold = run_loop(rig, servos, baud_bps=args.baud, rate_hz=args.rate, seconds=seconds,
                        wire_time=True, latency_ms=args.latency_ms, workdir=workdir, name="hold",
                        startup_latency_ms=args.startup_latency_ms, watchdog_ms=args.watchdog_ms,
                        realtime=args.realtime, say=say)
        _print_loop(say, f"1. holding {args.rate:g} Hz for {seconds:g} s (wire-time emulation on)", hold,
                    args.watchdog_ms)
        say(f"\n2. wire limit at {args.baud} bps ({budget.read_method} read, return delay 0)")
        say(f"  {'bytes per tick':<42} {budget.total_bytes} = Sync Write {budget.sync_write_bytes} "
              f"+ read request {budget.read_request_bytes} + reply {budget.read_reply_bytes}")
        say(f"  {'wire time per tick':<42} {budget.tick_s * 1e3:.3f} ms ({BITS_PER_BYTE} bits per byte)")
        say(f"  {'wire-limited rate':<42} {budget.max_rate_hz:.1f} Hz")
        asked = args.wire_factor * budget.max_rate_hz
        wire = run_loop(rig, servos, baud_bps=args.baud, rate_hz=asked, seconds=wire_seconds,
                        wire_time=True, latency_ms=args.latency_ms, workdir=workdir, name="wire",
                        startup_latency_ms=args.startup_latency_ms, watchdog_ms=args.watchdog_ms,
                        realtime=args.realtime, say=say)
        _print_loop(say, f"  the loop asked for {asked:.1f} Hz ({args.wire_factor:g} x the wire limit) "
                    f"for {wire_seconds:g} s, wire-time emulation on", wire, args.watchdog_ms)
        fraction = wire.achieved_hz / budget.max_rate_hz
        say(f"  {'achieved fraction of the wire limit':<42} {fraction * 100:.1f} %")
    finally:
        if args.telemetry_dir is None:
            shutil.rmtree(workdir, ignore_errors=True)
    held = (hold.overruns == 0 and hold.skipped == 0 and hold.exit_code == 0
            and hold.achieved_hz >= 0.999 * args.rate and hold.span_s >= 0.99 * seconds)
    say("\ntargets (information; the benchmark does not assert):")
    checks = [
        (f"{TARGET_RATE_HZ:g} Hz held for {TARGET_SECONDS:g} s, no overrun",
         held and args.rate >= TARGET_RATE_HZ and seconds >= TARGET_SECONDS,
         f"{hold.achieved_hz:.2f} Hz over {hold.span_s:.1f} s, {hold.overruns} overruns, exit {hold.exit_code}"),
        (f"p99 period jitter < {TARGET_P99_MS:g} ms", hold.jitter_p99_ms < TARGET_P99_MS,
         f"{hold.jitter_p99_ms:.3f} ms"),
        (f">= {TARGET_WIRE_FRACTION * 100:g} % of the wire limit at 1 Mbps",
         fraction >= TARGET_WIRE_FRACTION and args.baud == 1_000_000, f"{fraction * 100:.1f} % at {args.baud} bps"),
    ]
    for label, ok, value in checks:
        say(f"  {_verdict(ok)}  {label:<44} ({value})")
    if args.telemetry_dir is not None:
        say(f"telemetry: {workdir / 'hold.jsonl'}, {workdir / 'wire.jsonl'}")
    return 0
