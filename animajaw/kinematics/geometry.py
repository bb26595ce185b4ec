"""Jaw geometry as data: condyle points, incisor point, and the condylar path.

All points are in the head frame of :mod:`animajaw.kinematics.pose` (metres; origin mid-condyles,
+x to the subject's left, +y up, +z forward). The lower jaw is a rigid body moved by
:func:`animajaw.kinematics.pose.lower_jaw_transform` about the condylar axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from animajaw.kinematics.pose import JawPose, apply_transform, lower_jaw_transform


@dataclass(frozen=True)
class JawGeometry:
    """Landmarks of the lower jaw at rest (mouth closed, teeth in occlusion).

    condyle_left_m / condyle_right_m: the two condyle centres; the hinge axis runs through them
        (the pose convention puts their midpoint at the origin and the axis along +x).
    incisor_m: the lower incisal point. The default lies 97 mm from the condylar axis
        (40 mm below, 88 mm in front), the usual adult lever.
    path_angle_rad: inclination of the condylar path below the forward (+z) axis; the condyles
        slide down and forward along it as the mouth opens (35-45 deg; default 40 deg).
    coupling_m_per_rad: forward condylar translation along the path per radian of hinge in a
        natural (coupled) opening; the default gives 13 mm at 37 deg.
    """

    condyle_left_m: tuple[float, float, float] = (0.050, 0.0, 0.0)
    condyle_right_m: tuple[float, float, float] = (-0.050, 0.0, 0.0)
    incisor_m: tuple[float, float, float] = (0.0, -0.040, 0.088)
    path_angle_rad: float = math.radians(40.0)
    coupling_m_per_rad: float = 0.013 / math.radians(37.0)

    def __post_init__(self):
        for name in ("condyle_left_m", "condyle_right_m", "incisor_m"):
            value = tuple(float(v) for v in getattr(self, name))
            if len(value) != 3 or not all(math.isfinite(v) for v in value):
                raise ValueError(f"JawGeometry.{name}: expected 3 finite numbers, got {value!r}")
            object.__setattr__(self, name, value)
        axis = np.subtract(self.condyle_left_m, self.condyle_right_m)
        if np.linalg.norm(axis[1:]) > 1e-9 * max(np.linalg.norm(axis), 1e-12) or axis[0] <= 0:
            raise ValueError("JawGeometry: the condyles must lie on the +x axis (left at +x)")

    @property
    def pivot_m(self) -> np.ndarray:
        """Midpoint of the condyles (the hinge pivot), (3,)."""
        return (np.asarray(self.condyle_left_m) + np.asarray(self.condyle_right_m)) / 2.0

    @property
    def incisor_lever_m(self) -> float:
        """Distance of the incisal point from the condylar axis, metres."""
        rel = np.asarray(self.incisor_m) - self.pivot_m
        return float(math.hypot(rel[1], rel[2]))

    @property
    def path_direction(self) -> np.ndarray:
        """Unit vector of the condylar path, downward-forward: (0, -sin a, cos a)."""
        a = self.path_angle_rad
        return np.array([0.0, -math.sin(a), math.cos(a)])

    @property
    def path_normal(self) -> np.ndarray:
        """Unit vector normal to the path in the sagittal plane, upward-forward."""
        a = self.path_angle_rad
        return np.array([0.0, math.cos(a), math.sin(a)])

    def coupled_translation_m(self, hinge_rad: float) -> tuple[float, float, float]:
        """The translation of a natural opening by ``hinge_rad``: along the path, growing
        linearly with the hinge (none for hinge <= 0)."""
        s = self.coupling_m_per_rad * max(float(hinge_rad), 0.0)
        return tuple(float(v) for v in s * self.path_direction)

    def transform(self, pose: JawPose) -> np.ndarray:
        """4x4 transform carrying lower-jaw points from rest to ``pose``."""
        return lower_jaw_transform(pose, self.pivot_m)

    def points_at(self, pose: JawPose, points_m) -> np.ndarray:
        """Lower-jaw points (N, 3) at rest -> their positions at ``pose``."""
        return apply_transform(self.transform(pose), np.atleast_2d(points_m))

    def incisor_at(self, pose: JawPose) -> np.ndarray:
        """Position of the lower incisal point at ``pose``, (3,) metres."""
        return self.points_at(pose, self.incisor_m)[0]

    def incisal_opening_m(self, pose: JawPose) -> float:
        """Vertical incisal opening (gape): how far the incisal point has dropped below its
        rest height, metres (positive = open)."""
        return float(self.incisor_m[1] - self.incisor_at(pose)[1])

    def hinge_for_opening(self, opening_m: float, coupled: bool = True) -> float:
        """Hinge angle (rad) giving an incisal opening of ``opening_m`` (>= 0), with the
        coupled translation if ``coupled``. Raises ValueError beyond 60 degrees."""
        def gape(h: float) -> float:
            t = self.coupled_translation_m(h) if coupled else (0.0, 0.0, 0.0)
            return self.incisal_opening_m(JawPose(h, t)) - opening_m

        if opening_m <= 0.0:
            return 0.0
        hi = math.radians(60.0)
        if gape(hi) < 0.0:
            raise ValueError(f"incisal opening {opening_m * 1e3:.1f} mm is beyond a 60 deg hinge")
        from scipy.optimize import brentq  # here: the command line starts without scipy

        return float(brentq(gape, 0.0, hi, xtol=1e-12))

    def coupled_pose(self, hinge_rad: float, lateral_m: float = 0.0,
                     throat_m: tuple[float, float] = (0.0, 0.0)) -> JawPose:
        """A natural pose: hinge plus its coupled path translation and a lateral shift."""
        t = self.coupled_translation_m(hinge_rad)
        return JawPose(hinge_rad, (lateral_m, t[1], t[2]), throat_m)
