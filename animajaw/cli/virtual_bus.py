"""``animajaw virtual-bus``: emulated Dynamixel servos on a pseudo-terminal (and TCP)."""

from __future__ import annotations

import argparse
import json
import signal
import sys

from animajaw.checks import Range
from animajaw.cli.args import baud, integer, servo_spec
from animajaw.errors import AnimajawError, OptionError

TCP_PORT = Range(0, 65535, integer=True)


class ServoSpecError(AnimajawError, ValueError):
    pass


def register(sub) -> None:
    p = sub.add_parser(
        "virtual-bus",
        help="serve emulated Dynamixel servos on a pseudo-terminal",
        description="Emulate Dynamixel servos byte for byte on a pseudo-terminal, so any program "
        "that opens a serial port (dynamixel-sdk, Dynamixel Wizard under wine, your own code) can "
        "talk to them. Prints the device path and serves until SIGINT or SIGTERM; then, with "
        "--faults, says how many faults of each kind it injected.",
    )
    p.add_argument("--servo", action="append", type=servo_spec, required=True, metavar="ID:MODEL",
                   help="a servo to emulate (repeatable); MODEL is a profile key, see animajaw profiles")
    p.add_argument("--baud", type=baud, default=57600, help="baud rate the servos listen at (default 57600)")
    p.add_argument("--protocol", type=int, choices=(1, 2), default=None,
                   help="protocol of the bus (default: the servos' own)")
    p.add_argument("--link", metavar="PATH", help="also make PATH a symlink to the device (never "
                   "over an existing file; removed when the bus stops)")
    p.add_argument("--wire-time", action="store_true",
                   help="emulate the time bytes take on the wire at the baud rate")
    p.add_argument("--tcp", type=integer(TCP_PORT), metavar="PORT",
                   help="also serve on 127.0.0.1:PORT for socket:// clients (0 = any free port)")
    p.add_argument("--faults", metavar="SPEC", default="",
                   help="inject faults, e.g. drop=0.02,corrupt=0.01,lose=2@5s (see the README)")
    p.add_argument("--fault-log", metavar="FILE",
                   help="with --faults: write each injected fault to FILE as it happens (JSON Lines)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --fault-log file")
    p.set_defaults(func=run)


def run(args) -> int:
    from animajaw.emulator import build_bus, parse_fault_spec
    from animajaw.hw.pty_server import BusServer
    from animajaw.outputs import check_link, check_output, write_error

    if args.fault_log and not args.faults:
        raise OptionError("--fault-log", args.fault_log, "--faults as well (the faults to log)")
    if args.link:
        check_link(args.link)
    if args.fault_log:
        check_output(args.fault_log, key="--fault-log", inputs=[args.link], overwrite=args.overwrite)
    from animajaw.profiles import get_profile

    ids = [sid for sid, _ in args.servo]
    if len(set(ids)) != len(ids):
        raise OptionError("--servo", [f"{i}:{m}" for i, m in args.servo], "each ID once on a bus")
    profiles = {sid: get_profile(model) for sid, model in args.servo}
    protocols = {p.protocol for p in profiles.values()}
    if args.protocol is None and len(protocols) > 1:
        raise OptionError("--servo", [f"{i}:{m}" for i, m in args.servo],
                          "servos of one protocol (or --protocol to choose the bus's)")
    for sid, profile in profiles.items():
        if args.baud not in profile.baud_rates.values():
            raise OptionError("--baud", args.baud, f"a rate servo {sid} ({profile.key}) can be set to: "
                              + ", ".join(map(str, sorted(profile.baud_rates.values()))))
    faults = parse_fault_spec(args.faults)
    try:
        bus = build_bus(args.servo, baud_bps=args.baud, protocol=args.protocol,
                        wire_time=args.wire_time, faults=faults)
    except AnimajawError:
        raise
    except (KeyError, ValueError) as exc:  # a baud the model lacks, duplicate IDs, mixed protocols
        raise ServoSpecError(str(exc).strip("'\"")) from None
    server = BusServer(bus, link=args.link, tcp_port=args.tcp)
    try:
        device = server.open()
    except OSError as exc:  # e.g. --link in a missing folder, --tcp port taken or privileged
        server.close()
        raise ServoSpecError(f"cannot serve the bus (--link {args.link}, --tcp {args.tcp}): {exc}") from None
    except BaseException:
        server.close()
        raise
    try:
        log = open(args.fault_log, "w", encoding="utf-8") if args.fault_log else None
    except OSError as exc:  # checked above; this is a race with another program
        server.close()
        raise write_error(args.fault_log, "--fault-log", exc) from None

    def write(event) -> None:
        log.write(json.dumps(event.to_json()) + "\n")
        log.flush()

    if log is not None:
        for event in faults.events:  # those of the spec itself (mute)
            write(event)
        faults.listeners.append(write)
    faults.keep_events, faults.events = False, []  # a long-running server keeps counts only
    stop = lambda *_: server.stop()  # noqa: E731
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    servos = ", ".join(f"{s.id}:{s.profile.key}" for s in bus.servos)
    print(device, flush=True)
    extra = f", link {args.link}" if args.link else ""
    extra += f", tcp socket://127.0.0.1:{server.tcp_port}" if args.tcp is not None else ""
    extra += f", faults {args.faults}" if args.faults else ""
    print(f"serving {servos} at {args.baud} bps, Protocol {bus.protocol}{extra}; Ctrl-C to stop",
          file=sys.stderr, flush=True)
    try:
        server.serve_forever()
    finally:
        server.close()
        if log is not None:
            log.close()
    if args.faults:
        where = f"; each one in {args.fault_log}" if args.fault_log else ""
        print(f"faults injected: {faults.summary()}{where}", file=sys.stderr)
    print("virtual bus stopped", file=sys.stderr)
    return 0
