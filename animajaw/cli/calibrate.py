"""``animajaw calibrate``: torque off, move each joint by hand to its zero and limits, and write
the zero offsets, directions and limits back to the rig file (a backup of the old one kept).
``--response``: drive each axis of the rig through a short step and chirp instead, and write
each joint's response lead (as ``animajaw tune`` does from a run)."""

from __future__ import annotations

import select
import sys

from animajaw.checks import LATENCY_MS, RATE_HZ, did_you_mean
from animajaw.cli.args import baud, limits, number
from animajaw.errors import AnimajawError, OptionError
from animajaw.control.loop import DEFAULT_RATE_HZ
from animajaw.hw.ports import latency_default_words
from animajaw.hw.sdk import DEFAULT_BAUD_BPS

#: The help's example, for the shipped hinge-xm430 rig (tests run it as written).
EXAMPLE = "--rig hinge-xm430 --readings jaw_hinge=1536,2286,1502 --out my-rig.toml"


def register(sub) -> None:
    p = sub.add_parser(
        "calibrate", help="read each joint's zero and limits by hand and write them to the rig file",
        description="Turns the rig's servos' torque off; for each joint you move it by hand to its "
        "zero (rest) position, then its lower and its upper limit (the two sides of limits_deg in "
        "the rig file), pressing Enter at each. The zero offset, direction and limits are written "
        "back to the rig file (comments kept; the old file copied to FILE.<time>.bak) once the "
        "result loads as a valid rig. Without a rig at hand: animajaw calibrate " + EXAMPLE
        + " writes a calibrated copy of hinge-xm430 from those three readings.")
    p.add_argument("--rig", required=True, help="rig file (or name in sim/rigs, with --out)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--port", help="serial port of the rig (e.g. /dev/ttyUSB0)")
    where.add_argument("--virtual", action="store_true",
                       help="emulated servos whose shafts are set to the --readings (a demo / test)")
    p.add_argument("--baud", type=baud, default=DEFAULT_BAUD_BPS, help=f"baud rate (default {DEFAULT_BAUD_BPS})")
    p.add_argument("--joint", action="append", metavar="NAME", help="calibrate only this joint (repeatable)")
    p.add_argument("--readings", "--non-interactive", dest="readings", action="append",
                   metavar="VALUES", help="readings instead of asking: JOINT=ZERO,LOWER,UPPER in ticks "
                   "(e.g. jaw_hinge=1536,2286,1502; repeatable or ';'-separated) or a JSON file "
                   '{"JOINT": [zero, lower, upper]}; without --port/--virtual no servo is touched')
    p.add_argument("--out", metavar="FILE", help="write the calibrated rig here instead of in place")
    p.add_argument("--latency-ms", type=number(LATENCY_MS), default=None,
                   help="reply latency of the port's adapter, for reply timeouts "
                   f"(default: {latency_default_words()})")
    p.add_argument("--response", action="store_true",
                   help="measure each joint's response instead: a short step and chirp on each axis "
                   "(torque on, through the safety envelope; with --virtual in virtual time), then "
                   "its lead written to the rig file as animajaw tune does")
    p.add_argument("--rate", type=number(RATE_HZ), default=DEFAULT_RATE_HZ, metavar="HZ",
                   help=f"with --response: control rate (default {DEFAULT_RATE_HZ:g}, {limits(RATE_HZ)})")
    p.add_argument("--configure", action="store_true",
                   help="with --response: write the EEPROM settings the rig needs (torque off) instead of "
                   "refusing")
    p.add_argument("--telemetry", metavar="FILE",
                   help="with --response: the excitation run's telemetry (default "
                   "animajaw-response-<time>.jsonl)")
    p.set_defaults(func=run)


class TerminalPrompter:
    """Shows the prompt and the live position until Enter is pressed on stdin."""

    def __init__(self, stream=sys.stdin, refresh_s: float = 0.1):
        self.stream, self.refresh_s = stream, refresh_s

    def wait(self, prompt, live):
        print(prompt, flush=True)
        while True:
            sys.stdout.write("\r  " + live().ljust(70))
            sys.stdout.flush()
            ready, _, _ = select.select([self.stream], [], [], self.refresh_s)
            if ready:
                if not self.stream.readline():
                    print()
                    raise AnimajawError("stdin closed before the reading was confirmed "
                                        "(use --readings for a non-interactive calibration)")
                sys.stdout.write("\r  " + live().ljust(70) + "\n")
                return


