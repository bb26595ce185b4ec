"""Calibrating a rig: read each joint's zero and limits off the servos, write them to the rig file.

With torque off the user moves each joint by hand to its zero (rest) position, then to its lower
and its upper limit (the sides of the rig file's ``limits_deg = [lower, upper]``), confirming
each; :func:`take_readings` reads Present Position at each confirmation. From the three readings
(ticks) :func:`compute_calibration` derives, for the joint's servo:

- ``zero_offset_ticks = zero - centre`` (the profile's centre tick);
- ``direction = sign(upper - lower)``: +1 if moving toward the upper (positive) limit increases
  the ticks;
- ``limits_deg = direction x (reading - zero) x degrees per tick`` at the two limits, rounded
  inward to 0.1 deg; the servo's EEPROM position limits in the rig (Min/Max Position Limit, AX
  CW/CCW Angle Limit) are widened, with a small margin, if the new limits fall outside them.

:func:`write_calibration` writes the numbers back into the rig file with ``tomlkit`` (comments
and layout kept), after checking the result loads with
:func:`animajaw.kinematics.rigfile.load_rig` and copying the old file to a backup; an invalid
result leaves the file untouched and raises :class:`CalibrationError` (one line).
"""

from __future__ import annotations

import datetime as _dt
import logging
import math
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Protocol

import tomlkit

from animajaw.errors import AnimajawError, DataFileError
from animajaw.kinematics.rigfile import load_rig, rig_path
from animajaw.resources import data_dir

log = logging.getLogger(__name__)

#: The two limit readings must be at least this far apart (the joint has to move).
MIN_SPAN_TICKS = 10
#: Margin added beyond the joint limits when the EEPROM position limits must be widened.
EEPROM_MARGIN_DEG = 2.0
STEPS = ("zero", "lower", "upper")
#: What each pose channel's negative / positive direction looks like, for the prompts.
CHANNEL_WORDS = {
    "hinge": ("jaw closed", "jaw open"),
    "tx": ("toward the subject's right", "toward the subject's left"),
    "ty": ("down", "up"),
    "tz": ("back", "forward"),
    "throat_up": ("throat down", "throat up"),
    "throat_forward": ("throat back", "throat forward"),
}


class CalibrationError(AnimajawError, ValueError):
    """Readings that make no calibration, or a calibrated rig that would not load (one line)."""


@dataclass(frozen=True)
class JointReadings:
    """Present Position (ticks) of one joint's servo at its zero, lower and upper limit."""

    joint: str
    zero_ticks: int
    lower_ticks: int
    upper_ticks: int


@dataclass(frozen=True)
class JointCalibration:
    """New servo numbers for one joint (and the old ones, for the report)."""

    joint: str
    servo_id: int
    zero_offset_ticks: int
    direction: int
    limits_deg: tuple[float, float]
    old_zero_offset_ticks: int
    old_direction: int
    old_limits_deg: tuple[float, float]
    eeprom_changes: Mapping[str, tuple[int, int]] = field(default_factory=dict)  # item: (old, new)
    readings: JointReadings | None = None


@dataclass(frozen=True)
class CalibrationOutcome:
    path: Path
    backup_path: Path | None
    rig: object


class Prompter(Protocol):
    def wait(self, prompt: str, live: Callable[[], str]) -> None:
        """Show ``prompt``, refresh ``live()`` until the user confirms, then return."""


# ---- readings ---------------------------------------------------------------------------------
def _readings_from(joint: str, values, source, key) -> JointReadings:
    if isinstance(values, dict):
        values = [values.get(step) for step in STEPS]
    if (not isinstance(values, (list, tuple)) or len(values) != 3
            or any(isinstance(v, bool) or not isinstance(v, int) for v in values)):
        raise DataFileError(source, key, values, "three integer tick readings: zero, lower limit, upper limit")
    return JointReadings(joint, *values)


