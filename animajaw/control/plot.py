"""Plot a telemetry file: per joint, wanted, commanded and read-back, and the tracking error
(read-back against wanted at the same tick; its RMS and p99 per joint in the title, by the one
definition of :mod:`animajaw.control.tracking` the run summary uses).

Values are shown in the units of what each joint drives (jaw opening in degrees for the hinge,
millimetres for the carriage and throat) through the rig's kinematics when the rig named in
the telemetry header loads and has the same servos; otherwise in raw ticks. Marked on every
joint: ticks whose read-back was stale (red x), faults and injected faults (red / grey lines),
overruns and skipped ticks (orange bands). The only module of animajaw importing matplotlib,
and only its Agg canvas (no display, no global backend state).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from animajaw.control.counts import TickCounts, is_overrun
from animajaw.control.records import FaultKind
from animajaw.control.telemetry import Telemetry, read_telemetry
from animajaw.control.tracking import TRANSLATION, Tracking, tracking_of
from animajaw.errors import AnimajawError, DataFileError
from animajaw.kinematics.pose import Channel

log = logging.getLogger(__name__)

#: A channel's unit on the plot, and the factor from its own (rad, m).
_PLOT_UNITS = {"rad": ("deg", math.degrees(1.0)), "m": ("mm", 1e3)}
DPI = 100


@dataclass(frozen=True)
class JointSeries:
    """One joint's wanted (None in raw ticks), commanded and read-back values over the ticks
    (NaN where stale)."""

    name: str
    servo_id: int
    unit: str
    commanded: np.ndarray  # (N,)
    read_back: np.ndarray  # (N,)
    wanted: np.ndarray | None = None

    @property
    def error(self) -> np.ndarray:
        """Read-back minus wanted (minus commanded in raw ticks)."""
        return self.read_back - (self.commanded if self.wanted is None else self.wanted)


@dataclass(frozen=True)
class PlotSummary:
    path: Path
    size_px: tuple[int, int]
    joints: tuple[str, ...]
    units: tuple[str, ...]
    counts: TickCounts  # the run's counts, as the run summary and the end record give them
    tracking: tuple[Tracking, ...]  # read-back against wanted, as the run summary gives it
    rig_loaded: bool
    truncated: bool

    @property
    def ticks(self) -> int:
        return self.counts.ticks


def default_size_px(n_joints: int) -> tuple[int, int]:
    """Width x height in pixels: 1200 wide, about 400 px per joint (value row + error row)."""
    return 1200, 140 + 400 * max(1, n_joints)


def load(path) -> Telemetry:
    """Read a telemetry file for plotting; anything unusable is a one-line DataFileError naming it."""
    path = Path(path)
    try:
        telemetry = read_telemetry(path)
    except UnicodeDecodeError:
        raise DataFileError(path, "line 1", "(binary data)", "a telemetry file (JSON Lines text)") from None
    except IsADirectoryError:
        raise DataFileError(path, "file", str(path), "a telemetry file, not a folder") from None
    except OSError as exc:
        raise DataFileError(path, "file", str(path), f"a readable telemetry file ({exc.strerror})") from None
    if not telemetry.ticks:
        raise DataFileError(path, "ticks", 0, "at least one tick record (the run ended before its "
                            "first tick, or the file is cut short)")
    return telemetry


def _rig_for(telemetry: Telemetry):
    """The header's rig if it loads and drives the same servos, else None."""
    from animajaw.kinematics.rigfile import load_rig

    name = telemetry.header.rig
    if not name:
        return None
    try:
        rig = load_rig(name)
    except (AnimajawError, OSError) as exc:
        log.info("%s: rig %r not loaded (%s); plotting ticks", telemetry.path, name, exc)
        return None
    if sorted(rig.servo_ids) != sorted(telemetry.servo_ids()):
        log.info("%s: rig %s has servos %s, the telemetry %s; plotting ticks", telemetry.path,
                 name, rig.servo_ids, telemetry.servo_ids())
        return None
    return rig


