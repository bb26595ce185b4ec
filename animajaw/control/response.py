"""Each joint's response: how long its read-back trails its command, fitted from telemetry.

A servo follows its goal with a lag, and the control loop adds its own: a goal is sent at a
tick and held for the whole period, and the read-back of that tick is taken as the goal is
sent. :func:`fit_delay` finds, per joint, the delay ``D`` for which the read-back at tick ``k``
best matches the commanded ticks ``D`` earlier (least squares over a 0.1 ms grid, refined by a
parabola, the commanded ticks linearly interpolated between ticks). Half a period of ``D`` is
the loop's hold; the rest is the joint's **lead** (``Joint.lead_s``, ``[joints.response]
lead_ms`` in the rig file): the loop commands that joint ahead by ``lead + period / 2``
(:func:`animajaw.control.loop.feed_forward_leads`), at any rate.

A first-order lag on top of the delay was tried as a response model and fits the emulated
servos no better (docs/design-notes.md), so the lead alone is fitted and used.

Sources: any run's telemetry (``animajaw tune``), or a short step and chirp on each axis of the
rig (:func:`response_motion`, ``animajaw calibrate --response``). :func:`write_response` puts the
leads into the rig file as calibrate writes its numbers (checked by loading, backup kept).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomlkit

from animajaw.errors import AnimajawError, DataFileError
from animajaw.kinematics.envelope import AXES, Axis
from animajaw.motions.trajectory import Trajectory

#: A joint whose commands vary less than this (standard deviation, ticks) is not fitted.
MIN_MOTION_TICKS = 5.0
#: The longest delay looked for, and the grid step of the search, s.
MAX_DELAY_S = 0.25
DELAY_STEP_S = 1e-4
#: At most this many ticks are used for a fit (the first ones with the joint moving).
MAX_FIT_TICKS = 60_000


class ResponseError(AnimajawError):
    """Telemetry that cannot give a response fit (one line)."""


@dataclass(frozen=True)
class JointFit:
    """One joint's fit: ``delay_s`` at the telemetry's rate, the ``lead_s`` it gives (the
    delay less half a period), the residual RMS of read-back against command (ticks) without a
    delay and with the fitted one, the ticks used, and the lead the rig had before."""

    joint: str
    servo_id: int
    rate_hz: float
    delay_s: float
    lead_s: float
    rms_before_ticks: float
    rms_after_ticks: float
    samples: int
    old_lead_s: float | None

    def words(self) -> str:
        old = "none" if self.old_lead_s is None else f"{self.old_lead_s * 1e3:.1f} ms"
        return (f"{self.joint} (servo {self.servo_id}): read-back trails its command by "
                f"{self.delay_s * 1e3:.1f} ms at {self.rate_hz:g} Hz (RMS {self.rms_before_ticks:.2f} -> "
                f"{self.rms_after_ticks:.2f} ticks over {self.samples} ticks): lead {old} -> "
                f"{self.lead_s * 1e3:.1f} ms")


def fit_delay(t_s: np.ndarray, commanded: np.ndarray, read_back: np.ndarray,
              max_delay_s: float = MAX_DELAY_S) -> tuple[float, float, float, int]:
    """(delay s, RMS without a delay, RMS with it, samples used): the delay ``D`` minimising
    the RMS of ``read_back(t) - commanded(t - D)`` over the samples from ``t0 + max_delay_s``
    on (the same samples for every D), NaN read-backs left out."""
    t = np.asarray(t_s, dtype=float)
    cmd = np.asarray(commanded, dtype=float)
    rb = np.asarray(read_back, dtype=float)
    use = (t >= t[0] + max_delay_s) & np.isfinite(rb) & np.isfinite(cmd)
    known = np.isfinite(cmd)
    t_c, c = t[known], cmd[known]
    ts, target = t[use], rb[use]
    if ts.size < 10:
        raise ResponseError(f"too few ticks to fit a delay ({ts.size}; a run of at least "
                            f"{max_delay_s + 0.1:.2f} s with the joint moving is needed)")
    delays = np.arange(0.0, max_delay_s + DELAY_STEP_S / 2, DELAY_STEP_S)
    rms = np.array([math.sqrt(np.mean((target - np.interp(ts - d, t_c, c)) ** 2)) for d in delays])
    i = int(np.argmin(rms))
    best = delays[i]
    if 0 < i < delays.size - 1:  # a parabola through the minimum and its neighbours
        a, b, e = rms[i - 1] ** 2, rms[i] ** 2, rms[i + 1] ** 2
        curvature = a - 2 * b + e
        if curvature > 0:
            best += 0.5 * DELAY_STEP_S * (a - e) / curvature
    after = math.sqrt(np.mean((target - np.interp(ts - best, t_c, c)) ** 2))
    return float(best), float(rms[0]), float(min(after, rms[i])), int(ts.size)


def fit_telemetry(telemetry, rig, joints=None) -> tuple[list[JointFit], dict[str, str]]:
    """Fit every joint of ``rig`` (or those named in ``joints``) from a telemetry file read
    back (:class:`animajaw.control.telemetry.Telemetry`): (fits, {joint: why it was not
    fitted}). ResponseError when the rig's servos are not the telemetry's."""
    if sorted(rig.servo_ids) != sorted(telemetry.servo_ids()):
        raise ResponseError(f"{telemetry.path}: the run drove servos {sorted(telemetry.servo_ids())}, "
                            f"rig {rig.name} has {sorted(rig.servo_ids)}: expected the rig the run used "
                            f"({telemetry.header.rig or 'not named'})")
    period = 1.0 / telemetry.header.rate_hz
    k = np.array([tick.k for tick in telemetry.ticks], dtype=float)
    fits, skipped = [], {}
    for joint in rig.joints:
        if joints and joint.name not in joints:
            continue
        sid = joint.servo.servo_id
        cmd = telemetry.ticks_of("cmd_ticks", sid)
        rb = telemetry.ticks_of("rb_ticks", sid)
        moving = np.flatnonzero(np.isfinite(cmd))
        spread = float(np.nanstd(cmd)) if moving.size else 0.0
        if spread < MIN_MOTION_TICKS:
            skipped[joint.name] = (f"its commands hardly move (standard deviation {spread:.1f} ticks, "
                                   f"under {MIN_MOTION_TICKS:g})")
            continue
        window = slice(0, MAX_FIT_TICKS)
        try:
            delay, before, after, n = fit_delay(k[window] * period, cmd[window], rb[window])
        except ResponseError as exc:
            skipped[joint.name] = str(exc)
            continue
        fits.append(JointFit(joint.name, sid, telemetry.header.rate_hz, delay, max(0.0, delay - period / 2),
                             before, after, n, joint.lead_s))
    return fits, skipped


def response_motion(rig, rate_hz: float = 200.0, step_s: float = 0.35, chirp_s: float = 2.0,
                    f0_hz: float = 0.5, f1_hz: float = 3.0) -> Trajectory:
    """A short excitation of every axis the rig moves, one after the other from the middle of
    the envelope's parameter box: a step of 30 % of the axis' range and back (each held
    ``step_s``), then a chirp of 25 % from ``f0_hz`` to ``f1_hz`` over ``chirp_s`` (the safety
    envelope limits it like any command)."""
    from scipy.signal import chirp

    env = rig.envelope
    lo, hi = env.params_lo_hi()
    centre = (lo + hi) / 2
    channels = set(rig.realised_channels)
    moved = {Axis.HINGE: "hinge" in channels, Axis.TX: "tx" in channels,
             Axis.PATH: bool({"ty", "tz"} & channels), Axis.NORMAL: bool({"ty", "tz"} & channels),
             Axis.THROAT_UP: "throat_up" in channels, Axis.THROAT_FORWARD: "throat_forward" in channels}
    dt = 1.0 / rate_hz
    rest = np.arange(int(round(step_s * rate_hz))) * dt
    sweep = np.arange(int(round(chirp_s * rate_hz))) * dt
    rows, parts, t_now = [], [], 0.0
    for k, axis in enumerate(AXES):
        width = hi[k] - lo[k]
        if not moved[axis] or width <= 0:
            continue
        offsets = np.concatenate([np.zeros(rest.size), np.full(rest.size, 0.3 * width),
                                  np.zeros(rest.size),
                                  0.25 * width * chirp(sweep, f0_hz, chirp_s, f1_hz, method="logarithmic",
                                                       phi=-90), np.zeros(rest.size)])
        start = t_now
        for off in offsets:
            p = centre.copy()
            p[k] += off
            rows.append(env.pose_from_params(p).values)
            t_now += dt
        parts.append((f"response {axis}", start, t_now - dt, ""))
    if not rows:
        raise ResponseError(f"rig {rig.name} moves no axis of its envelope")
    t = np.arange(len(rows)) * dt
    return Trajectory.from_values(t, np.array(rows), {"motion": "response", "parts": parts, "rate_hz": rate_hz})


def updated_text(text: str, fits: list[JointFit], path, source: str) -> str:
    """The rig file's text with each fitted joint's ``[joints.response] lead_ms`` (comments and
    layout kept; the fit's figures as a comment beside it)."""
    from animajaw.control.calibrate import joint_tables

    doc = tomlkit.parse(text)
    tables = joint_tables(doc, [f.joint for f in fits], path)
    for fit in fits:
        table = tables[fit.joint]
        item = tomlkit.item(round(fit.lead_s * 1e3, 2))
        item.comment(f"{source}: read-back {fit.delay_s * 1e3:.1f} ms behind at {fit.rate_hz:g} Hz, "
                     f"less half a period")
        if "response" in table:
            table["response"]["lead_ms"] = item
        else:
            response = tomlkit.table()
            response.add("lead_ms", item)
            table.append("response", response)
    return tomlkit.dumps(doc)


def write_response(rig, fits: list[JointFit], source: str, *, out=None, now=None):
    """Write the fitted leads into the rig's file (or a copy at ``out``): checked by loading,
    the old file kept as a backup (:func:`animajaw.control.calibrate.write_rig`)."""
    from animajaw.control.calibrate import write_rig

    if not fits:
        raise ResponseError("no joint could be fitted: nothing written")
    return write_rig(rig, lambda text, path: updated_text(text, fits, path, source), out=out, now=now,
                     what="tuned")


def read_for_tune(path):
    """A telemetry file for :func:`fit_telemetry` (the plot's reader: one-line errors)."""
    from animajaw.control.plot import load

    telemetry = load(Path(path))
    if len(telemetry.ticks) < 10:
        raise DataFileError(path, "ticks", len(telemetry.ticks), "at least 10 tick records to fit from")
    return telemetry
