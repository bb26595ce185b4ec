"""A time-sampled jaw trajectory: time, hinge angle, translation and the throat channel."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from animajaw.kinematics.pose import JawPose
from animajaw.motions.ops import blend_duration, blend_matrix, rate_limit_matrix, resample_matrix

#: The sample rate of motions made here (parametric motions, keyframes, scenes) unless told, Hz.
DEFAULT_RATE_HZ = 200.0


@dataclass(frozen=True)
class Trajectory:
    """Samples of a jaw motion.

    t_s: (N,) strictly increasing times, seconds.
    hinge_rad: (N,) hinge angle, positive opens.
    translation_m: (N, 3) lower-jaw translation in the head frame, metres.
    throat_m: (N, 2) Adam's apple (up, forward), metres.
    meta: free-form description (motion name, parameters, phase labels...).
    """

    t_s: np.ndarray
    hinge_rad: np.ndarray
    translation_m: np.ndarray
    throat_m: np.ndarray
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        t = np.asarray(self.t_s, dtype=float).reshape(-1)
        n = t.size
        h = np.asarray(self.hinge_rad, dtype=float).reshape(n)
        tr = np.asarray(self.translation_m, dtype=float).reshape(n, 3)
        th = np.asarray(self.throat_m, dtype=float).reshape(n, 2)
        if n == 0:
            raise ValueError("Trajectory: needs at least one sample")
        if n > 1 and not np.all(np.diff(t) > 0):
            raise ValueError("Trajectory: t_s must be strictly increasing")
        for name, arr in (("t_s", t), ("hinge_rad", h), ("translation_m", tr), ("throat_m", th)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        # the samples as (N, 6) rows, for pose_at
        rows = np.column_stack([h, tr, th])
        rows.setflags(write=False)
        object.__setattr__(self, "_rows", rows)

    def __len__(self) -> int:
        return self.t_s.size

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    def parts(self) -> tuple:
        """The motion's parts as (name, start_s, end_s, kind) entries, as ``meta["parts"]``
        lists them (a sequence, a scene); a single motion of a known kind (``meta["kind"]``)
        is one part over the whole trajectory, so whatever shows it (the render's skin mode)
        knows what it is, whatever its file is called."""
        meta = self.meta or {}
        if meta.get("parts"):
            return tuple(meta["parts"])
        if meta.get("kind"):
            name = str(meta.get("motion", meta["kind"]))
            return ((name, float(self.t_s[0]), float(self.t_s[-1]), str(meta["kind"])),)
        return ()

    def pose(self, i: int) -> JawPose:
        """The i-th sample as a JawPose."""
        return JawPose(self.hinge_rad[i], tuple(self.translation_m[i]), tuple(self.throat_m[i]))

    def poses(self) -> list[JawPose]:
        return [self.pose(i) for i in range(len(self))]

    def pose_at(self, t_s: float) -> JawPose:
        """Linear interpolation between samples; held constant outside the sampled span:
        ``np.interp`` of each channel, to the bit (the same operations in the same order, in
        floats, once for all six channels: the control loop takes one pose every tick, where
        six np.interp calls would each copy a strided column)."""
        t, x = self.t_s, float(t_s)
        if x != x:  # NaN: as np.interp
            return JawPose.from_values([np.interp(x, t, c) for c in self._rows.T])
        j = int(t.searchsorted(x, side="right")) - 1  # t[j] <= x < t[j + 1]
        if j < 0:
            return JawPose.from_values(self._rows[0].tolist())
        if j >= t.size - 1 or t[j] == x:
            return JawPose.from_values(self._rows[j].tolist())
        x0, x1 = t[j].item(), t[j + 1].item()
        values = []
        for a, b in zip(*self._rows[j:j + 2].tolist()):
            slope = (b - a) / (x1 - x0)
            v = slope * (x - x0) + a
            if v != v:  # a non-finite slope: np.interp tries from the other end
                v = slope * (x - x1) + b
                if v != v and a == b:
                    v = a
            values.append(v)
        return JawPose.from_values(values)

    def as_matrix(self) -> np.ndarray:
        """(N, 7): t, hinge, tx, ty, tz, throat_up, throat_forward."""
        return np.column_stack([self.t_s, self.hinge_rad, self.translation_m, self.throat_m])

    # ---- operations (additive; see animajaw.motions.ops) -------------------------------------
    @property
    def values(self) -> np.ndarray:
        """(N, 6): hinge, tx, ty, tz, throat_up, throat_forward."""
        return np.column_stack([self.hinge_rad, self.translation_m, self.throat_m])

    @classmethod
    def from_values(cls, t_s, values, meta: dict | None = None) -> "Trajectory":
        """Build from times (N,) and (N, 6) channel values."""
        v = np.asarray(values, dtype=float).reshape(-1, 6)
        return cls(t_s, v[:, 0], v[:, 1:4], v[:, 4:6], dict(meta or {}))

    @property
    def sample_rate_hz(self) -> float | None:
        """The rate of evenly spaced samples, or None if uneven (or a single sample)."""
        if len(self) < 2:
            return None
        d = np.diff(self.t_s)
        return float(1.0 / d[0]) if np.max(np.abs(d - d[0])) <= 1e-9 * max(1.0, d[0]) else None

    def resample(self, rate_hz: float) -> "Trajectory":
        """Linearly resampled at ``rate_hz`` (any control rate) over the same span."""
        t, v = resample_matrix(self.t_s, self.values, rate_hz)
        return Trajectory.from_values(t, v, {**self.meta, "rate_hz": rate_hz})

    def limit_rates(self, max_velocity, max_acceleration) -> "Trajectory":
        """Each channel's velocity/acceleration limited (per channel: scalar, 6 values or a
        mapping like {"hinge_rad": 2.0}). Needs even samples (resample first)."""
        v = rate_limit_matrix(self.t_s, self.values, max_velocity, max_acceleration)
        return Trajectory.from_values(self.t_s, v, self.meta)

    def blend_from(self, start: JawPose, duration_s: float | None = None,
                   rate_hz: float | None = None) -> "Trajectory":
        """Starting from ``start`` (wherever the jaw is): a minimum-jerk move to the first pose
        (duration from the distance if not given), then this trajectory, shifted later by the
        blend. Sampled at ``rate_hz`` (default: this trajectory's rate, else DEFAULT_RATE_HZ)."""
        first = self.pose(0)
        dur = blend_duration(start, first) if duration_s is None else float(duration_s)
        if dur <= 0:
            return self
        rate = rate_hz or self.sample_rate_hz or DEFAULT_RATE_HZ
        tb, vb = blend_matrix(start, first, dur, rate)
        t = np.concatenate([self.t_s[0] + tb, self.t_s + dur])
        v = np.concatenate([vb, self.values])
        return Trajectory.from_values(t, v, {**self.meta, "blend_in_s": dur})

    def then(self, other: "Trajectory") -> "Trajectory":
        """This trajectory followed by ``other`` (its times shifted to start one sample period
        after this one ends)."""
        gap = (1.0 / self.sample_rate_hz) if self.sample_rate_hz else 1e-3
        t = np.concatenate([self.t_s, other.t_s - other.t_s[0] + self.t_s[-1] + gap])
        v = np.concatenate([self.values, other.values])
        return Trajectory.from_values(t, v, self.meta)
