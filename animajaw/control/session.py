"""Start, run and stop a rig: the sequence `animajaw run` and `animajaw demo` follow.

Start: ping every servo of the rig and check its model number against the rig file, check the
EEPROM settings the rig needs (operating mode, limits, drive mode, return delay time...) and,
if asked, write them with torque off, arm the Bus Watchdog, turn torque on, and move smoothly
from where the jaw is to the first pose (the trajectory is blended in from the read-back pose).

Stop (end of motion, Ctrl-C, SIGTERM, an error): the configured policy (``hold``: torque stays
on at the last goal and the watchdog is disarmed; ``torque_off``), the port closed, the
telemetry flushed with an end record. If the process is killed outright the armed watchdog
stops the servos by itself.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from enum import StrEnum

from animajaw.control.loop import (DEFAULT_RATE_HZ, LOST_AFTER_TICKS, ControlLoop, LoopConfig, LoopStop,
                                   feed_forward_leads)
from animajaw.control.counts import TickCounts
from animajaw.control.records import End, Event, Header, ServoEntry, part_tuple
from animajaw.errors import AnimajawError, CommError, PortError, PortLostError, ServoError, TelemetryError

log = logging.getLogger(__name__)

EXIT_OK, EXIT_FAULT, EXIT_PORT, EXIT_STARTUP, EXIT_INTERRUPTED = 0, 3, 4, 5, 130
#: The Bus Watchdog armed for a run unless told, ms (0: not armed).
DEFAULT_WATCHDOG_MS = 100


class StopPolicy(StrEnum):
    """What the servos do when a run ends."""

    HOLD = "hold"  # torque stays on at the last goal; the watchdog is disarmed
    TORQUE_OFF = "torque_off"  # torque off (the jaw goes limp)


class StartupError(AnimajawError):
    """The rig on the bus is not the rig in the file, or not set up as it needs."""


@dataclass
class RunOptions:
    rate_hz: float = DEFAULT_RATE_HZ
    stop_policy: StopPolicy = StopPolicy.HOLD
    configure: bool = False
    watchdog_ms: int = DEFAULT_WATCHDOG_MS
    lost_after_ticks: int = LOST_AFTER_TICKS
    feed_forward: bool = True  # command each joint ahead by its lead (where the rig gives one)
    compute_ahead: bool = True  # off for a live source (LoopConfig.compute_ahead)

    def __post_init__(self):
        if self.stop_policy not in tuple(StopPolicy):
            raise ValueError(f"stop policy {self.stop_policy!r}: expected {' or '.join(StopPolicy)}")
        self.stop_policy = StopPolicy(self.stop_policy)
        if not (self.rate_hz > 0 and math.isfinite(self.rate_hz)):
            raise ValueError(f"rate {self.rate_hz!r} Hz: expected a positive number")


@dataclass
class RunResult:
    exit_code: int
    reason: str
    message: str
    stats: dict = field(default_factory=dict)
    telemetry_kept: bool = True  # False: the run was refused at start and left no file


def _event(telemetry, t_s: float, kind: str, **detail) -> None:
    telemetry.write(Event(t_s, kind, detail))


STARTUP_TRIES = 3


def _retry(fn, *args):
    """Start-up and stop traffic is retried a few times: one lost reply must not abort a show
    or leave a servo armed (writing the same value again is harmless)."""
    for attempt in range(STARTUP_TRIES):
        try:
            return fn(*args)
        except CommError as exc:
            if isinstance(exc, (ServoError, PortError)) or attempt == STARTUP_TRIES - 1:
                raise  # a refusal is not retried; nor is a port that is gone
            log.info("retrying after: %s", exc)


class RigSession:
    """One run of ``rig`` on ``bus`` (a :class:`~animajaw.hw.servobus.ServoBus`)."""

    def __init__(self, rig, bus, clock, telemetry, options: RunOptions | None = None):
        self.rig = rig
        self.bus = bus
        self.clock = clock
        self.telemetry = telemetry
        self.options = options or RunOptions()
        self.armed = False
        self.loop: ControlLoop | None = None
        self._fault_events = None  # a virtual bus's injected faults (see run)

    # -- start -----------------------------------------------------------------------------
    def check_servos(self) -> None:
        for joint in self.rig.joints:
            spec = joint.servo
            try:
                model, firmware = _retry(self.bus.ping, spec.servo_id)
            except CommError as exc:
                if isinstance(exc, (ServoError, PortError)):
                    raise
                # no reply to any try: not the bus the rig file describes (ID, baud, wiring)
                raise StartupError(f"{exc}: rig {self.rig.name} expects servo {spec.servo_id} "
                                   f"({spec.profile.name}) for joint {joint.name}; animajaw scan "
                                   "lists the servos a port has") from None
            if model != spec.profile.model_number:
                raise StartupError(
                    f"servo {spec.servo_id}: model number {model} answers, but rig {self.rig.name} "
                    f"expects {spec.profile.model_number} ({spec.profile.name}) for joint {joint.name}")
            _event(self.telemetry, self.clock.now_s(), "ping", servo=spec.servo_id, model=model,
                   firmware=firmware)

    def check_eeprom(self) -> list[str]:
        """Compare the EEPROM the rig needs with the servos; write it (torque off) if configuring."""
        changed = []
        for joint in self.rig.joints:
            spec = joint.servo
            for name, wanted in spec.eeprom.items():
                actual = _retry(self.bus.read, spec.servo_id, name)
                if actual == wanted:
                    continue
                if not self.options.configure:
                    raise StartupError(
                        f"servo {spec.servo_id}: {name} is {actual}, rig {self.rig.name} needs {wanted} "
                        f"(run with --configure to write it with torque off)")
                self.telemetry.commit()  # the servos change: the run has started
                if _retry(self.bus.read, spec.servo_id, "torque_enable"):
                    _retry(self.bus.write, spec.servo_id, "torque_enable", 0)
                _retry(self.bus.write, spec.servo_id, name, wanted)
                changed.append(f"servo {spec.servo_id}: {name} {actual} -> {wanted}")
        for line in changed:
            _event(self.telemetry, self.clock.now_s(), "configure", detail=line)
        return changed

    def _watchdog_value(self, profile) -> int:
        """The Bus Watchdog register value that arms ``watchdog_ms`` on a servo of ``profile``
        (in the profile's unit, rounded up, within the item's range from 1)."""
        unit_ms = profile.unit_of("bus_watchdog").factor * 1e3
        item = profile.item("bus_watchdog")
        return max(1, min(item.max, math.ceil(self.options.watchdog_ms / unit_ms - 1e-9)))

    def _watchdog_s(self) -> float:
        """The shortest armed watchdog period, as the servos count it (0 if none is armed)."""
        periods = [self._watchdog_value(p) * p.unit_of("bus_watchdog").factor
                   for p in (j.servo.profile for j in self.rig.joints) if p.has("bus_watchdog")]
        return min(periods) if periods and self.options.watchdog_ms > 0 else 0.0

    def arm(self) -> None:
        self.telemetry.commit()  # the servos are armed from here: the run has started
        for joint in self.rig.joints:
            sid, profile = joint.servo.servo_id, joint.servo.profile
            if profile.has("bus_watchdog"):
                _retry(self.bus.write, sid, "bus_watchdog", 0)  # clears an expired watchdog too
        for joint in self.rig.joints:
            _retry(self.bus.write, joint.servo.servo_id, "torque_enable", 1)
        for joint in self.rig.joints:
            sid, profile = joint.servo.servo_id, joint.servo.profile
            if profile.has("bus_watchdog") and self.options.watchdog_ms > 0:
                _retry(self.bus.write, sid, "bus_watchdog", self._watchdog_value(profile))
        self.armed = True
        _event(self.telemetry, self.clock.now_s(), "armed", watchdog_ms=round(self._watchdog_s() * 1e3, 6))

    def read_start(self):
        ticks = {j.servo.servo_id: _retry(self.bus.read, j.servo.servo_id, "present_position")
                 for j in self.rig.joints}
        return self.rig.pose_from_ticks(ticks), ticks

    # -- stop ------------------------------------------------------------------------------
    def stop(self) -> str:
        """Apply the stop policy to every servo that still answers; return a summary."""
        if not self.armed:
            return "not armed"
        problems = []
        for joint in self.rig.joints:
            sid, profile = joint.servo.servo_id, joint.servo.profile
            try:
                # retried like start-up traffic: a lost reply must not leave a servo armed
                if profile.has("bus_watchdog"):
                    _retry(self.bus.write, sid, "bus_watchdog", 0)
                if self.options.stop_policy is StopPolicy.TORQUE_OFF:
                    _retry(self.bus.write, sid, "torque_enable", 0)
            except CommError as exc:
                problems.append(str(exc))
        self.armed = False
        if problems:
            return f"{self.options.stop_policy} (not applied to all: {'; '.join(problems)})"
        return self.options.stop_policy

    # -- the whole run ---------------------------------------------------------------------
    def run(self, trajectory, *, stop_requested=lambda: False, on_tick=None,
            virtual: bool | None = None, fault_events=None, on_start=None, audio=None, collectors=None) -> RunResult:
        self._fault_events = fault_events
        self.telemetry.write(self._header(trajectory, virtual, audio))
        result = None
        try:
            self.bus.open()
            self.check_servos()
            self.check_eeprom()
            start_pose, start_ticks = self.read_start()
            planned = trajectory.blend_from(start_pose)
            # everything slow is done before the watchdog is armed: from then on the bus must
            # hear from the controller within the watchdog's period
            self.loop = ControlLoop(self.rig, self.bus, planned, self.clock, self.telemetry,
                                    LoopConfig(self.options.rate_hz, self.options.lost_after_ticks,
                                               watchdog_s=self._watchdog_s(),
                                               feed_forward=self.options.feed_forward,
                                               compute_ahead=self.options.compute_ahead),
                                    stop_requested=stop_requested, on_tick=on_tick,
                                    fault_events=fault_events, on_start=on_start,
                                    collectors=collectors)
            self.loop.ready(start_pose)
            self.arm()
            _event(self.telemetry, self.clock.now_s(), "start", blend_s=planned.duration_s - trajectory.duration_s)
            self.loop.run(start_pose, start_ticks)
            if stop_requested():
                result = RunResult(EXIT_INTERRUPTED, "interrupted", "stopped on request")
            else:
                result = RunResult(EXIT_OK, "completed", "motion completed")
        except StartupError as exc:
            result = RunResult(EXIT_STARTUP, "startup", str(exc))
        except LoopStop as exc:
            result = RunResult(EXIT_FAULT, exc.reason, str(exc))
        except PortLostError as exc:
            result = RunResult(EXIT_PORT, "port_lost", str(exc))
        except CommError as exc:  # the port could not be opened (EXIT_PORT), or a servo failed
            result = RunResult(EXIT_PORT if isinstance(exc, PortError) else EXIT_FAULT, "comm", str(exc))
        except TelemetryError as exc:
            result = RunResult(EXIT_FAULT, "telemetry", str(exc))
        finally:
            if result is None:  # an unexpected exception: still stop safely, then re-raise
                self._finish(RunResult(1, "crash", "unexpected error"))
        return self._finish(result)

    def _finish(self, result: RunResult) -> RunResult:
        try:
            policy = self.stop()
        except Exception as exc:  # the port may be gone; the watchdog then stops the servos
            policy = f"not applied ({exc}); the bus watchdog stops the servos"
        self.bus.close()
        injected = None
        events = self._fault_events
        if events is not None:  # injected faults no tick recorded (before the loop or after it)
            injected = events[self.loop._faults_logged if self.loop else 0:]
        counts = self.loop.stats.counts if self.loop else TickCounts()
        counts.add_injected(injected or ())  # the end record's too: what a reader counts
        stats = self.loop.stats.as_dict() if self.loop else counts.as_dict()
        result.stats = stats
        if not self.telemetry.committed and result.exit_code != EXIT_OK:
            # refused at start (nothing was done to the servos): no telemetry file is left
            # behind, and an earlier file the run was to replace is kept
            self.telemetry.discard()
            result.telemetry_kept = False
            return result
        failure = None
        try:
            self.telemetry.write(End(self.clock.now_s(), result.reason, result.message, result.exit_code,
                                     policy, stats, injected))
        except TelemetryError as exc:
            failure = exc
        try:
            self.telemetry.close()
        except TelemetryError as exc:
            failure = failure or exc
        if failure is not None and result.exit_code == EXIT_OK:
            return RunResult(EXIT_FAULT, "telemetry", str(failure), stats)
        return result

    def _header(self, trajectory, virtual: bool | None, audio=None) -> Header:
        meta = trajectory.meta
        return Header(
            rig=self.rig.name, rate_hz=self.options.rate_hz, stop_policy=self.options.stop_policy,
            motion=str(meta.get("name", meta.get("motion", "trajectory"))),
            parts=tuple(part_tuple(p) for p in trajectory.parts()),
            servos=tuple(ServoEntry(j.servo.servo_id, j.servo.profile.key, j.name, j.drives)
                         for j in self.rig.joints),
            port=self.bus.port.getPortName(), baud=self.bus.baud_bps, virtual=virtual,
            lead_ms={name: round(lead * 1e3, 6) for name, lead in
                     feed_forward_leads(self.rig, 1.0 / self.options.rate_hz).items()}
            if self.options.feed_forward else {},
            audio=audio)