def joint_series(telemetry: Telemetry, rig=None) -> list[JointSeries]:
    """Commanded / read-back per servo of the header, converted through ``rig`` if given."""
    by_servo = {j.servo.servo_id: j for j in rig.joints} if rig is not None else {}
    out = []
    for entry in telemetry.header.servos:
        sid = entry.id
        cmd = telemetry.ticks_of("cmd_ticks", sid)
        rb = telemetry.ticks_of("rb_ticks", sid)
        joint = by_servo.get(sid)
        if joint is None:
            out.append(JointSeries(entry.joint, sid, "ticks", cmd, rb))
            continue
        channel = Channel(joint.drives)
        unit, scale = _PLOT_UNITS[channel.unit]

        def convert(ticks, joint=joint, scale=scale):
            with np.errstate(invalid="ignore"):
                return scale * joint.linkage.value_from_joint(joint.joint_from_ticks(ticks))

        wanted = scale * telemetry.poses("want_pose")[:, channel.index]
        out.append(JointSeries(joint.name, sid, unit, convert(cmd), convert(rb), wanted))
    return out


def _marks(telemetry: Telemetry):
    """Times of overruns (:func:`~animajaw.control.records.is_overrun`), and per servo the times
    of stale reads, hardware errors and injected faults."""
    t = telemetry.times()
    period = 1.0 / telemetry.header.rate_hz
    overrun_t, stale, hardware, injected = [], {}, {}, {}
    for time_s, tick in zip(t, telemetry.ticks):
        if is_overrun(tick.deadline_s, tick.end_s, period):
            overrun_t.append(time_s)
        for sid in tick.stale:
            stale.setdefault(sid, []).append(time_s)
        for fault in tick.faults:
            if fault.kind is FaultKind.HARDWARE_ERROR:  # stale reads have their own mark
                hardware.setdefault(fault.servo, []).append(time_s)
        for event in tick.injected or ():
            injected.setdefault(event.servo_id, []).append(time_s)
    return period, overrun_t, stale, hardware, injected


