"""``animajaw run``: drive a rig (real on a serial port, or emulated with --virtual) through a motion."""

from __future__ import annotations

import argparse
import logging
import signal
import sys

from animajaw.checks import AUDIO_OFFSET_MS, LATENCY_MS, RATE_HZ, WATCHDOG_MS
from animajaw.cli.args import baud, integer, limits, number, plain
from animajaw.control.loop import DEFAULT_RATE_HZ
from animajaw.control.session import DEFAULT_WATCHDOG_MS, StopPolicy
from animajaw.errors import OptionError
from animajaw.hw.ports import latency_default_words
from animajaw.hw.sdk import DEFAULT_BAUD_BPS

log = logging.getLogger(__name__)


def add_run_arguments(p) -> None:
    p.add_argument("--rig", required=True, help="rig name in sim/rigs or a rig file")
    p.add_argument("--motion", default="scene", help="motion name, motion/trajectory file, WAV or "
                   "Rhubarb file, scene (default: the default scene), or mic: the jaw from a live "
                   "microphone (--param duration_s=S, default 60)")
    p.add_argument("--param", action="append", default=[], metavar="K=V", help="motion parameter")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--port", help="serial port of the rig (e.g. /dev/ttyUSB0, socket://host:port)")
    where.add_argument("--virtual", action="store_true",
                       help="emulate the rig's servos in process (implies --configure)")
    p.add_argument("--baud", type=baud, default=DEFAULT_BAUD_BPS, help=f"baud rate (default {DEFAULT_BAUD_BPS})")
    p.add_argument("--rate", type=number(RATE_HZ), default=DEFAULT_RATE_HZ, metavar="HZ",
                   help=f"control rate (default {DEFAULT_RATE_HZ:g}, {limits(RATE_HZ)})")
    p.add_argument("--telemetry", metavar="FILE", help="telemetry file (default animajaw-run-<time>.jsonl)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing telemetry file")
    p.add_argument("--faults", metavar="SPEC", help="with --virtual: inject faults, e.g. "
                   "drop=0.02,corrupt=0.01,lose=2@5s")
    p.add_argument("--stop", choices=tuple(StopPolicy), default=StopPolicy.HOLD,
                   help="what the servos do when the run ends (default hold)")
    p.add_argument("--configure", action="store_true",
                   help="write the EEPROM settings the rig needs (torque off) instead of refusing")
    p.add_argument("--watchdog-ms", type=integer(WATCHDOG_MS), default=DEFAULT_WATCHDOG_MS,
                   help="bus watchdog: servos stop if the controller goes silent this long "
                   f"(0 = off; default {DEFAULT_WATCHDOG_MS}, {limits(WATCHDOG_MS)})")
    p.add_argument("--latency-ms", type=number(LATENCY_MS), default=None,
                   help="reply latency of the port's adapter, for reply timeouts "
                   f"(default: {latency_default_words()})")
    p.add_argument("--feed-forward", action=argparse.BooleanOptionalAction, default=True,
                   help="command each joint ahead by its response lead from the rig file (default: "
                   "on; fitted by animajaw tune or by calibrate's response test), so the read-back "
                   "jaw is on the wanted pose at the tick it is wanted")
    p.add_argument("--virtual-time", action="store_true",
                   help="with --virtual: run in virtual time, as fast as the machine allows")
    p.add_argument("--audio-offset-ms", type=number(AUDIO_OFFSET_MS), default=0.0, metavar="MS",
                   help="a speech motion's voice is played with it, from the motion's start; this "
                   f"much later (negative: earlier; default 0, {limits(AUDIO_OFFSET_MS)})")
    p.add_argument("--window", action="store_true",
                   help="show the skin live in a window (needs a display; see animajaw view)")
    p.add_argument("--keep-window", action="store_true",
                   help="with --window: keep the window open after the run until it is closed "
                   "(default: it closes when the run ends)")
    p.add_argument("--source", choices=("readback", "commanded", "both"), default="readback",
                   help="with --window: skin from the read-back or commanded joint positions, or both")


def register(sub) -> None:
    p = sub.add_parser("run", help="drive a rig through a motion (real or --virtual)",
                       description=plain(__doc__))
    add_run_arguments(p)
    p.set_defaults(func=run)


class _Stopper:
    def __init__(self):
        self.requested = False
        self.signal = None

    def __call__(self, signum, frame):
        self.requested = True
        self.signal = signum

    def install(self):
        signal.signal(signal.SIGINT, self)
        signal.signal(signal.SIGTERM, self)


def check(args, *, telemetry: bool = True):
    """Everything about the arguments that can be checked before anything is opened or written:
    the rig, the baud rate its servos can take, the faults' servos, the motion and (``telemetry``)
    the telemetry file. Returns (rig, trajectory, faults)."""
    from pathlib import Path

    from animajaw.control.mic import MIC, mic_motion
    from animajaw.control.runner import default_telemetry_path
    from animajaw.emulator import parse_fault_spec
    from animajaw.kinematics.rigfile import load_rig
    from animajaw.motions.audiosync import audio_of
    from animajaw.motions.source import load_motion, motion_files
    from animajaw.outputs import check_output

    rig = load_rig(args.rig)
    if args.port:
        from animajaw.hw.ports import check_port

        check_port(args.port)
        args.latency_ms = port_latency(args.port, args.latency_ms, "animajaw run")
    for joint in rig.joints:
        supported = sorted(joint.servo.profile.baud_rates.values())
        if args.baud not in supported:
            raise OptionError("--baud", args.baud, f"a rate servo {joint.servo.servo_id} "
                              f"({joint.servo.profile.key}) can be set to: "
                              + ", ".join(map(str, supported)))
    if args.virtual_time and not args.virtual:
        raise OptionError("--virtual-time", True, "--virtual as well")
    if args.faults and not args.virtual:
        raise OptionError("--faults", args.faults, "--virtual as well (faults are injected into "
                          "the emulated servos)")
    faults = parse_fault_spec(args.faults) if args.faults else None
    if faults is not None:
        faults.check_servos(j.servo.servo_id for j in rig.joints)
    if args.motion == MIC:
        if args.virtual_time:
            raise OptionError("--virtual-time", True, "real time with --motion mic (a live voice)")
        trajectory = mic_motion(args.param)
    else:
        trajectory = load_motion(args.motion, args.param, None)
    if args.audio_offset_ms and audio_of(trajectory.meta) is None:
        raise OptionError("--audio-offset-ms", args.audio_offset_ms, "a motion with a voice (a WAV, "
                          "or a Rhubarb track with its WAV beside it)")
    if telemetry:
        args.telemetry = check_output(args.telemetry or default_telemetry_path(), key="--telemetry",
                                      overwrite=args.overwrite,
                                      inputs=[Path(rig.path)] + motion_files(args.motion))
    return rig, trajectory, faults


def port_latency(port: str, given: float | None, who: str) -> float:
    """The adapter latency for ``port``: ``given``, else chosen from the port (hw.ports), with
    scan's warning when a USB adapter's latency timer is slow."""
    from animajaw.hw.ports import adapter_latency_ms, usb_serial_latency
    from animajaw.hw.scan import latency_warning

    if given is not None:
        return given
    timer = usb_serial_latency(port)
    warning = latency_warning(timer)
    if warning:
        print(f"{who}: warning: {warning}", file=sys.stderr)
    latency, why = adapter_latency_ms(port, timer)
    log.info("adapter latency %g ms: %s", latency, why)
    return latency


def start(args, checked=None):
    """Build the run from the arguments: (setup, trajectory). ``checked``: what :func:`check`
    returned, when the caller checked the arguments first."""
    from animajaw.control.mic import LiveSpeech
    from animajaw.control.runner import prepare
    from animajaw.control.session import RunOptions

    rig, trajectory, faults = checked or check(args)
    options = RunOptions(rate_hz=args.rate, stop_policy=args.stop, configure=args.configure,
                         watchdog_ms=args.watchdog_ms, feed_forward=args.feed_forward,
                         compute_ahead=not isinstance(trajectory, LiveSpeech))
    setup = prepare(rig, port=args.port, baud_bps=args.baud, virtual=args.virtual,
                    virtual_time=args.virtual_time, faults=faults, telemetry_path=args.telemetry,
                    overwrite=args.overwrite, sync_telemetry=not args.virtual_time,
                    latency_ms=args.latency_ms, options=options)
    return setup, trajectory


def execute(setup, trajectory, *, quiet: bool = False, on_tick=None, voice=None, live_input=None):
    """Run with signal handling and a progress bar; returns the RunResult. ``voice``: a
    :class:`~animajaw.control.voice.Voice` played with the motion (closed at the end);
    ``live_input``: the AudioInput a LiveSpeech motion listens to (started with the loop)."""
    from animajaw.control.mic import MicLatency

    from tqdm import tqdm

    from animajaw.control.runner import run_setup

    stopper = _Stopper()
    stopper.install()
    period = 1.0 / setup.session.options.rate_hz
    total = int(trajectory.duration_s / period) + 1
    bar = tqdm(total=total, unit="tick", desc=f"{setup.session.rig.name}", disable=quiet or None,
               file=sys.stderr, leave=False)

    def tick(record):
        bar.update(1)
        if on_tick is not None:
            on_tick(record)

    kw, collectors, starts = {}, {}, []
    if voice is not None:
        kw["audio"] = voice.record
        collectors["voice"] = voice.sync
        starts.append(voice.start)
    if live_input is not None:
        collectors["mic_latency"] = MicLatency(trajectory)
        starts.append(lambda _zero: trajectory.start(live_input))
    if starts:
        kw.update(on_start=lambda zero: [start(zero) for start in starts], collectors=collectors)
    try:
        return run_setup(setup, trajectory, stop_requested=lambda: stopper.requested, on_tick=tick, **kw)
    finally:
        bar.close()
        if voice is not None:
            voice.close()
        if live_input is not None:
            trajectory.stop()


def voice_of(args, trajectory, who: str, open_output=None):
    """The trajectory's voice ready to play (None: a silent motion); says in one line when it
    will not be heard."""
    from animajaw.control.voice import prepare_voice

    voice = prepare_voice(trajectory, offset_ms=args.audio_offset_ms, virtual_time=args.virtual_time,
                          open_output=open_output)
    if voice is not None and voice.note:
        print(f"{who}: {voice.note}", file=sys.stderr)
    return voice


def intervention_words(stats: dict) -> str:
    """"N envelope interventions" and, when there are some, what each stage did (a run's
    ``stats``; files written before the stages were counted give the total alone)."""
    from animajaw.kinematics.envelope import STAGE_WORDS

    total = stats.get("interventions", 0)
    by = stats.get("interventions_by_stage") or {}
    parts = [f"{n} {STAGE_WORDS.get(stage, stage)}" for stage, n in sorted(by.items(), key=lambda kv: -kv[1])]
    return f"{total} envelope interventions" + (f" ({'; '.join(parts)})" if parts else "")


def report(setup, result) -> int:
    """The run's summary: every count (overruns, skipped ticks, stale reads, retries, injected
    faults; :meth:`TickCounts.words`, the same numbers as the end record and the plot)."""
    from animajaw.control.counts import TickCounts
    from animajaw.control import mic, voicesync
    from animajaw.control.tracking import Tracking, words

    stats = result.stats
    if not result.telemetry_kept:
        print(f"animajaw run: {result.message} (refused at start: no telemetry written)", file=sys.stderr)
        return result.exit_code
    where = f"telemetry: {setup.telemetry_path}"
    counts = TickCounts.from_dict(stats).words()
    dropped = ""
    if stats.get("unrealised", 0):
        dropped = (f" ({stats['unrealised']} commands on channels the rig cannot move dropped: "
                   f"{', '.join(stats.get('unrealised_channels', []))})")
    summary = f"{counts}, {intervention_words(stats)}{dropped}"
    tracking = words([Tracking.from_json(t) for t in stats.get("tracking", ())])
    if result.exit_code == 0:
        print(f"{result.message}: {summary}; {where}")
    else:
        print(f"run ended early: {summary}; {where}")
    if tracking:
        print(tracking)
    for line in (voicesync.words(stats.get("voice")), mic.words(stats.get("mic_latency"))):
        if line:
            print(line)
    if result.exit_code != 0:
        print(f"animajaw run: {result.message}; {where}", file=sys.stderr)
    return result.exit_code


def run(args) -> int:
    from animajaw.control.mic import MIC, open_mic

    checked = check(args)
    # before anything is written: the voice's clip is read, the live input found
    voice = voice_of(args, checked[1], "animajaw run")
    live_input = open_mic() if args.motion == MIC else None
    try:
        setup, trajectory = start(args, checked)
    except BaseException:
        if voice is not None:
            voice.close()
        raise
    viewer = None
    if args.window:
        from animajaw.render.live import spawn_viewer

        viewer = spawn_viewer(setup.telemetry_path, args.source,
                              extra_args=[] if args.keep_window else ["--close-at-end"])
        if viewer is None:
            print("animajaw run: no display for --window (DISPLAY is not set; try xvfb-run -a, or "
                  "animajaw render afterwards)", file=sys.stderr)
    result = execute(setup, trajectory, voice=voice, live_input=live_input)
    code = report(setup, result)
    finish_viewer(viewer, "animajaw run", keep=args.keep_window)
    return code


#: How long a viewer started with --close-at-end may take to show the end and close itself.
VIEWER_CLOSE_S = 5.0


def finish_viewer(viewer, who: str, keep: bool = False) -> None:
    """After the run: with ``keep``, leave the live window up until the user closes it (Ctrl-C
    closes it too); else let it close itself at the run's end (it was started with
    --close-at-end), and end it if it has not within :data:`VIEWER_CLOSE_S`, so the command
    ends when its run ends (a window under xvfb-run is one nobody can close)."""
    import subprocess

    if viewer is None:
        return
    try:
        if keep:
            print(f"{who}: close the window (or press q) to finish", file=sys.stderr)
            viewer.wait()
        else:
            viewer.wait(timeout=VIEWER_CLOSE_S)
    except subprocess.TimeoutExpired:
        viewer.terminate()
        viewer.wait(timeout=VIEWER_CLOSE_S)
    except KeyboardInterrupt:
        viewer.terminate()
