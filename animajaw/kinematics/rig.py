"""The rig: the servos of a physical jaw, what each drives through which linkage, and the
inverse / forward kinematics between jaw poses and servo ticks.

Chain (per joint): pose channel value --linkage--> joint angle (rad from rest)
--direction, zero offset, firmware profile--> goal ticks; and back for read-back ticks.
``goal_ticks = centre + zero_offset_ticks + direction * joint_rad / rad_per_tick`` with the
centre and the tick size taken from the servo's firmware profile.

Each joint drives one pose channel (:class:`~animajaw.kinematics.pose.Channel`). A channel no
joint drives stays at rest (0) in forward kinematics; the rig's envelope pins it to 0, so
commands for it are clamped and reported.

Round trip (tested over a dense grid of each shipped rig's envelope and hypothesis samples):
FK(IK(pose)) returns the pose within 1e-9 rad / 1e-9 m; through integer goal ticks the hinge
comes back within 0.6 of a servo tick (the push-rods gear it down) and translations within
0.03 mm.

Built and checked by :func:`animajaw.kinematics.rigfile.load_rig`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Mapping

import numpy as np

from animajaw.kinematics.envelope import PoseEnvelope
from animajaw.kinematics.geometry import JawGeometry
from animajaw.kinematics.pose import CHANNELS, Channel, JawPose

if TYPE_CHECKING:  # the profile package reads files; the kinematics only use its values
    from animajaw.profiles import Profile


@dataclass(frozen=True)
class ServoSpec:
    """One servo on the bus.

    servo_id: bus ID. model: firmware profile key. protocol: 1.0 or 2.0 (must match the profile).
    zero_offset_ticks: ticks from the profile's centre at the joint's rest position.
    direction: +1 if a positive joint angle increases ticks, -1 otherwise.
    eeprom: EEPROM settings the rig needs, item name -> raw value (e.g. operating_mode,
        min_position_limit, max_position_limit, drive_mode, return_delay_time); the controller
        checks or writes them.
    """

    servo_id: int
    model: str
    profile: "Profile"
    protocol: float
    zero_offset_ticks: int = 0
    direction: int = 1
    eeprom: Mapping[str, int] = field(default_factory=dict)

    def position_limit_ticks(self) -> tuple[int, int]:
        """The servo's allowed goal range: the profile's position range narrowed by the EEPROM
        position limit items (Min/Max Position Limit, or AX CW/CCW Angle Limit) when given."""
        lo, hi = self.profile.position_min_ticks, self.profile.position_max_ticks
        goal = self.profile.item("goal_position") if self.profile.has("goal_position") else None
        if goal is not None:
            if goal.limit_min_item and goal.limit_min_item in self.eeprom:
                lo = max(lo, int(self.eeprom[goal.limit_min_item]))
            if goal.limit_max_item and goal.limit_max_item in self.eeprom:
                hi = min(hi, int(self.eeprom[goal.limit_max_item]))
        return lo, hi


@dataclass(frozen=True)
class Joint:
    """One servo and the pose channel it drives.

    limits_rad: joint-angle range (rad from rest). velocity_limit_rad_s,
    acceleration_limit_rad_s2: limits on the joint angle's rate, per joint.
    linkage: an object of :mod:`animajaw.kinematics.linkages` (joint_from_value/value_from_joint).
    lead_s: how long the read-back trails the command beyond the control loop's own hold of a
        goal (the servo's response; ``[joints.response] lead_ms``), None where never measured.
    """

    name: str
    drives: Channel
    servo: ServoSpec
    linkage: object
    limits_rad: tuple[float, float]
    velocity_limit_rad_s: float
    acceleration_limit_rad_s2: float
    lead_s: float | None = None

    @property
    def channel_index(self) -> int:
        return Channel(self.drives).index

    def ticks_float(self, joint_rad):
        """Unrounded ticks for ``joint_rad`` (scalar or array)."""
        p = self.servo.profile
        return (p.position_center_ticks + self.servo.zero_offset_ticks
                + self.servo.direction * np.asarray(joint_rad, dtype=float) / p.rad_per_tick)

    @functools.cached_property
    def _tick_scale(self) -> tuple[int, int, float]:
        """(the tick at the joint's rest: the profile's centre plus the zero offset, direction,
        rad per tick)."""
        p = self.servo.profile
        return p.position_center_ticks + self.servo.zero_offset_ticks, self.servo.direction, p.rad_per_tick

    def ticks_of(self, joint_rad: float) -> tuple[float, int]:
        """(unrounded ticks, goal ticks) for one joint angle (a finite float): the profile's
        rounding (``Profile.rad_to_ticks``: to the nearest tick, half to even) in scalar math, as
        the safety envelope needs it every tick."""
        base, direction, rad_per_tick = self._tick_scale
        steps = direction * joint_rad / rad_per_tick
        return base + steps, base + round(steps)

    def goal_ticks(self, joint_rad: float) -> int:
        """Goal ticks for ``joint_rad``, rounded by the profile (ValueError on NaN/inf)."""
        joint_rad = float(joint_rad)
        if not math.isfinite(joint_rad):
            raise ValueError(f"joint {self.name}: angle {joint_rad!r} is not finite")
        return self.ticks_of(joint_rad)[1]

    def joint_from_ticks(self, ticks):
        """Joint angle (rad) from ticks (scalar or array)."""
        angle = self.servo.profile.ticks_to_rad(np.asarray(ticks) - self.servo.zero_offset_ticks)
        return self.servo.direction * angle

    def limit_ticks(self) -> tuple[int, int]:
        """The joint limits in ticks, rounded inward: (lowest, highest) tick."""
        a, b = sorted(float(v) for v in self.ticks_float(np.array(self.limits_rad)))
        return math.ceil(a - 1e-9), math.floor(b + 1e-9)

    @property
    def rad_per_tick(self) -> float:
        return self.servo.profile.rad_per_tick

    def velocity_limit_raw(self, item: str = "profile_velocity") -> int:
        """The joint's velocity limit as the raw value of a velocity register of its servo
        (e.g. X-series Profile Velocity or Velocity Limit, AX Moving Speed), via the profile's
        units. ValueError if the register cannot hold it or has no velocity unit."""
        profile = self.servo.profile
        if profile.item(item).unit != "velocity":
            raise ValueError(f"{profile.key}.{item} is not a velocity register")
        return profile.from_si(item, self.velocity_limit_rad_s)


@dataclass(frozen=True)
class Rig:
    """A physical jaw: joints, the jaw geometry, and its envelope.

    mechanism_envelope: what the mechanism can reach (from the rig file).
    envelope: mechanism_envelope intersected with the physiological envelope: the poses the
        safety envelope lets through.
    """

    name: str
    joints: tuple[Joint, ...]
    geometry: JawGeometry
    mechanism_envelope: PoseEnvelope
    envelope: PoseEnvelope
    description: str = ""
    path: str = ""

    def joint(self, name: str) -> Joint:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(f"rig {self.name}: no joint {name!r} (has {[j.name for j in self.joints]})")

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def servo_ids(self) -> tuple[int, ...]:
        return tuple(j.servo.servo_id for j in self.joints)

    @property
    def realised_channels(self) -> tuple[str, ...]:
        return tuple(j.drives for j in self.joints)

    # ---- kinematics on arrays -----------------------------------------------------------------
    def ik_array(self, pose_array) -> np.ndarray:
        """Poses (..., 6), channels in :data:`CHANNELS` order -> joint angles (..., J), rad.
        NaN where a linkage cannot reach."""
        p = np.asarray(pose_array, dtype=float)
        cols = [j.linkage.joint_from_value(p[..., j.channel_index]) for j in self.joints]
        return np.stack(cols, axis=-1) if cols else np.zeros(p.shape[:-1] + (0,))

    def fk_array(self, joint_rad) -> np.ndarray:
        """Joint angles (..., J) -> poses (..., 6); channels no joint drives are 0."""
        q = np.asarray(joint_rad, dtype=float)
        out = np.zeros(q.shape[:-1] + (len(CHANNELS),))
        for k, j in enumerate(self.joints):
            out[..., j.channel_index] = j.linkage.value_from_joint(q[..., k])
        return out

    def ticks_array(self, joint_rad) -> np.ndarray:
        """Joint angles (..., J) -> unrounded ticks (..., J)."""
        q = np.asarray(joint_rad, dtype=float)
        return np.stack([j.ticks_float(q[..., k]) for k, j in enumerate(self.joints)], axis=-1)

    def joints_from_ticks_array(self, ticks) -> np.ndarray:
        """Ticks (..., J) in joint order -> joint angles (..., J)."""
        t = np.asarray(ticks, dtype=float)
        return np.stack([j.joint_from_ticks(t[..., k]) for k, j in enumerate(self.joints)], axis=-1)

    # ---- kinematics on poses ------------------------------------------------------------------
    def ik(self, pose: JawPose) -> dict[str, float]:
        """Inverse kinematics: pose -> joint name -> joint angle (rad). No limits applied (use
        :class:`animajaw.kinematics.safety.SafetyEnvelope` for commands)."""
        q = self.ik_array(pose.as_array())
        return {j.name: float(q[k]) for k, j in enumerate(self.joints)}

    def fk(self, joint_rad: Mapping[str, float]) -> JawPose:
        """Forward kinematics: joint name -> angle (rad) -> pose."""
        q = np.array([joint_rad[j.name] for j in self.joints], dtype=float)
        return JawPose.from_array(self.fk_array(q))

    def goal_ticks(self, pose: JawPose) -> dict[int, int]:
        """Pose -> servo ID -> goal ticks, unlimited (for tests and tools; commands go through
        the safety envelope)."""
        q = self.ik(pose)
        return {j.servo.servo_id: j.goal_ticks(q[j.name]) for j in self.joints}

    def pose_from_ticks(self, ticks_by_id: Mapping[int, int]) -> JawPose:
        """Read-back ticks (servo ID -> ticks) -> the pose the servos really hold (FK).
        Raises KeyError naming a missing servo ID. (Scalar math: the control loop calls it
        every tick; the same formulas as :meth:`joint_from_ticks` and :meth:`fk`.)"""
        out = [0.0] * len(CHANNELS)
        for j, (sid, channel, offset, direction, center, rad_per_tick) in zip(self.joints, self._tick_chain):
            if sid not in ticks_by_id:
                raise KeyError(f"rig {self.name}: no ticks for servo {sid} ({j.name})")
            q = direction * ((float(ticks_by_id[sid]) - offset - center) * rad_per_tick)
            out[channel] = j.linkage.value_from_joint_f(q)
        return JawPose(out[0], (out[1], out[2], out[3]), (out[4], out[5]))

    def ik_values(self, values) -> list[float]:
        """:meth:`ik_array` for one pose given as 6 floats (a list), with scalar math: joint
        angles in joint order, NaN where a linkage cannot reach."""
        return [j.linkage.joint_from_value_f(values[c]) for j, c in zip(self.joints, self._channels)]

    @functools.cached_property
    def _channels(self) -> tuple[int, ...]:
        return tuple(j.channel_index for j in self.joints)

    @functools.cached_property
    def _tick_chain(self) -> tuple[tuple, ...]:
        """Per joint: (servo ID, channel, zero offset, direction, centre tick, rad per tick)."""
        return tuple((j.servo.servo_id, j.channel_index, j.servo.zero_offset_ticks, j.servo.direction,
                      j.servo.profile.position_center_ticks, j.servo.profile.rad_per_tick) for j in self.joints)

    def envelope_joint_range(self, samples: int = 9) -> np.ndarray:
        """Joint angles over the envelope: (K, J) at the corners and a grid of the parameter
        box (the extremes of these monotone linkages lie at corners; the grid is a check)."""
        env = self.envelope
        lo, hi = env.params_lo_hi()
        axes = [np.linspace(a, b, samples if b > a else 1) for a, b in zip(lo, hi)]
        # a full 6-D grid is large; use the corners plus a grid over hinge and path fraction
        # crossed with the other channels' ends.
        grid = np.array(np.meshgrid(*[ax if i in (0, 2) else ax[[0, -1]]
                                      for i, ax in enumerate(axes)], indexing="ij"))
        params = np.concatenate([grid.reshape(6, -1).T, env.corners()])
        h, t, th = env.translation_from_params(params)
        poses = np.column_stack([h, t, th])
        return self.ik_array(poses)