def parse_readings(specs, rig) -> dict[str, JointReadings]:
    """Readings from ``--readings`` values: ``NAME=ZERO,LOWER,UPPER`` (several separated by ``;``)
    or the path of a JSON file ``{"NAME": [zero, lower, upper]}`` (or ``{"NAME": {"zero": ..,
    "lower": .., "upper": ..}}``). Joint names are checked against ``rig``."""
    out: dict[str, JointReadings] = {}
    for spec in ([specs] if isinstance(specs, str) else list(specs)):
        if "=" not in spec and Path(spec).exists():
            from animajaw.inputs import read_json

            path = Path(spec)
            data = read_json(path, "readings file (JSON)")
            if not isinstance(data, dict) or not data:
                raise DataFileError(path, "readings", data, '{"JOINT": [zero, lower, upper], ...}')
            items = [(name, _readings_from(name, v, path, name)) for name, v in data.items()]
        else:
            items = []
            for part in filter(None, (p.strip() for p in spec.split(";"))):
                name, sep, numbers = part.partition("=")
                try:
                    values = [int(v) for v in numbers.split(",")] if sep else None
                except ValueError:
                    values = None
                if not values or len(values) != 3:
                    raise CalibrationError(f"--readings {part!r}: expected JOINT=ZERO,LOWER,UPPER "
                                           "(three tick values, e.g. jaw_hinge=2048,1500,2500)")
                items.append((name.strip(), JointReadings(name.strip(), *values)))
        for name, readings in items:
            if name not in rig.joint_names:
                from animajaw.checks import did_you_mean

                raise CalibrationError(f"--readings: rig {rig.name} has no joint {name!r} "
                                       f"(joints: {', '.join(rig.joint_names)})"
                                       + did_you_mean(name, rig.joint_names))
            out[name] = readings
    return out


def step_prompt(joint, step: str) -> str:
    """What to do for one reading, in words a person at the bench can follow."""
    if step == "zero":
        return (f"{joint.name}: move it by hand to its ZERO (rest) position "
                f"({CHANNEL_WORDS[joint.drives][0] if joint.drives == 'hinge' else 'mid-travel, at rest'}), "
                "then press Enter")
    lo, hi = (math.degrees(v) for v in joint.limits_rad)
    # which way the channel goes for a positive joint angle (the linkage may reverse it)
    slope = float(joint.linkage.value_from_joint(0.01) - joint.linkage.value_from_joint(-0.01))
    negative, positive = CHANNEL_WORDS[joint.drives]
    toward_upper = positive if slope > 0 else negative
    toward_lower = negative if slope > 0 else positive
    if step == "lower":
        return (f"{joint.name}: move it to its LOWER limit ({toward_lower}; rig file {lo:+.1f} deg), "
                "then press Enter")
    return (f"{joint.name}: move it to its UPPER limit ({toward_upper}; rig file {hi:+.1f} deg), "
            "then press Enter")


def torque_off(bus, rig, joint_names) -> None:
    """Ping each servo, check its model number against the rig, and turn its torque off."""
    for name in joint_names:
        joint = rig.joint(name)
        sid = joint.servo.servo_id
        model, _ = bus.ping(sid)
        if model != joint.servo.profile.model_number:
            raise CalibrationError(f"servo {sid} ({name}) is model {model}, the rig says "
                                   f"{joint.servo.model} ({joint.servo.profile.model_number})")
        bus.write(sid, "torque_enable", 0)
        log.info("servo %d (%s): torque off", sid, name)


def take_readings(bus, rig, joint_names, prompter: Prompter) -> dict[str, JointReadings]:
    """For each joint: zero, lower limit, upper limit, each read when ``prompter.wait`` returns.
    ``live()`` gives the current position in ticks and degrees from the zero just taken (or
    from the rig file's zero before that)."""
    out = {}
    for name in joint_names:
        joint = rig.joint(name)
        sid = joint.servo.servo_id
        got: dict[str, int] = {}

        def live(joint=joint, sid=sid, got=got):
            try:
                ticks = bus.read(sid, "present_position")
            except AnimajawError as exc:
                return f"{joint.name}: no reading ({exc})"
            if "zero" in got:
                return f"{joint.name}: {ticks} ticks, {ticks - got['zero']:+d} ticks from zero"
            deg = math.degrees(float(joint.joint_from_ticks(ticks)))
            return f"{joint.name}: {ticks} ticks ({deg:+.1f} deg by the rig file's zero)"

        for step in STEPS:
            prompter.wait(step_prompt(joint, step), live)
            got[step] = bus.read(sid, "present_position")
            log.info("%s %s: %d ticks", name, step, got[step])
        out[name] = JointReadings(name, got["zero"], got["lower"], got["upper"])
    return out


