"""The pose envelope: the set of jaw poses that are allowed, and clamping into it.

A pose is described in *envelope coordinates*: six floats in :class:`Axis` order, the hinge,
the lateral shift (the pose's ``tx``), the position along the condylar path (``path``,
downward-forward), the offset normal to it (``normal``) and the two throat channels, each in
rad or m. The envelope bounds each of them; the path bounds grow linearly with the hinge
(forward translation comes with opening) and the lateral bounds may narrow linearly with it
(the border movements in the frontal plane close in towards the midline at wide opening), so
the allowed set is convex.

:data:`PHYSIOLOGICAL` holds the human figures of ``shared/reference/jaw-motion.md``. A rig's
mechanism envelope is intersected with it (:meth:`PoseEnvelope.intersect`). Clamping returns the
clamped pose and one :class:`Intervention` per bound that acted: nothing is clamped silently.

For the safety envelope the set is also mapped onto a box: ``params`` (the same axes) with the
lateral shift and the path position as fractions in [0, 1] of their allowed range at that
hinge, so a per-axis limiter that keeps each parameter in its interval keeps the pose in the
envelope. The per-tick conversions are scalar float math; ``translation_from_params`` is their
array twin (for sampling the whole box).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np

from animajaw.kinematics.geometry import JawGeometry
from animajaw.kinematics.pose import Channel, JawPose


class Axis(StrEnum):
    """An envelope coordinate (and the parameter of the box along it). The hinge, the lateral
    shift and the throat are the pose's own channels, under their names; ``path`` and
    ``normal`` are the sagittal translation turned onto the condylar path."""

    HINGE = Channel.HINGE.value
    TX = Channel.TX.value
    PATH = "path"
    NORMAL = "normal"
    THROAT_UP = Channel.THROAT_UP.value
    THROAT_FORWARD = Channel.THROAT_FORWARD.value


AXES: tuple[Axis, ...] = tuple(Axis)
#: Clamping below this (m or rad) is floating-point noise of the coordinate change: applied but
#: not reported as an intervention.
FLOAT_NOISE = 1e-12


#: what each stage of the safety envelope does to a command it changes (the run's summary)
STAGE_WORDS = {"pose": "clamped into the envelope",
               "rate": "held to the rig's speed and acceleration limits",
               "joint": "clamped to a joint limit", "servo": "clamped to a servo's position limit"}


@dataclass(frozen=True)
class Intervention:
    """One limit that changed a command.

    stage: "pose" (envelope), "rate" (velocity/acceleration limiter), "joint" (joint limit),
        "servo" (servo position limit).
    channel: the envelope axis (:class:`Axis`) or the joint concerned (e.g. "hinge", "jaw_hinge").
    limit: "min", "max", "rate", "unrealised" (the rig cannot move that channel) ...
    commanded / applied: the value before and after, in the axis' units (rad, m), the joint's
        (rad) or ticks.
    """

    stage: str
    channel: str
    limit: str
    commanded: float
    applied: float

    @property
    def amount(self) -> float:
        """applied - commanded, in the channel's units."""
        return self.applied - self.commanded

    def __str__(self) -> str:
        return (f"{self.stage}:{self.channel}:{self.limit} {self.commanded:.6g} -> "
                f"{self.applied:.6g}")


def _interval(name: str, pair) -> tuple[float, float]:
    lo, hi = (float(v) for v in pair)
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        raise ValueError(f"envelope {name}: expected finite [lo, hi] with lo <= hi, got {pair!r}")
    return lo, hi


