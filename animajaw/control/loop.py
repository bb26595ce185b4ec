"""The fixed-rate hardware-in-the-loop loop.

Each tick ``k`` has an absolute deadline ``t0 + k / rate`` (no drift). The loop samples the
trajectory at that time, passes the pose through the rig's safety envelope (the one place every
command is made safe), writes all goals in one Sync Write, reads back position, velocity and
current/load of every servo in one Fast Sync Read (or its fallbacks), turns the read-back into a
jaw pose by forward kinematics, and writes the tick to the telemetry.

A tick's steps, in order (:meth:`ControlLoop._tick`): the command (trajectory sample through
the envelope); the bus writes the goals and sends the read request, the two in one write; the
tick's other work, while the reply is on the wire: the previous tick's telemetry (read-back pose
by forward kinematics, record) and the command of the tick expected next (exactly, before
sleeping, when there is time to spare; else for the tick it expects next, undone through the
envelope's state if another tick comes); then the bus collects the reply. The commands and
records are the same as computed in order.

Feed-forward: a servo's read-back trails its goal (the goal is held for a tick, and the servo
takes a while to follow: its response, ``Joint.lead_s`` in the rig file, fitted by ``animajaw
tune``). Where the rig gives it, each channel of the command is the trajectory sampled ahead by
its joint's lead plus half a period (:func:`feed_forward_leads`), so that the read-back arrives
on the wanted pose at the tick it is wanted; the ahead pose passes through the same safety
envelope as any command. The record keeps the wanted pose (the trajectory at the tick's own
time), the ahead pose asked of the envelope, the command the envelope let through and the
read-back apart.

Late ticks are never absorbed by slowing the motion: a tick that ends after the next deadline
is an overrun, and deadlines already missed are skipped (the trajectory keeps real time) and
counted. A servo whose reply is missing or corrupt is retried within the tick's budget and
otherwise marked stale; stale for ``lost_after_ticks`` ticks in a row, or reporting a hardware
error, ends the run with a :class:`LoopStop` naming the servo and the cause.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Protocol

from animajaw.control.counts import TickCounts, is_overrun
from animajaw.control.records import FaultKind, TickFault, TickRecord, pose_or_none
from animajaw.control.tracking import TrackingStats
from animajaw.errors import AnimajawError
from animajaw.kinematics.pose import JawPose
from animajaw.kinematics.safety import SafetyEnvelope

log = logging.getLogger(__name__)

#: The control rate unless told, Hz.
DEFAULT_RATE_HZ = 100.0
#: A servo with no valid reply for this many ticks in a row is lost (the run stops).
LOST_AFTER_TICKS = 5
#: A tick's record is written before the loop sleeps if the next deadline is at least this far
#: off; otherwise (the loop running flat out) while the next tick's reply is on the wire.
FLUSH_AHEAD_S = 0.5e-3
SPIN_S = 0.15e-3


def feed_forward_leads(rig, period_s: float) -> dict[str, float]:
    """How far ahead each joint is commanded, s, by joint name: its response lead (``lead_s``,
    from the rig file) plus half the control period (a goal is held for a whole tick, so on
    average it stands for the pose half a tick after it was sent). Joints whose rig file gives
    no response are not in it (commanded at the tick's own time)."""
    return {j.name: j.lead_s + period_s / 2 for j in rig.joints if j.lead_s is not None}


class TickCollector(Protocol):
    """Something a run measures from its tick records: fed each record as it is written."""

    def add(self, record: TickRecord) -> None: ...

    def result(self):
        """What it measured (JSON-able), for the end record."""


class LoopStop(AnimajawError):
    """The loop stopped on a fault; ``reason`` is a short tag, the message one clear line."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


@dataclass
class LoopConfig:
    rate_hz: float = DEFAULT_RATE_HZ
    lost_after_ticks: int = LOST_AFTER_TICKS
    read_budget: float = 0.8  # fraction of the period the read-back (with retries) may use
    watchdog_s: float = 0.0  # the servos' bus watchdog (0: not armed)
    feed_forward: bool = True  # command ahead by each joint's lead, where the rig gives one
    # compute a tick's command before its deadline (the trajectory at the tick's own time is
    # known in advance); off for a live source, whose newest input is what a tick should send
    compute_ahead: bool = True

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz


@dataclass
class LoopStats:
    """The loop's counters. What its tick records count (ticks, overruns, skipped ticks, stale
    reads, retries, hardware errors, injected faults) is ``counts``: a
    :class:`~animajaw.control.records.TickCounts` fed with each record as it is written, so the
    end record says what a reader of the telemetry counts, by the same definition."""

    counts: TickCounts = field(default_factory=TickCounts)
    fallback_reads: int = 0
    interventions: int = 0  # limits that changed a command (clamps, rate limits)
    interventions_by_stage: dict = field(default_factory=dict)  # the same, by envelope stage
    unrealised: int = 0  # commanded motion on channels the rig cannot move, dropped
    unrealised_channels: list = field(default_factory=list)
    max_late_s: float = 0.0
    stale_by_servo: dict = field(default_factory=dict)
    tracking: TrackingStats | None = None  # read-back against wanted, fed like ``counts``
    # what else the run measures tick by tick (the voice's offset, a live input's latency):
    # name -> TickCollector, fed like ``counts``, its result in the end record under its name
    collectors: dict = field(default_factory=dict)

    ticks = property(lambda self: self.counts.ticks)
    overruns = property(lambda self: self.counts.overruns)
    skipped = property(lambda self: self.counts.skipped)
    stale_reads = property(lambda self: self.counts.stale_reads)
    retries = property(lambda self: self.counts.retries)

    def as_dict(self) -> dict:
        out = {k: v for k, v in vars(self).items() if k not in ("counts", "tracking", "collectors")}
        if self.tracking is not None:
            out["tracking"] = [t.to_json() for t in self.tracking.result()]
        for name, collector in self.collectors.items():
            out[name] = collector.result()
        return {**self.counts.as_dict(), **out}


class ControlLoop:
    """Runs ``trajectory`` on ``bus`` for ``rig``; ``stop_requested()`` is polled every tick."""

    def __init__(self, rig, bus, trajectory, clock, telemetry, config: LoopConfig | None = None,
                 *, stop_requested=lambda: False, on_tick=None, fault_events=None, on_start=None,
                 collectors=None):
        self.rig = rig
        self.bus = bus
        self.trajectory = trajectory
        self.clock = clock
        self.telemetry = telemetry
        self.config = config or LoopConfig()
        self.stop_requested = stop_requested
        self.on_tick = on_tick
        # called once the loop's clock is fixed, before the first tick, with the clock's time of
        # the motion's time zero (what a voice is started on)
        self.on_start = on_start
        # a virtual bus's injected faults, logged into the tick in which they happened
        self.fault_events = fault_events
        self._faults_logged = 0
        self.stats = LoopStats(tracking=TrackingStats.of_rig(rig), collectors=dict(collectors or {}))
        self._joint_by_servo = {j.servo.servo_id: j for j in rig.joints}
        self._last_ticks: dict[int, int] = {}
        self._stale_run: dict[int, int] = dict.fromkeys(self._joint_by_servo, 0)
        self.envelope: SafetyEnvelope | None = None
        # the last tick's record, until its read-back pose is computed and it is written; with
        # the ticks each servo last read (the pose's forward kinematics uses them)
        self._pending: tuple[TickRecord, dict[int, int]] | None = None
        self._ahead: tuple | None = None  # (k, wanted, ahead, command, envelope state before it)
        self._rest_s = 1e-3  # running mean of a tick's time from read request to end
        # feed-forward: (lead s, channel indices) per distinct lead
        groups: dict[float, list[int]] = {}
        if self.config.feed_forward:
            leads = feed_forward_leads(rig, self.config.period_s)
            for j in rig.joints:
                if j.name in leads:
                    groups.setdefault(leads[j.name], []).append(j.channel_index)
        self._lead_groups = tuple(groups.items())

    def run(self, start_pose, start_ticks: dict[int, int]) -> LoopStats:
        """Run to the end of the trajectory (or a stop request); raises LoopStop on a fault."""
        cfg = self.config
        period = cfg.period_s
        self._last_ticks = dict(start_ticks)
        if self.envelope is None:
            self.ready(start_pose)
        self._cmd_k = -1  # the tick of the envelope's last step (a tick before the first)
        traj_t0 = float(self.trajectory.t_s[0])
        # ticks are stamped in motion time: 0 where the motion itself starts, negative while
        # the blend-in from the jaw's start pose runs (the motion's parts keep their own times)
        self._motion_offset_s = float(self.trajectory.meta.get("blend_in_s", 0.0))
        n_ticks = int(math.floor(self.trajectory.duration_s / period + 1e-9)) + 1
        t0 = self._last_packet_s = self.clock.now_s()
        k = 0
        self._t0, self._n_ticks, self._traj_t0 = t0, n_ticks, traj_t0
        if self.on_start is not None:
            self.on_start(self.motion_clock_s(0.0))
        try:
            while k < n_ticks:
                if self.stop_requested():
                    return self.stats
                deadline = t0 + k * period
                self._sleep_until(deadline)
                self._tick(k, deadline, traj_t0 + k * period)
                end = self.clock.now_s()
                next_k = k + 1
                if is_overrun(deadline, end, period):  # counted from its record (TickCounts)
                    self.stats.max_late_s = max(self.stats.max_late_s, end - (deadline + period))
                    # the motion keeps real time: deadlines already gone are skipped, not stretched
                    next_k = max(next_k, int(math.floor((end - t0) / period)) + 1)
                if t0 + next_k * period - self.clock.now_s() > FLUSH_AHEAD_S and next_k < n_ticks:
                    # time to spare before the next deadline: log this tick, compute the next
                    # command (the trajectory is sampled at the tick's own time, so computing
                    # it early gives the same command), so the next tick starts by sending it
                    self._flush()
                    if cfg.compute_ahead:
                        self._prepare(next_k)
                k = next_k
            return self.stats
        finally:
            self._flush()  # the last tick (or the one that raised LoopStop) is logged in any case

    def motion_clock_s(self, motion_s: float) -> float:
        """The loop clock's time of motion time ``motion_s`` (the ticks' ``t_s``): tick ``k``
        samples the trajectory at ``traj_t0 + k * period`` at its deadline ``t0 + k * period``."""
        return self._t0 + motion_s + self._motion_offset_s - self._traj_t0

    def ready(self, start_pose) -> None:
        """Build the safety envelope for a start at ``start_pose`` (tens of milliseconds: the
        session does it before it arms the servos' watchdog, which a pause that long between
        arming and the first tick would trip)."""
        self.envelope = SafetyEnvelope(self.rig, self.config.period_s, initial_pose=start_pose)

    def _sleep_until(self, deadline: float) -> None:
        """Sleep to the deadline. On a real clock the last SPIN_S are spun: a sleep wakes late
        by about that much on Linux, a sizeable share of a tick at the wire limit."""
        if self.clock.virtual:
            self.clock.sleep_until(deadline)
            return
        self.clock.sleep_until(deadline - SPIN_S)
        while self.clock.now_s() < deadline:
            pass

    def _check_silence(self) -> None:
        """A stall longer than the bus watchdog has stopped the servos (they refuse goals until
        the watchdog is cleared): going on would command a jaw that no longer follows."""
        silent = self.clock.now_s() - self._last_packet_s
        if self.config.watchdog_s and silent > self.config.watchdog_s:
            raise LoopStop("watchdog", f"the controller was silent for {silent * 1e3:.0f} ms, longer than "
                           f"the bus watchdog ({self.config.watchdog_s * 1e3:.0f} ms): the servos stopped "
                           "themselves (a busy machine? raise --watchdog-ms)")

    def _tick(self, k: int, deadline: float, t_traj: float) -> None:
        """One tick: its command, the goals and the read request (one write), the other work
        while the reply is on the wire (:meth:`_overlap`), the reply. What only the telemetry
        needs (the read-back pose by forward kinematics, the record) is finished by
        :meth:`_flush`: in the next tick's overlap when the loop runs flat out, else before the
        loop sleeps."""
        period = self.config.period_s
        start = self.clock.now_s()
        wanted, ahead, cmd = self._command(k, t_traj)
        for i in cmd.interventions:
            if i.limit == "unrealised":
                self.stats.unrealised += 1
                if i.channel not in self.stats.unrealised_channels:
                    self.stats.unrealised_channels.append(i.channel)
            else:
                self.stats.interventions += 1
                by = self.stats.interventions_by_stage
                by[i.stage] = by.get(i.stage, 0) + 1
        self._check_silence()
        self._last_packet_s = self.clock.now_s()
        with self.bus.batch():
            self.bus.write_goals(cmd.goal_ticks)
            request = self.bus.request_state()
        self._wait_s = self.clock.now_s()
        self._overlap(k)
        states = self.bus.collect_state(request, deadline_s=deadline + self.config.read_budget * period,
                                        clock=self.clock)
        if request.method != self.bus.read_method:
            self.stats.fallback_reads += 1
        rb_ticks, stale, faults = {}, [], []
        for sid, st in states.items():
            if st.fresh:
                self._stale_run[sid] = 0
                self._last_ticks[sid] = st.position_ticks
                rb_ticks[sid] = st.position_ticks
            else:
                self._stale_run[sid] += 1
                self.stats.stale_by_servo[sid] = self.stats.stale_by_servo.get(sid, 0) + 1
                rb_ticks[sid] = None
                stale.append(sid)
                faults.append(TickFault(sid, FaultKind.STALE, st.failure))
            if st.fresh and self.bus.hardware_fault(st):
                faults.append(TickFault(sid, FaultKind.HARDWARE_ERROR, f"0x{st.error:02X}"))
        injected = None
        if self.fault_events is not None:
            injected = self.fault_events[self._faults_logged:]
            self._faults_logged += len(injected)
        record = TickRecord(
            k=k, t_s=round(t_traj - self._motion_offset_s, 9), cmd_ticks=cmd.goal_ticks,
            deadline_s=deadline, start_s=start, end_s=self.clock.now_s(), want_pose=wanted,
            ahead_pose=ahead if self._lead_groups else None, cmd_pose=cmd.pose, rb_ticks=rb_ticks,
            current_raw={sid: st.current_raw for sid, st in states.items()}, stale=stale, faults=faults,
            interventions=[str(i) for i in cmd.interventions], read=request.method,
            injected=injected, retries=sum(st.attempts - 1 for st in states.values()))
        self._pending = (record, dict(self._last_ticks))
        # how long a tick takes from its read request to its end: to guess the next tick's k
        self._rest_s += 0.2 * (self.clock.now_s() - self._wait_s - self._rest_s)
        self._check_faults(states)

    # -- commands computed ahead -------------------------------------------------------------
    def _wanted(self, t_traj: float) -> tuple[JawPose, JawPose]:
        """(the wanted pose at ``t_traj``, the pose to ask of the envelope): each channel with
        a lead sampled that far ahead (:func:`feed_forward_leads`)."""
        wanted = self.trajectory.pose_at(t_traj)
        if not self._lead_groups:
            return wanted, wanted
        values = list(wanted.values)
        for lead, channels in self._lead_groups:
            later = self.trajectory.pose_at(t_traj + lead).values
            for c in channels:
                values[c] = later[c]
        return wanted, JawPose.from_values(values)

    def _command(self, k: int, t_traj: float):
        """(wanted pose, ahead pose, safe command) of tick ``k``: the one computed ahead if it
        was for this tick, else (after undoing a guess for another tick) computed now."""
        prepared, self._ahead = self._ahead, None
        if prepared is not None:
            ahead_k, wanted, ahead, cmd, before = prepared
            if ahead_k == k:
                return wanted, ahead, cmd
            self._restore(before)  # computed for a tick that did not come: undone
        wanted, ahead = self._wanted(t_traj)
        return wanted, ahead, self._step(k, ahead)

    def _step(self, k: int, pose: JawPose):
        """The envelope's step to tick ``k``: over the time since its last step (more than a
        period after skipped ticks: the servos had that long to move, and the limiter's
        velocity is measured over it)."""
        cmd = self.envelope.step(pose, dt_s=(k - self._cmd_k) * self.config.period_s)
        self._cmd_k = k
        return cmd

    def _restore(self, before) -> None:
        state, self._cmd_k = before
        self.envelope.restore(state)

    def _prepare(self, k: int) -> None:
        """Compute tick ``k``'s command ahead (undone by :meth:`_command` if another tick
        comes). A failure here is left for the tick itself to raise."""
        if self._ahead is not None or k >= self._n_ticks:
            return
        before = (self.envelope.state(), self._cmd_k)
        try:
            wanted, ahead = self._wanted(self._traj_t0 + k * self.config.period_s)
            cmd = self._step(k, ahead)
        except Exception:  # noqa: BLE001 - raised again, in order, when tick k computes it
            self._restore(before)
            return
        self._ahead = (k, wanted, ahead, cmd, before)

    def _overlap(self, k: int) -> None:
        """Tick ``k``'s other work, done while its reply is on the wire: log the last tick, and
        compute the command of the tick expected next (the first deadline after this tick's
        likely end)."""
        self._flush()
        period = self.config.period_s
        end_s = self._wait_s + self._rest_s
        late = end_s - (self._t0 + (k + 1) * period)
        next_k = k + 1 if late <= 0 else int(math.floor((end_s - self._t0) / period)) + 1
        if self.config.compute_ahead:
            self._prepare(next_k)

    def _flush(self) -> None:
        """Finish the last tick: forward kinematics of its read-back, its telemetry record (one
        line, flushed), the ``on_tick`` callback. Runs once per tick, before the next tick's
        reply is read at the latest; so a crash loses at most the last tick."""
        if self._pending is None:
            return
        record, last_ticks = self._pending
        self._pending = None
        # null where the read-back has no pose (ticks the linkage cannot invert): never NaN
        record.rb_pose = pose_or_none(self.rig.pose_from_ticks(last_ticks))
        self.telemetry.write(record)
        self.stats.counts.add(record, self.config.period_s)
        self.stats.tracking.add(record)
        for collector in self.stats.collectors.values():
            collector.add(record)
        if self.on_tick is not None:
            self.on_tick(record)

    def _check_faults(self, states) -> None:
        for sid, st in states.items():
            if st.fresh and self.bus.hardware_fault(st):
                raise LoopStop("hardware_error", self.bus.describe_hardware_fault(sid, st))
            if self._stale_run[sid] >= self.config.lost_after_ticks:
                raise LoopStop("servo_lost",
                               f"servo {sid} lost: no valid reply for {self._stale_run[sid]} ticks in a row "
                               f"({st.failure or 'no status packet'})")
