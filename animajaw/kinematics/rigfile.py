"""Rig files (``sim/rigs/*.toml``): reading and checking them.

Layout (lengths in mm, angles in degrees in the file; SI inside)::

    name = "hinge-xm430"
    description = "..."
    [geometry]            # optional: condyle_left_mm, condyle_right_mm, incisor_mm,
                          # path_angle_deg, coupling_mm_per_deg
    [envelope]            # what the mechanism can reach, envelope coordinates:
    hinge_deg = [0, 32]   # lateral_mm, normal_mm, throat_up_mm, throat_forward_mm: [lo, hi]
    path_mm_closed = [0, 0]   # path range [lo, hi] at the lowest hinge
    path_mm_open = [0, 0]     # ... at the highest hinge (linear in between)
    [[joints]]
    name = "jaw_hinge"; drives = "hinge"   # hinge | tx | ty | tz | throat_up | throat_forward
    limits_deg = [-5, 75]; velocity_limit_deg_s = 240; acceleration_limit_deg_s2 = 2400
    [joints.servo]  id, model (firmware profile key), protocol, zero_offset_ticks, direction
    [joints.servo.eeprom]  item = raw value (operating_mode, min/max_position_limit, ...)
    [joints.linkage]  type = "direct" | "lead_screw" | "horn_push_rod" | "crank_slider" + geometry
    [joints.response]  lead_ms: how long the joint's read-back trails its command beyond the
                       loop's own hold (fitted by `animajaw tune` / `calibrate --response`);
                       the loop commands ahead by it (optional: no table, no feed-forward)

Every problem raises :class:`animajaw.errors.DataFileError` naming the file, the key, the value
and what was expected.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from animajaw.checks import Range, check_choice, check_keys, did_you_mean
from animajaw.errors import DataFileError
from animajaw.inputs import check_input, read_toml
from animajaw.kinematics import linkages
from animajaw.kinematics.envelope import PoseEnvelope, physiological_for
from animajaw.kinematics.geometry import JawGeometry
from animajaw.kinematics.pose import CHANNELS, Channel
from animajaw.kinematics.rig import Joint, Rig, ServoSpec
from animajaw.profiles import UnknownProfileError, get_profile
from animajaw.resources import data_dir

MM = 1e-3
LINKAGE_TYPES = ("direct", "lead_screw", "horn_push_rod", "crank_slider")
#: The keys each table may hold (anything else is refused with the nearest valid name).
TOP_KEYS = ("name", "description", "geometry", "envelope", "joints")
GEOMETRY_KEYS = ("condyle_left_mm", "condyle_right_mm", "incisor_mm", "path_angle_deg",
                 "coupling_mm_per_deg")
ENVELOPE_KEYS = ("hinge_deg", "lateral_mm", "path_mm_closed", "path_mm_open", "normal_mm",
                 "throat_up_mm", "throat_forward_mm")
JOINT_KEYS = ("name", "drives", "limits_deg", "velocity_limit_deg_s", "acceleration_limit_deg_s2",
              "servo", "linkage", "response")
RESPONSE_KEYS = ("lead_ms",)
SERVO_KEYS = ("id", "model", "protocol", "zero_offset_ticks", "direction", "eeprom")
LINKAGE_KEYS = {
    "direct": ("type", "ratio"),
    "lead_screw": ("type", "lead_mm"),
    "horn_push_rod": ("type", "servo_pivot_mm", "horn_tip_rest_mm", "lever_tip_rest_mm"),
    "crank_slider": ("type", "crank_mm", "rod_mm", "offset_mm", "rest_angle_deg", "value_sign"),
}
#: Ranges of the numbers (a jaw is centimetres across; its servos turn less than a turn).
COORD_MM = Range(-300.0, 300.0, "mm")
LENGTH_MM = Range(0.0, 1000.0, "mm", lo_open=True)
ANGLE_DEG = Range(-360.0, 360.0, "deg")
#: the incisal point's distance from the condylar axis (a human jaw's is about 97 mm)
INCISOR_LEVER_MM = Range(30.0, 300.0, "mm")
RANGES = {
    "path_angle_deg": Range(0.0, 90.0, "deg"),
    "coupling_mm_per_deg": Range(0.0, 2.0, "mm/deg"),
    "velocity_limit_deg_s": Range(0.0, 10_000.0, "deg/s", lo_open=True),
    "acceleration_limit_deg_s2": Range(0.0, 1e6, "deg/s^2", lo_open=True),
    "ratio": Range(-100.0, 100.0),
    "offset_mm": COORD_MM,
    "rest_angle_deg": ANGLE_DEG,
}
ENVELOPE_RANGES = {"hinge_deg": Range(-10.0, 60.0, "deg")}
#: A joint's response lead: a servo answering a goal more than half a second late is no show
#: servo (a Dynamixel's is about 10 ms).
LEAD_MS = Range(0.0, 500.0, "ms")


def rig_path(name_or_path) -> Path:
    """A rig name in ``sim/rigs`` (with or without .toml) or a path -> the file's path."""
    p = Path(name_or_path)
    if p.suffix == ".toml" and p.is_file():
        return p
    candidate = data_dir("sim") / "rigs" / (p.name if p.suffix == ".toml" else f"{p.name}.toml")
    if candidate.is_file() and len(p.parts) == 1:
        return candidate
    if p.exists():
        return check_input(p, "rig file")
    known = available_rigs()
    raise DataFileError(p, "rig", str(name_or_path), f"a rig file or one of: {', '.join(known)}"
                        + did_you_mean(str(name_or_path), known))