@dataclass(frozen=True)
class PoseEnvelope:
    """Bounds of the allowed poses.

    hinge_rad, lateral_m, normal_m, throat_up_m, throat_forward_m: [lo, hi] intervals;
        ``lateral_m`` holds at the lowest hinge of ``hinge_rad``.
    path_lo_m / path_hi_m: lower / upper bound of the path coordinate s at the lowest and at the
        highest hinge of ``hinge_rad`` (linear in between): (at_hinge_lo, at_hinge_hi).
    lateral_open_m: the lateral [lo, hi] at the highest hinge (linear in between); None (the
        default) for ``lateral_m`` at every hinge.
    geometry: gives the path direction (path_angle_rad).
    Raises ValueError if an interval is empty or not finite.
    """

    hinge_rad: tuple[float, float]
    lateral_m: tuple[float, float]
    path_lo_m: tuple[float, float]
    path_hi_m: tuple[float, float]
    normal_m: tuple[float, float]
    throat_up_m: tuple[float, float]
    throat_forward_m: tuple[float, float]
    geometry: JawGeometry = JawGeometry()
    lateral_open_m: tuple[float, float] | None = None

    def __post_init__(self):
        for name in ("hinge_rad", "lateral_m", "normal_m", "throat_up_m", "throat_forward_m"):
            object.__setattr__(self, name, _interval(name, getattr(self, name)))
        for name in ("path_lo_m", "path_hi_m"):
            object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))
        for end in (0, 1):
            _interval(f"path at hinge {'lo' if end == 0 else 'hi'}",
                      (self.path_lo_m[end], self.path_hi_m[end]))
        open_ = self.lateral_m if self.lateral_open_m is None else self.lateral_open_m
        object.__setattr__(self, "lateral_open_m", _interval("lateral_open_m", open_))

    @property
    def mirror_symmetric(self) -> bool:
        """The lateral bounds are symmetric about 0 at every hinge (nothing else depends on
        the side), so the mirror image of an allowed pose is allowed."""
        return all(abs(lo + hi) <= 1e-12 for lo, hi in (self.lateral_m, self.lateral_open_m))

    # ---- coordinates (scalar: once per control tick) --------------------------------------
    @functools.cached_property
    def _sagittal(self) -> tuple[float, float, float, float]:
        """(y, z) of the path direction and of the path normal, as floats."""
        d, n = self.geometry.path_direction, self.geometry.path_normal
        return float(d[1]), float(d[2]), float(n[1]), float(n[2])

    def _frac(self, hinge_rad):
        lo, hi = self.hinge_rad
        return 0.0 if hi <= lo else (np.asarray(hinge_rad, dtype=float) - lo) / (hi - lo)

    def _frac_f(self, hinge_rad: float) -> float:
        lo, hi = self.hinge_rad
        return 0.0 if hi <= lo else (hinge_rad - lo) / (hi - lo)

    def path_bounds(self, hinge_rad):
        """(s_lo, s_hi) at ``hinge_rad`` (scalars or arrays), metres."""
        f = self._frac(hinge_rad)
        lo = self.path_lo_m[0] + (self.path_lo_m[1] - self.path_lo_m[0]) * f
        hi = self.path_hi_m[0] + (self.path_hi_m[1] - self.path_hi_m[0]) * f
        return lo, hi

    def lateral_bounds(self, hinge_rad):
        """(x_lo, x_hi) of the lateral shift at ``hinge_rad`` (scalars or arrays), metres."""
        f = self._frac(hinge_rad)
        lo = self.lateral_m[0] + (self.lateral_open_m[0] - self.lateral_m[0]) * f
        hi = self.lateral_m[1] + (self.lateral_open_m[1] - self.lateral_m[1]) * f
        return lo, hi

    def _bounds_f(self, hinge_rad: float) -> tuple[float, float, float, float]:
        """(x_lo, x_hi, s_lo, s_hi) at one hinge, floats (``lateral_bounds``, ``path_bounds``)."""
        f = self._frac_f(hinge_rad)
        x0, x1, xo0, xo1 = (*self.lateral_m, *self.lateral_open_m)
        p0, p1 = self.path_lo_m, self.path_hi_m
        return (x0 + (xo0 - x0) * f, x1 + (xo1 - x1) * f,
                p0[0] + (p0[1] - p0[0]) * f, p1[0] + (p1[1] - p1[0]) * f)

    def coords(self, pose: JawPose) -> list[float]:
        """The pose in envelope coordinates (:data:`AXES` order)."""
        dy, dz, ny, nz = self._sagittal
        _, ty, tz = t = pose.translation_m
        return [pose.hinge_rad, t[0], ty * dy + tz * dz, ty * ny + tz * nz, *pose.throat_m]

    def pose_from_coords(self, c) -> JawPose:
        dy, dz, ny, nz = self._sagittal
        h, x, s, n, up, fwd = c
        return JawPose(h, (x, s * dy + n * ny, s * dz + n * nz), (up, fwd))

    def params_lo_hi(self) -> tuple[np.ndarray, np.ndarray]:
        """Box of the parameters (:data:`AXES` order): (lo, hi) arrays."""
        lo = np.array([self.hinge_rad[0], 0.0, 0.0, self.normal_m[0],
                       self.throat_up_m[0], self.throat_forward_m[0]])
        hi = np.array([self.hinge_rad[1], 1.0, 1.0, self.normal_m[1],
                       self.throat_up_m[1], self.throat_forward_m[1]])
        return lo, hi

    def params_from_coords(self, c) -> list[float]:
        """Envelope coordinates (inside the envelope) -> parameters."""
        h, x, s, n, up, fwd = c
        x_lo, x_hi, s_lo, s_hi = self._bounds_f(h)
        return [h, _fraction(x, x_lo, x_hi), _fraction(s, s_lo, s_hi), n, up, fwd]

    def coords_from_params(self, p) -> list[float]:
        """Parameters -> envelope coordinates (floats; ``translation_from_params`` for arrays)."""
        h, lam, sigma, n, up, fwd = (float(v) for v in p)
        x_lo, x_hi, s_lo, s_hi = self._bounds_f(h)
        return [h, x_lo + lam * (x_hi - x_lo), s_lo + sigma * (s_hi - s_lo), n, up, fwd]

    def pose_from_params(self, params) -> JawPose:
        return self.pose_from_coords(self.coords_from_params(params))

    def translation_from_params(self, params):
        """Parameters (..., 6) -> (hinge (...), translation (..., 3), throat (..., 2)) arrays
        (the array twin of :meth:`coords_from_params` and :meth:`pose_from_coords`)."""
        p = np.asarray(params, dtype=float)
        h = p[..., 0]
        s_lo, s_hi = self.path_bounds(h)
        s = s_lo + p[..., 2] * (s_hi - s_lo)
        x_lo, x_hi = self.lateral_bounds(h)
        g = self.geometry
        t = s[..., None] * g.path_direction + p[..., 3][..., None] * g.path_normal
        t[..., 0] = x_lo + p[..., 1] * (x_hi - x_lo)
        return h, t, p[..., 4:6]

    # ---- checking and clamping ----------------------------------------------------------------
    def _limits_f(self, hinge_rad: float) -> list[tuple[float, float]]:
        """Each axis' [lo, hi] with the hinge at ``hinge_rad``."""
        x_lo, x_hi, s_lo, s_hi = self._bounds_f(hinge_rad)
        return [self.hinge_rad, (x_lo, x_hi), (s_lo, s_hi), self.normal_m, self.throat_up_m,
                self.throat_forward_m]

    def clamp_coords(self, c) -> tuple[list[float], list[Intervention]]:
        """The nearest-per-coordinate point inside the envelope and the bounds that acted.

        Hinge first, then the lateral and path coordinates within their bounds at the clamped
        hinge, and the other coordinates independently. NaN/inf are not handled here (see
        SafetyEnvelope)."""
        out: list[Intervention] = []
        clamped = []
        lo, hi = self.hinge_rad
        for axis, value, (lo, hi) in zip(AXES, c, self._limits_f(min(max(c[0], lo), hi))):
            v = min(max(value, lo), hi)
            # changes below FLOAT_NOISE (rounding of the coordinate change) are not reported
            if abs(v - value) > FLOAT_NOISE:
                limit = "unrealised" if hi - lo <= 1e-12 else ("min" if value < lo else "max")
                out.append(Intervention("pose", axis, limit, value, v))
            clamped.append(v)
        return clamped, out

    def clamp(self, pose: JawPose) -> tuple[JawPose, list[Intervention]]:
        """:meth:`clamp_coords` for a pose: the clamped pose (``pose`` itself when inside)."""
        c = self.coords(pose)
        clamped, out = self.clamp_coords(c)
        return (pose, out) if clamped == c else (self.pose_from_coords(clamped), out)

    def violations(self, pose: JawPose, tol=0.0) -> list[str]:
        """The bounds ``pose`` exceeds by more than ``tol``: a scalar (rad and m alike) or one
        value per axis (:data:`AXES` order)."""
        tols = np.broadcast_to(np.asarray(tol, dtype=float), (6,))
        c = self.coords(pose)
        bad = []
        for axis, value, (lo, hi), tol_k in zip(AXES, c, self._limits_f(c[0]), tols):
            if value < lo - tol_k:
                bad.append(f"{axis} {value:.6g} < {lo:.6g}")
            elif value > hi + tol_k:
                bad.append(f"{axis} {value:.6g} > {hi:.6g}")
        return bad

    def contains(self, pose: JawPose, tol: float = 1e-12) -> bool:
        return not self.violations(pose, tol)

    # ---- combining ----------------------------------------------------------------------------
    def intersect(self, other: "PoseEnvelope") -> "PoseEnvelope":
        """The poses allowed by both (geometry of ``self``).

        The path and lateral bounds of the result are linear in the hinge between the chords of
        the two envelopes' bounds at the new hinge ends; since the lower bound of the
        intersection is convex and the upper concave, the chords lie inside: the result is a
        (possibly slightly smaller) subset of the true intersection. Raises ValueError if it is
        empty.
        """
        def meet(a, b):
            return max(a[0], b[0]), min(a[1], b[1])

        hinge = meet(self.hinge_rad, other.hinge_rad)
        _interval("hinge_rad (intersection)", hinge)

        def chords(bounds):
            ends = [meet(bounds(self, h), bounds(other, h)) for h in hinge]
            return [tuple(float(e[i]) for e in ends) for i in (0, 1)]

        path_lo, path_hi = chords(PoseEnvelope.path_bounds)
        lateral_lo, lateral_hi = chords(PoseEnvelope.lateral_bounds)
        return replace(
            self,
            hinge_rad=hinge,
            lateral_m=(lateral_lo[0], lateral_hi[0]),
            lateral_open_m=(lateral_lo[1], lateral_hi[1]),
            path_lo_m=path_lo,
            path_hi_m=path_hi,
            normal_m=meet(self.normal_m, other.normal_m),
            throat_up_m=meet(self.throat_up_m, other.throat_up_m),
            throat_forward_m=meet(self.throat_forward_m, other.throat_forward_m),
        )

    def corners(self) -> np.ndarray:
        """The 64 corners of the parameter box, (64, 6)."""
        lo, hi = self.params_lo_hi()
        grid = np.array(np.meshgrid(*[[0, 1]] * 6, indexing="ij")).reshape(6, -1).T
        return lo + grid * (hi - lo)