class ScriptedHand:
    """A :class:`Prompter` for emulated servos: each confirmation first turns the virtual
    servo's shaft to the next of the given readings (as a hand would), so the readings travel
    through the bus like real ones. ``virtual_bus`` is a VirtualBus, ``clock`` its port's clock."""

    def __init__(self, virtual_bus, rig, readings: Mapping[str, JointReadings], clock):
        self.bus, self.clock = virtual_bus, clock
        self.queue = []
        for name, r in readings.items():
            sid = rig.joint(name).servo.servo_id
            self.queue += [(sid, r.zero_ticks), (sid, r.lower_ticks), (sid, r.upper_ticks)]
        self.shown: list[str] = []

    def wait(self, prompt: str, live: Callable[[], str]) -> None:
        sid, ticks = self.queue.pop(0)
        self.bus.servo_any(sid).physics.reset(ticks, self.clock.now_s())
        self.shown.append(f"{prompt} | {live()}")


# ---- computing --------------------------------------------------------------------------------
def compute_calibration(rig, readings: Mapping[str, JointReadings]) -> dict[str, JointCalibration]:
    """New zero offset, direction, limits (and EEPROM position limits if needed) per joint.
    Raises CalibrationError naming the joint, the reading and what was expected."""
    out = {}
    for name, r in readings.items():
        joint = rig.joint(name)
        profile = joint.servo.profile
        lo_t, hi_t = profile.position_min_ticks, profile.position_max_ticks
        for step in STEPS:
            value = getattr(r, f"{step}_ticks")
            if not lo_t <= value <= hi_t:
                raise CalibrationError(f"{name}: {step} reading {value} ticks is outside the "
                                       f"{profile.key}'s position range {lo_t}..{hi_t}")
        if abs(r.upper_ticks - r.lower_ticks) < MIN_SPAN_TICKS:
            raise CalibrationError(f"{name}: the limit readings {r.lower_ticks} and {r.upper_ticks} "
                                   f"are under {MIN_SPAN_TICKS} ticks apart: expected the joint "
                                   "moved from one limit to the other")
        if not min(r.lower_ticks, r.upper_ticks) <= r.zero_ticks <= max(r.lower_ticks, r.upper_ticks):
            raise CalibrationError(f"{name}: zero reading {r.zero_ticks} ticks is outside the limit "
                                   f"readings {r.lower_ticks}..{r.upper_ticks}: expected the zero "
                                   "(rest) position between the two limits")
        direction = 1 if r.upper_ticks > r.lower_ticks else -1
        dpt = math.degrees(profile.rad_per_tick)
        lo_deg = direction * (r.lower_ticks - r.zero_ticks) * dpt
        hi_deg = direction * (r.upper_ticks - r.zero_ticks) * dpt
        # inward to 0.1 deg: the limits never claim travel the mechanism does not have
        limits = (math.ceil(round(lo_deg * 10, 6)) / 10, math.floor(round(hi_deg * 10, 6)) / 10)
        zero_offset = r.zero_ticks - profile.position_center_ticks
        out[name] = JointCalibration(
            joint=name, servo_id=joint.servo.servo_id, zero_offset_ticks=zero_offset,
            direction=direction, limits_deg=limits,
            old_zero_offset_ticks=joint.servo.zero_offset_ticks, old_direction=joint.servo.direction,
            old_limits_deg=tuple(round(math.degrees(v), 3) for v in joint.limits_rad),
            eeprom_changes=_eeprom_changes(joint, r, direction, dpt), readings=r)
    return out


def _eeprom_changes(joint, r: JointReadings, direction: int, dpt: float) -> dict[str, tuple[int, int]]:
    profile = joint.servo.profile
    if not profile.has("goal_position"):
        return {}
    goal = profile.item("goal_position")
    eeprom = joint.servo.eeprom
    need_lo, need_hi = sorted((r.lower_ticks, r.upper_ticks))
    margin = int(round(EEPROM_MARGIN_DEG / dpt))
    changes = {}
    if goal.limit_min_item in eeprom and need_lo < eeprom[goal.limit_min_item]:
        changes[goal.limit_min_item] = (eeprom[goal.limit_min_item],
                                        max(profile.position_min_ticks, need_lo - margin))
    if goal.limit_max_item in eeprom and need_hi > eeprom[goal.limit_max_item]:
        changes[goal.limit_max_item] = (eeprom[goal.limit_max_item],
                                        min(profile.position_max_ticks, need_hi + margin))
    return changes