def available_rigs() -> list[str]:
    return sorted(x.stem for x in (data_dir("sim") / "rigs").glob("*.toml"))


class _Reader:
    """Typed access to a TOML table with DataFileErrors naming the dotted key."""

    def __init__(self, path, table: dict, prefix: str = ""):
        self.path, self.table, self.prefix = path, table, prefix

    def key(self, name: str) -> str:
        return f"{self.prefix}{name}"

    def fail(self, name: str, value, expected: str):
        raise DataFileError(self.path, self.key(name), value, expected)

    def sub(self, name: str, required: bool = True, keys=None) -> "_Reader":
        value = self.table.get(name)
        if value is None and not required:
            return _Reader(self.path, {}, f"{self.key(name)}.")
        if not isinstance(value, dict):
            self.fail(name, value, "a table")
        if keys is not None:
            check_keys(self.path, value, keys, f"{self.key(name)}.")
        return _Reader(self.path, value, f"{self.key(name)}.")

    def number(self, name: str, default=None, positive=False, rng: Range | None = None) -> float:
        value = self.table.get(name, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(name, value, "a number")
        if not math.isfinite(value):
            self.fail(name, value, "a finite number")
        if positive and value <= 0:
            self.fail(name, value, "a number > 0")
        rng = rng or RANGES.get(name)
        if rng is not None and rng.problem(value):
            self.fail(name, value, rng.expected())
        return float(value)

    def integer(self, name: str, default=None, rng: Range | None = None) -> int:
        value = self.table.get(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(name, value, "an integer")
        if rng is not None and rng.problem(value):
            self.fail(name, value, rng.expected())
        return value

    def string(self, name: str, choices=None, default=None) -> str:
        value = self.table.get(name, default)
        if not isinstance(value, str) or not value:
            self.fail(name, value, "a non-empty string")
        if choices is not None:
            check_choice(self.path, self.key(name), value, choices)
        return value

    def vector(self, name: str, n: int, default=None, increasing=False,
               rng: Range | None = None) -> tuple[float, ...]:
        value = self.table.get(name, default)
        if (not isinstance(value, list) or len(value) != n
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
            self.fail(name, value, f"a list of {n} numbers")
        if not all(math.isfinite(v) for v in value):
            self.fail(name, value, f"a list of {n} finite numbers")
        if rng is not None and any(rng.problem(v) for v in value):
            self.fail(name, value, f"a list of {n} numbers, each {rng.expected()}")
        if increasing and value[0] > value[1]:
            self.fail(name, value, "[lo, hi] with lo <= hi")
        return tuple(float(v) for v in value)


def _geometry(r: _Reader) -> JawGeometry:
    d = JawGeometry()
    mm = lambda name, default: tuple(v * MM for v in r.vector(name, 3, [v / MM for v in default],
                                                             rng=COORD_MM))
    try:
        geometry = JawGeometry(
            condyle_left_m=mm("condyle_left_mm", d.condyle_left_m),
            condyle_right_m=mm("condyle_right_mm", d.condyle_right_m),
            incisor_m=mm("incisor_mm", d.incisor_m),
            path_angle_rad=math.radians(r.number("path_angle_deg", math.degrees(d.path_angle_rad))),
            coupling_m_per_rad=r.number("coupling_mm_per_deg", d.coupling_m_per_rad / MM
                                        * math.pi / 180) * MM * 180 / math.pi,
        )
    except ValueError as exc:
        r.fail("condyle_left_mm", r.table.get("condyle_left_mm"), str(exc))
    if INCISOR_LEVER_MM.problem(geometry.incisor_lever_m / MM):
        r.fail("incisor_mm", r.table.get("incisor_mm", [v / MM for v in d.incisor_m]),
               f"a point whose distance from the condylar axis is {INCISOR_LEVER_MM.expected()} (it is "
               f"{geometry.incisor_lever_m / MM:.3g} mm)")
    return geometry


def _envelope(r: _Reader, geometry: JawGeometry) -> PoseEnvelope:
    iv = lambda name: r.vector(name, 2, increasing=True, rng=ENVELOPE_RANGES.get(name, COORD_MM))
    mm = lambda pair: tuple(v * MM for v in pair)
    closed, opened = iv("path_mm_closed"), iv("path_mm_open")
    return PoseEnvelope(
        hinge_rad=tuple(math.radians(v) for v in iv("hinge_deg")),
        lateral_m=mm(iv("lateral_mm")),
        path_lo_m=(closed[0] * MM, opened[0] * MM),
        path_hi_m=(closed[1] * MM, opened[1] * MM),
        normal_m=mm(iv("normal_mm")),
        throat_up_m=mm(iv("throat_up_mm")),
        throat_forward_m=mm(iv("throat_forward_mm")),
        geometry=geometry,
    )


def _linkage(r: _Reader, drives: str):
    kind = r.string("type", LINKAGE_TYPES)
    check_keys(r.path, r.table, LINKAGE_KEYS[kind], r.prefix)
    mm2 = lambda name: tuple(v * MM for v in r.vector(name, 2, rng=COORD_MM))
    length = lambda name: r.number(name, positive=True, rng=LENGTH_MM) * MM
    try:
        if kind == "direct":
            return linkages.Direct(r.number("ratio", 1.0))
        if kind == "lead_screw":
            return linkages.LeadScrew(length("lead_mm"))
        if kind == "horn_push_rod":
            if drives != "hinge":
                r.fail("type", kind, "horn_push_rod only for the hinge (use crank_slider)")
            return linkages.HornPushRod(mm2("servo_pivot_mm"), mm2("horn_tip_rest_mm"),
                                        mm2("lever_tip_rest_mm"))
        return linkages.CrankSlider(
            length("crank_mm"), length("rod_mm"),
            r.number("offset_mm", 0.0) * MM, math.radians(r.number("rest_angle_deg", 90.0)),
            r.number("value_sign", -1.0, rng=Range(-1.0, 1.0)))
    except ValueError as exc:
        if isinstance(exc, DataFileError):
            raise
        r.fail("type", kind, f"a valid {kind} geometry ({exc})")


def _servo(r: _Reader) -> ServoSpec:
    model = r.string("model")
    try:
        profile = get_profile(model)
    except UnknownProfileError as exc:
        from animajaw.profiles import available_profiles

        r.fail("model", model, f"a firmware profile ({exc}){did_you_mean(model, available_profiles())}")
    protocol = r.number("protocol", float(profile.protocol))
    if protocol != float(profile.protocol):
        r.fail("protocol", protocol, f"{float(profile.protocol)} (the protocol of {profile.key})")
    direction = r.integer("direction", 1)
    if direction not in (1, -1):
        r.fail("direction", direction, "+1 or -1")
    servo_id = r.integer("id")
    if not 0 <= servo_id <= 252:
        r.fail("id", servo_id, "a bus ID 0-252")
    eeprom = {}
    e = r.sub("eeprom", required=False)
    eeprom_names = [i.name for i in profile.items if i.eeprom]
    for name in e.table:
        value = e.integer(name)
        if not profile.has(name) or not profile.item(name).eeprom:
            e.fail(name, value, f"an EEPROM item of {profile.key}{did_you_mean(name, eeprom_names)}")
        item = profile.item(name)
        if not item.in_range(value):
            e.fail(name, value, f"{item.min}..{item.max} ({profile.key} {name})")
        eeprom[name] = value
    # The rig commands absolute positions inside the position limits, with the direction
    # applied by the host: the servo must be in (current-based) position mode, not reversed.
    mode = eeprom.get("operating_mode")
    if mode is not None and profile.operating_modes.get(mode) not in ("position",
                                                                      "current_based_position"):
        e.fail("operating_mode", mode, "a position mode ("
               + ", ".join(f"{v} {n}" for v, n in profile.operating_modes.items()
                           if n in ("position", "current_based_position")) + ")")
    if eeprom.get("drive_mode", 0) & 1:
        e.fail("drive_mode", eeprom["drive_mode"],
               "bit 0 (reverse) clear: set the servo's direction = -1 in the rig instead")
    span = profile.position_max_ticks - profile.position_min_ticks
    zero = r.integer("zero_offset_ticks", 0, Range(-span, span, "ticks"))
    return ServoSpec(servo_id, profile.key, profile, protocol, zero, direction, eeprom)


def _joint(r: _Reader) -> Joint:
    check_keys(r.path, r.table, JOINT_KEYS, r.prefix)
    drives = Channel(r.string("drives", CHANNELS))
    servo = _servo(r.sub("servo", keys=SERVO_KEYS))
    lo, hi = r.vector("limits_deg", 2, increasing=True, rng=ANGLE_DEG)
    joint = Joint(
        name=r.string("name"), drives=drives, servo=servo,
        linkage=_linkage(r.sub("linkage"), drives),
        limits_rad=(math.radians(lo), math.radians(hi)),
        velocity_limit_rad_s=math.radians(r.number("velocity_limit_deg_s", positive=True)),
        acceleration_limit_rad_s2=math.radians(r.number("acceleration_limit_deg_s2",
                                                        positive=True)),
        lead_s=_lead_s(r),
    )
    t_lo, t_hi = joint.limit_ticks()
    s_lo, s_hi = servo.position_limit_ticks()
    if t_lo < s_lo or t_hi > s_hi:
        r.fail("limits_deg", [lo, hi], f"joint limits inside the servo's position limits "
               f"{s_lo}..{s_hi} ticks (they map to {t_lo}..{t_hi})")
    if "velocity_limit" in servo.eeprom:
        servo_max = servo.profile.to_si("velocity_limit", servo.eeprom["velocity_limit"])
        if joint.velocity_limit_rad_s > servo_max:
            r.fail("velocity_limit_deg_s", math.degrees(joint.velocity_limit_rad_s),
                   f"at most the servo's velocity_limit ({math.degrees(servo_max):.1f} deg/s)")
    return joint


def _lead_s(r: _Reader) -> float | None:
    """The joint's ``[joints.response] lead_ms`` in seconds, None when it has no response table."""
    if r.table.get("response") is None:
        return None
    response = r.sub("response", keys=RESPONSE_KEYS)
    if "lead_ms" not in response.table:
        response.fail("lead_ms", None, f"the fitted lead, {LEAD_MS.expected()}")
    return response.number("lead_ms", rng=LEAD_MS) * 1e-3


def _check_reach(path, rig: Rig) -> None:
    """The whole envelope must map inside every joint's limits, and FK must invert IK."""
    q = rig.envelope_joint_range()
    for k, joint in enumerate(rig.joints):
        col = q[:, k]
        key = f"joints[{k}].limits_deg"
        if not np.all(np.isfinite(col)):
            raise DataFileError(path, f"joints[{k}].linkage", joint.linkage.kind,
                                "a linkage that reaches the whole envelope")
        lo, hi = joint.limits_rad
        if col.min() < lo - 1e-9 or col.max() > hi + 1e-9:
            raise DataFileError(path, key, [round(math.degrees(v), 3) for v in (lo, hi)],
                                f"limits covering the envelope ({math.degrees(col.min()):.2f}.."
                                f"{math.degrees(col.max()):.2f} deg)")
        grid = np.linspace(col.min(), col.max(), 201)
        back = joint.linkage.joint_from_value(joint.linkage.value_from_joint(grid))
        values = joint.linkage.value_from_joint(grid)
        if not (np.allclose(back, grid, atol=1e-9) and
                (np.all(np.diff(values) > 0) or np.all(np.diff(values) < 0))):
            raise DataFileError(path, f"joints[{k}].linkage", joint.linkage.kind,
                                "a linkage monotonic over the envelope (no dead centre)")


def load_rig(name_or_path) -> Rig:
    """Read and check a rig: a name in ``sim/rigs`` or a path. Raises DataFileError."""
    path = rig_path(name_or_path)
    data = read_toml(path, "rig file")
    check_keys(path, data, TOP_KEYS)
    r = _Reader(path, data)
    geometry = _geometry(r.sub("geometry", required=False, keys=GEOMETRY_KEYS))
    mechanism = _envelope(r.sub("envelope", keys=ENVELOPE_KEYS), geometry)
    joints_raw = data.get("joints")
    if not isinstance(joints_raw, list) or not joints_raw:
        r.fail("joints", joints_raw, "a non-empty array of [[joints]] tables")
    joints = []
    for k, table in enumerate(joints_raw):
        if not isinstance(table, dict):
            r.fail(f"joints[{k}]", table, "a table")
        joints.append(_joint(_Reader(path, table, f"joints[{k}].")))
    seen_ids, seen_channels, seen_names = set(), set(), set()
    for k, j in enumerate(joints):
        for seen, value, key in ((seen_ids, j.servo.servo_id, "servo.id"),
                                 (seen_channels, j.drives, "drives"), (seen_names, j.name, "name")):
            if value in seen:
                raise DataFileError(path, f"joints[{k}].{key}", value, "a value unique in the rig")
            seen.add(value)
    # A channel no joint drives must be pinned at rest by the mechanism envelope.
    coords_of = {"hinge": ("hinge_deg",), "tx": ("lateral_mm",),
                 "throat_up": ("throat_up_mm",), "throat_forward": ("throat_forward_mm",)}
    spans = {"hinge_deg": mechanism.hinge_rad, "lateral_mm": mechanism.lateral_m,
             "throat_up_mm": mechanism.throat_up_m, "throat_forward_mm": mechanism.throat_forward_m}
    for channel, (key,) in coords_of.items():
        if channel not in seen_channels and spans[key] != (0.0, 0.0):
            raise DataFileError(path, f"envelope.{key}", [v for v in spans[key]],
                                f"[0, 0]: no joint drives {channel}")
    if len({"ty", "tz"} & seen_channels) == 1:
        raise DataFileError(path, "joints", sorted(seen_channels),
                            "ty and tz driven together (the condylar path needs both)")
    if not {"ty", "tz"} & seen_channels and (
            mechanism.path_lo_m != (0.0, 0.0) or mechanism.path_hi_m != (0.0, 0.0)
            or mechanism.normal_m != (0.0, 0.0)):
        raise DataFileError(path, "envelope.path_mm_closed", "(non-zero path)",
                            "path and normal ranges [0, 0]: no joint drives ty or tz")
    try:
        envelope = mechanism.intersect(physiological_for(bool({"ty", "tz"} & seen_channels)))
    except ValueError as exc:
        raise DataFileError(path, "envelope", "(mechanism reach)",
                            f"an envelope overlapping the physiological one ({exc})") from None
    description = data.get("description", "")
    if not isinstance(description, str):
        r.fail("description", description, "a string")
    rig = Rig(name=r.string("name", default=path.stem), joints=tuple(joints), geometry=geometry,
              mechanism_envelope=mechanism, envelope=envelope, description=description,
              path=str(path))
    _check_reach(path, rig)
    return rig
