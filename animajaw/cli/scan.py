"""``animajaw scan``: find the servos on a port (every ID, the baud rates and protocols asked)."""

from __future__ import annotations

import argparse
import sys

from animajaw.checks import LATENCY_MS
from animajaw.cli.args import baud, number
from animajaw.errors import OptionError
from animajaw.hw.ports import latency_default_words


def _ids(text: str):
    from animajaw.hw.scan import parse_ids

    try:
        return parse_ids(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"= {text!r}: expected IDs 0-252 such as 1-6,10 ({exc})") from None


def register(sub) -> None:
    p = sub.add_parser(
        "scan", help="find the servos on a port (IDs, baud rates, protocols, models)",
        description="Ping every ID at each baud rate and protocol asked for and list the servos "
        "that answer: ID, baud, protocol, model number, firmware and the matching firmware "
        "profile. Protocol 2.0 uses one broadcast ping per baud (add --thorough for unicast "
        "pings of the IDs it missed); Protocol 1.0 has no broadcast, so it pings each ID, by "
        "default at 1000000 bps only (the factory default of AX and MX servos; --sweep, --baud "
        "or --all-bauds for more): the defaults take a few seconds. Warns when the USB serial "
        "latency timer of the port is above 1 ms.")
    p.add_argument("--port", required=True, help="serial port (e.g. /dev/ttyUSB0, /dev/serial/by-id/..., "
                   "socket://host:port)")
    p.add_argument("--baud", type=baud, action="append", metavar="B",
                   help="a baud rate to try (repeatable; default: 57600 1000000 115200 2000000 "
                   "3000000 4000000 9600)")
    p.add_argument("--all-bauds", action="store_true", help="try every baud rate the SDK accepts")
    p.add_argument("--protocol", type=int, choices=(1, 2), action="append",
                   help="protocol to try (repeatable; default both, 2.0 first)")
    p.add_argument("--ids", type=_ids, default=None, metavar="RANGE",
                   help="IDs to look for, e.g. 0-252 (default) or 1-6,10")
    p.add_argument("--thorough", action="store_true",
                   help="Protocol 2.0: also ping each ID the broadcast ping missed")
    p.add_argument("--sweep", action="store_true",
                   help="Protocol 1.0: ping every ID at every baud rate asked, not only at 1000000 "
                   "(about 2.5 s per baud rate on a pty, 9 s with a 16 ms adapter)")
    p.add_argument("--latency-ms", type=number(LATENCY_MS), default=None,
                   help="reply latency of the adapter for ping timeouts "
                   f"(default: {latency_default_words()})")
    p.add_argument("--sysfs-root", default="/sys", help=argparse.SUPPRESS)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from tqdm import tqdm

    from animajaw.hw import scan as scanning
    from animajaw.hw.sdk import make_port

    from animajaw.hw.ports import check_port

    if args.baud and args.all_bauds:
        raise OptionError("--baud", args.baud, "--baud or --all-bauds, not both")
    bauds = tuple(scanning.ALL_BAUD_RATES if args.all_bauds else (args.baud or scanning.COMMON_BAUD_RATES))
    protocols = tuple(dict.fromkeys(args.protocol or (2, 1)))
    # Protocol 1.0 costs a ping per ID and baud: by default only at its factory default baud
    p1_bauds = None if (args.sweep or args.baud or args.all_bauds) else scanning.PROTOCOL1_DEFAULT_BAUDS
    ids = args.ids if args.ids is not None else tuple(range(scanning.MAX_ID + 1))

    timer = scanning.usb_serial_latency(args.port, args.sysfs_root)
    if timer is not None:
        print(f"USB serial latency timer: {timer.latency_ms} ms ({timer.path})")
    else:
        print("USB serial latency timer: n/a (not a USB serial adapter, or unreadable)")
    warning = scanning.latency_warning(timer)
    if warning:
        print(f"warning: {warning}", file=sys.stderr)
    check_port(args.port)  # after the latency timer's warning: that is the fix for a slow one
    latency_ms = scanning.choose_latency_ms(args.port, timer, args.latency_ms)
    id_text = f"{ids[0]}-{ids[-1]}" if ids == tuple(range(ids[0], ids[-1] + 1)) else ",".join(map(str, ids))
    p1_text = (f" (Protocol 1.0 at {', '.join(map(str, p1_bauds))} bps only; --sweep for every baud)"
               if p1_bauds is not None and 1 in protocols else "")
    print(f"scanning {args.port}: {len(bauds)} baud rate(s) x Protocol "
          f"{', '.join(f'{p}.0' for p in protocols)}, IDs {id_text}{p1_text}")

    bar = tqdm(total=scanning.planned_steps(bauds, protocols, ids, args.thorough, p1_bauds), unit="ping",
               file=sys.stderr, disable=args.no_progress, leave=False)

    def progress(steps, what):
        bar.set_description(what, refresh=False)
        bar.update(steps)

    def found(servo):
        bar.write(f"  found ID {servo.servo_id} at {servo.baud_bps} bps, Protocol {servo.protocol}.0",
                  file=sys.stderr)

    try:
        result = scanning.scan(lambda: make_port(args.port, latency_ms=latency_ms), bauds=bauds,
                               protocols=protocols, ids=ids, thorough=args.thorough,
                               progress=progress, on_found=found, protocol1_bauds=p1_bauds)
    finally:
        bar.close()
    if result.servos:
        print(f"{'ID':>4}  {'baud':>8}  protocol  {'model':>5}  firmware  profile")
        for s in result.servos:
            fw = "?" if s.firmware_version is None else str(s.firmware_version)
            notes = [s.note] if s.note else []
            if s.error:
                notes.append(f"status error 0x{s.error:02X}")
            extra = f"  ({'; '.join(notes)})" if notes else ""
            print(f"{s.servo_id:>4}  {s.baud_bps:>8}  {s.protocol}.0       {s.model_number:>5}  "
                  f"{fw:>8}  {s.profile_label}{extra}")
    for c in result.corrupt:
        print(f"note: ID {c.servo_id} at {c.baud_bps} bps, Protocol {c.protocol}.0 answered with a corrupt packet "
              "(two servos with one ID? another device? noise?)")
    if not result.servos:
        print(f"no servo answered on {args.port}; check power, wiring, the port, and try "
              "--all-bauds or --thorough", file=sys.stderr)
        return 1
    print(f"found {len(result.servos)} servo(s)")
    return 0