# ---- writing ----------------------------------------------------------------------------------
def _is_shipped(path: Path) -> bool:
    try:
        return path.resolve().parent == (data_dir("sim") / "rigs").resolve()
    except OSError:
        return False


def _backup_path(path: Path, now: _dt.datetime) -> Path:
    stamp = now.strftime("%Y%m%d-%H%M%S")
    candidate = path.with_name(f"{path.name}.{stamp}.bak")
    n = 1
    while candidate.exists():  # never overwrite an earlier backup
        candidate = path.with_name(f"{path.name}.{stamp}-{n}.bak")
        n += 1
    return candidate


def updated_text(text: str, calibrations: Mapping[str, JointCalibration], path) -> str:
    """The rig file's text with the calibrated numbers in place (comments and layout kept)."""
    doc = tomlkit.parse(text)
    tables = joint_tables(doc, calibrations, path)
    for name, cal in calibrations.items():
        table = tables[name]
        table["limits_deg"] = [float(v) for v in cal.limits_deg]
        servo = table["servo"]
        servo["zero_offset_ticks"] = int(cal.zero_offset_ticks)
        servo["direction"] = int(cal.direction)
        for item, (_, new) in cal.eeprom_changes.items():
            servo["eeprom"][item] = int(new)
    return tomlkit.dumps(doc)


def joint_tables(doc, names, path) -> dict:
    """The ``[[joints]]`` tables of a parsed rig file (tomlkit) by name, for each of ``names``
    (DataFileError for one the file lacks)."""
    tables = {str(t.get("name")): t for t in doc.get("joints", [])}
    for name in names:
        if name not in tables:
            raise DataFileError(path, "joints", name, "a [[joints]] table with that name")
    return tables


def write_calibration(rig, calibrations: Mapping[str, JointCalibration], *, out=None,
                      now: _dt.datetime | None = None) -> CalibrationOutcome:
    """Write ``calibrations`` into the rig's file (or into ``out``, a copy with the new values).
    See :func:`write_rig`."""
    return write_rig(rig, lambda text, path: updated_text(text, calibrations, path), out=out, now=now)


def rig_target(rig, out=None, what: str = "calibrated") -> tuple[Path, Path]:
    """(the rig's file, the file to write): ``out``, else the rig's own file unless it is a
    shipped example (CalibrationError: give --out)."""
    source = rig_path(rig.path or rig.name)
    target = Path(out) if out else source
    if target.resolve() == source.resolve() and _is_shipped(source):
        raise CalibrationError(f"{source} is a shipped example rig: give --out FILE to write a "
                               f"{what} copy")
    return source, target


def write_rig(rig, update: Callable[[str, Path], str], *, out=None, now: _dt.datetime | None = None,
              what: str = "calibrated") -> CalibrationOutcome:
    """Write the rig's file with ``update(text, path)`` applied (or a copy of it into ``out``).

    The new text is checked by loading it with ``load_rig`` before anything is replaced; the
    old file is copied to ``<file>.<time>.bak`` first and the new one moved into place
    atomically. A shipped example rig is only written to ``out``. Raises CalibrationError.
    """
    source, target = rig_target(rig, out, what)
    text = source.read_text(encoding="utf-8")
    new_text = update(text, source)
    tmp = target.with_name(f".{target.stem}.calibrating-{os.getpid()}.toml")
    tmp.write_text(new_text, encoding="utf-8")
    try:
        try:
            load_rig(tmp)
        except DataFileError as exc:
            raise CalibrationError(f"{target}: the {what} values make an invalid rig, file left "
                                   f"unchanged: {exc.key} = {exc.value!r}: expected {exc.expected}") from None
        backup = None
        if target.exists():
            backup = _backup_path(target, now or _dt.datetime.now())
            shutil.copy2(target, backup)
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()
    log.info("%s %s written to %s (backup %s)", what, rig.name, target, backup)
    return CalibrationOutcome(target, backup, load_rig(target))