def run_response(args) -> int:
    """--response: the excitation run, then the fit written into the rig file."""
    from pathlib import Path

    from animajaw.cli import run as run_cmd
    from animajaw.cli.tune import apply, check_joints
    from animajaw.control.calibrate import rig_target
    from animajaw.control.response import read_for_tune, response_motion
    from animajaw.control.runner import default_telemetry_path, prepare
    from animajaw.control.session import RunOptions
    from animajaw.kinematics.rigfile import load_rig
    from animajaw.outputs import check_output

    if args.readings:
        raise OptionError("--readings", args.readings, "no readings with --response (it moves the joints itself)")
    if not (args.port or args.virtual):
        raise OptionError("--response", True, "--port PORT (the rig) or --virtual as well")
    rig = load_rig(args.rig)
    check_joints(rig, args.joint)
    _, target = rig_target(rig, args.out, "tuned")
    telemetry = check_output(args.telemetry or default_telemetry_path("animajaw-response"), key="--telemetry",
                             overwrite=False, inputs=[Path(rig.path)])
    if args.out:
        check_output(target, inputs=[Path(rig.path), telemetry])
    else:
        check_output(target, key="--rig", inputs=[telemetry])
    if args.port:
        from animajaw.hw.ports import check_port

        check_port(args.port)
        args.latency_ms = run_cmd.port_latency(args.port, args.latency_ms, "animajaw calibrate")
    motion = response_motion(rig)
    setup = prepare(rig, port=args.port, baud_bps=args.baud, virtual=args.virtual, virtual_time=args.virtual,
                    telemetry_path=telemetry, sync_telemetry=not args.virtual, latency_ms=args.latency_ms,
                    options=RunOptions(rate_hz=args.rate, configure=args.configure))
    print(f"response of rig {rig.name}: a step and a chirp on each axis it moves, "
          f"{motion.duration_s:.1f} s at {args.rate:g} Hz" + (" (virtual time)" if args.virtual else ""))
    result = run_cmd.execute(setup, motion)
    if result.exit_code != 0:
        return run_cmd.report(setup, result)
    where = f"virtual {rig.name}" if args.virtual else args.port
    return apply(rig, read_for_tune(telemetry), args.joint, args.out,
                 f"animajaw calibrate --response on {where}, telemetry {telemetry.name}")


def run(args) -> int:
    if args.response:
        return run_response(args)
    from animajaw.clock import VirtualClock
    from animajaw.control import calibrate as cal
    from animajaw.control.runner import virtual_rig_bus
    from animajaw.hw.sdk import VirtualPortHandler, make_port
    from animajaw.hw.servobus import ServoBus
    from animajaw.kinematics.rigfile import load_rig

    from pathlib import Path

    from animajaw.kinematics.rigfile import rig_path
    from animajaw.outputs import check_output

    rig = load_rig(args.rig)
    if args.port:
        from animajaw.hw.ports import check_port

        check_port(args.port)
        from animajaw.cli.run import port_latency

        args.latency_ms = port_latency(args.port, args.latency_ms, "animajaw calibrate")
    json_readings = [r for r in args.readings or [] if "=" not in r and Path(r).exists()]
    if args.out:  # writing in place is the point of calibrate (a backup is kept); a copy is new
        check_output(args.out, inputs=json_readings)
    else:
        check_output(rig_path(args.rig), key="--rig")
    readings = cal.parse_readings(args.readings, rig) if args.readings else None
    names = list(dict.fromkeys(args.joint or (list(readings) if readings else rig.joint_names)))
    unknown = [n for n in names if n not in rig.joint_names]
    if unknown:
        raise OptionError("--joint", unknown[0], f"a joint of rig {rig.name}: "
                          f"{', '.join(rig.joint_names)}{did_you_mean(unknown[0], rig.joint_names)}")
    if readings is not None and set(names) - set(readings):
        raise OptionError("--readings", args.readings, "values for "
                          + ", ".join(sorted(set(names) - set(readings))))
    if args.virtual and readings is None:
        raise AnimajawError("--virtual needs --readings (the emulated shafts are set to them)")
    if readings is None and not args.port:
        raise AnimajawError("give --port (interactive), or --readings (optionally with --virtual)")

    protocol = int(rig.joints[0].servo.protocol)
    profiles = {j.servo.servo_id: j.servo.profile for j in rig.joints}
    if args.virtual or args.port:
        if args.virtual:
            clock = VirtualClock()
            vbus = virtual_rig_bus(rig, baud_bps=args.baud)
            port = VirtualPortHandler(vbus, clock, port_name=f"virtual:{rig.name}")
            prompter = cal.ScriptedHand(vbus, rig, {n: readings[n] for n in names}, clock)
        else:
            port = make_port(args.port, latency_ms=args.latency_ms)
            prompter = TerminalPrompter()
        bus = ServoBus(port, protocol, profiles, baud_bps=args.baud)
        bus.open()
        try:
            cal.torque_off(bus, rig, names)
            print(f"torque off on servo(s) {', '.join(str(rig.joint(n).servo.servo_id) for n in names)}: "
                  "the joints move freely")
            readings = cal.take_readings(bus, rig, names, prompter)
            if args.virtual:
                for line in prompter.shown:
                    print("  " + line)
        finally:
            bus.close()
    calibrations = cal.compute_calibration(rig, {n: readings[n] for n in names})
    for c in calibrations.values():
        r = c.readings
        print(f"{c.joint} (servo {c.servo_id}): readings zero {r.zero_ticks}, lower {r.lower_ticks}, "
              f"upper {r.upper_ticks} ticks -> zero_offset_ticks {c.old_zero_offset_ticks} -> "
              f"{c.zero_offset_ticks}, direction {c.old_direction:+d} -> {c.direction:+d}, limits_deg "
              f"[{c.old_limits_deg[0]:g}, {c.old_limits_deg[1]:g}] -> [{c.limits_deg[0]:g}, {c.limits_deg[1]:g}]")
        for item, (old, new) in c.eeprom_changes.items():
            print(f"  eeprom.{item} {old} -> {new} (to cover the new limits)")
    outcome = cal.write_calibration(rig, calibrations, out=args.out)
    backup = f" (old file kept as {outcome.backup_path})" if outcome.backup_path else ""
    print(f"wrote {outcome.path}{backup}")
    if any(c.eeprom_changes for c in calibrations.values()):
        print("the servos' EEPROM position limits changed in the rig file: `animajaw run --configure` "
              "writes them to the servos")
    return 0