def plot_telemetry(path, out, *, joints=None, size_px: tuple[int, int] | None = None) -> PlotSummary:
    """Draw ``path`` (a telemetry file) into the PNG ``out``.

    joints: names (or servo IDs as strings) to plot, default all. size_px: (width, height),
    default :func:`default_size_px`. Raises DataFileError for unusable telemetry and
    AnimajawError for an unknown joint or an unwritable ``out``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    telemetry = load(path)
    rig = _rig_for(telemetry)
    series = joint_series(telemetry, rig)
    if joints:
        wanted = list(joints)
        known = {s.name: s for s in series} | {str(s.servo_id): s for s in series}
        missing = [j for j in wanted if j not in known]
        if missing:
            raise AnimajawError(f"{path}: no joint {missing[0]!r} in the telemetry (joints: "
                                f"{', '.join(s.name for s in series)})")
        chosen = {known[j].servo_id: known[j] for j in wanted}  # in the order asked, once each
        series = list(chosen.values())
    width, height = size_px or default_size_px(len(series))
    t = telemetry.times()
    period, overrun_t, stale, faults, injected = _marks(telemetry)

    by_joint = {x.name: x for x in tracking_of(telemetry.header, telemetry.ticks) if x.samples}
    fig = Figure(figsize=(width / DPI, height / DPI), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2 * len(series), 1, sharex=True, squeeze=False,
                        gridspec_kw={"height_ratios": [3, 1.4] * len(series)})[:, 0]
    for n, s in enumerate(series):
        top, bottom = axes[2 * n], axes[2 * n + 1]
        if s.wanted is not None:
            top.plot(t, s.wanted, color="0.25", lw=2.4, alpha=0.45, label="wanted")
        top.plot(t, s.commanded, color="tab:blue", lw=1.2, label="commanded")
        top.plot(t, s.read_back, color="tab:orange", lw=1.4, ls="--", label="read-back")
        bottom.plot(t, s.error, color="tab:purple", lw=1.2,
                    label="commanded - read-back" if s.wanted is None else "read-back - wanted")
        bottom.axhline(0.0, color="0.6", lw=0.8)
        figures = by_joint.get(s.name)
        if figures is not None and s.wanted is not None:
            bottom.text(0.005, 0.95, f"RMS {figures.rms:.3f} {figures.unit}, p99 {figures.p99:.3f} {figures.unit}",
                        transform=bottom.transAxes, va="top", fontsize=9,
                        bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
        stale_t = np.asarray(stale.get(s.servo_id, []))
        if stale_t.size:
            at = np.interp(stale_t, t, np.nan_to_num(s.commanded))
            top.plot(stale_t, at, "x", color="red", ms=7, mew=1.8, label="stale read-back")
        for ax in (top, bottom):
            # one artist per kind of mark (a long run may have thousands of them)
            xaxis = ax.get_xaxis_transform()
            if faults.get(s.servo_id):
                ax.vlines(faults[s.servo_id], 0, 1, transform=xaxis, color="red", lw=1.2, alpha=0.8)
            if injected.get(s.servo_id):
                ax.vlines(injected[s.servo_id], 0, 1, transform=xaxis, color="0.45", lw=0.8, ls=":")
            if overrun_t:
                ax.broken_barh([(ot - period / 2, period) for ot in overrun_t], (0, 1),
                               transform=xaxis, color="orange", alpha=0.35, lw=0)
            ax.grid(True, alpha=0.3)
        top.set_ylabel(f"{s.name}\n[{s.unit}]")
        bottom.set_ylabel(("error" if s.wanted is None else "read-back\n- wanted") + f"\n[{s.unit}]")
        if n == 0:
            from matplotlib.lines import Line2D
            from matplotlib.patches import Patch

            handles, labels = top.get_legend_handles_labels()
            if stale and "stale read-back" not in labels:
                handles.append(Line2D([], [], marker="x", color="red", ls="", mew=1.8))
                labels.append("stale read-back")
            if faults:
                handles.append(Line2D([], [], color="red", lw=1.2))
                labels.append("hardware error")
            if injected:
                handles.append(Line2D([], [], color="0.45", lw=0.8, ls=":"))
                labels.append("injected fault")
            if overrun_t:
                handles.append(Patch(color="orange", alpha=0.35))
                labels.append("overrun (deadlines after it skipped)")
            fig.legend(handles, labels, loc="outside lower center", fontsize=9, ncol=len(labels))
    axes[-1].set_xlabel("trajectory time [s]")
    h = telemetry.header
    end = telemetry.end
    counts = TickCounts.of(telemetry.ticks, period, end)
    tracking = tracking_of(h, telemetry.ticks)
    title = f"rig {h.rig or '?'} · motion {h.motion} · {h.rate_hz:g} Hz\n{counts.words()}"
    if any(x.samples for x in tracking):
        whole = [x for x in tracking if x.name == TRANSLATION and x.samples]
        track = f": translation {whole[0].rms:.3f} mm RMS, {whole[0].p99:.3f} p99" if whole else ""
        lead = (f"feed-forward {min(h.lead_ms.values()):.1f}-{max(h.lead_ms.values()):.1f} ms"
                if h.lead_ms else "no feed-forward")
        title += f"\nread-back vs wanted at the same tick{track} · {lead}"
    sub = f"{Path(path).name}"
    if end is not None:
        sub += f" · ended: {end.reason or '?'}"
    if telemetry.truncated:
        sub += " · last line incomplete (run interrupted)"
    if rig is None:
        sub += " · raw ticks (rig not loaded)"
    fig.suptitle(f"{title}\n{sub}", fontsize=11)
    from animajaw.outputs import atomic_output

    out = Path(out)
    with atomic_output(out) as tmp:  # a failed plot leaves what was there
        fig.savefig(tmp, dpi=DPI, format="png")
    return PlotSummary(out, (width, height), tuple(s.name for s in series), tuple(s.unit for s in series),
                       counts, tuple(tracking), rig is not None, telemetry.truncated)