def _fraction(value, lo, hi) -> float:
    """Where ``value`` lies in [lo, hi] as a fraction; 0.5 for a (numerically) empty width."""
    width = hi - lo
    return 0.5 if width <= 1e-12 else (value - lo) / width


def _deg(v: float) -> float:
    return math.radians(v)


#: The human envelope (shared/reference/jaw-motion.md): hinge 0-37 deg; lateral +-10 mm with the
#: teeth together, where lateral excursion is measured, narrowing to +-4 mm at 37 deg (the
#: border movements in the frontal plane, Posselt's envelope, close in towards the midline at
#: maximum opening; the skin cannot follow the full +-10 mm at wide opening either, see
#: docs/design-notes.md);
#: along the condylar path from 1 mm retruded to 9 mm protruded with the mouth closed; with
#: opening both bounds move forward (translation comes with opening and reaches about 12-20 mm
#: at full opening), the rearmost position to 12.2 mm and the foremost to 20 mm at 37 deg, so the
#: natural coupled opening of JawGeometry (13 mm at 37 deg) keeps a nearly constant place in the
#: band; 1.5 mm off the path; throat up to 18 mm up and 15 mm forward (a margin over the
#: 10-15 / 7-12 mm of a swallow), 3 mm the other way.
PHYSIOLOGICAL = PoseEnvelope(
    hinge_rad=(0.0, _deg(37.0)),
    lateral_m=(-0.010, 0.010),
    lateral_open_m=(-0.004, 0.004),
    path_lo_m=(-0.001, 0.0122),
    path_hi_m=(0.009, 0.020),
    normal_m=(-0.0015, 0.0015),
    throat_up_m=(-0.003, 0.018),
    throat_forward_m=(-0.003, 0.015),
)


def physiological_for(realises_path: bool) -> PoseEnvelope:
    """The human envelope to intersect a rig's reach with. A rig that cannot translate the jaw
    along the condylar path (no ty/tz joints) keeps its hinge, lateral and throat limits but not
    the path bounds: its jaw stays on the hinge axis, and the coupling bounds (which demand
    translation at wide opening) would otherwise forbid any real opening."""
    if realises_path:
        return PHYSIOLOGICAL
    return replace(PHYSIOLOGICAL, path_lo_m=(-1.0, -1.0), path_hi_m=(1.0, 1.0),
                   normal_m=(-1.0, 1.0))
