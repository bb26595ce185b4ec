"""The bake's samples: where in the pose envelope they lie, and how each is brought to rest.

Where: every channel the skin responds to (hinge, the jaw's three translations, the throat's
two), inside the envelope's own coupled bounds: a scrambled Sobol sequence in the envelope's
parameter box (``PoseEnvelope.params_lo_hi``: hinge, the lateral and path fractions of the
bounds at that hinge, the offset normal to the path, throat up and forward), each coordinate
mapped through the Chebyshev density u -> (1 - cos(pi u)) / 2, so the samples crowd towards
the faces and corners of the envelope, where a fitted model has least support from inside.
Sample 0 is the rest pose. In chewing mode the hinge stops at ``CHEWING_MAX_HINGE_RAD``.

How: rest states are not unique (at the lip edges and the mouth's corners two can hold at one
pose), so a sample is not solved from a cold guess: it is reached as an animation opening
straight to it from rest reaches it, walked from the rest state along the straight line in
equal steps of at most ``WalkSteps`` per channel, each step warm-started from the last (the
previous free nodes moved by their anchors' motion) and brought to rest at the animation's
tolerance, the sample itself at the bake's tight tolerance. That makes a sample's state a
function of its pose alone, as a pose-space model needs. (docs/design-notes.md: why not walks
from neighbouring samples, or several samples on one walk.)

Pure numerics: the wall-clock time of a walk comes from an injected ``clock``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from animajaw.kinematics.envelope import PoseEnvelope
from animajaw.kinematics.pose import JawPose
from animajaw.skin.model import CHEWING_MAX_HINGE_RAD, SkinModel
from animajaw.skin.modes import SkinMode
from animajaw.skin.solver_newton import NewtonSolver

#: The pose as the bake sees it: ``JawPose.as_array`` order.
CHANNELS = ("hinge_rad", "tx_m", "ty_m", "tz_m", "throat_up_m", "throat_forward_m")
#: The animation's rest tolerance (SkinSimulator's default) for the steps of a walk.
WALK_TOL_N = 1e-5
#: The samples' own tolerance: a hundredth of what a frame needs (a residual of 1e-7 N moves a
#: node by well under a micrometre against its anchor springs; 1e-8 N is below what the line
#: search can resolve at some poses: it stopped at 1.1e-8 N on one, measured).
SAMPLE_TOL_N = 1e-7


@dataclass(frozen=True)
class WalkSteps:
    """The largest change of each channel between two solves of a walk (rad, m, m). The
    defaults are a little under what the default scene moves in one frame at 30 fps (2.5
    degrees, 1.3 mm, 2.7 mm)."""

    hinge_rad: float = math.radians(2.0)
    translation_m: float = 1.0e-3
    throat_m: float = 2.0e-3

    def scale(self) -> np.ndarray:
        """(6,) step per channel, ``CHANNELS`` order."""
        return np.array([self.hinge_rad] + [self.translation_m] * 3 + [self.throat_m] * 2)

    def as_dict(self) -> dict:
        return asdict(self)


def envelope_for_mode(envelope: PoseEnvelope, mode: str) -> PoseEnvelope:
    """The part of ``envelope`` a skin mode is made for: chewing stops at
    ``CHEWING_MAX_HINGE_RAD`` (its coupled bounds kept, as lines in the hinge)."""
    if mode != SkinMode.CHEWING or envelope.hinge_rad[1] <= CHEWING_MAX_HINGE_RAD:
        return envelope
    wide = (-1.0, 1.0)
    limit = PoseEnvelope(hinge_rad=(envelope.hinge_rad[0], CHEWING_MAX_HINGE_RAD), lateral_m=wide,
                         path_lo_m=(-1.0, -1.0), path_hi_m=(1.0, 1.0), normal_m=wide,
                         throat_up_m=wide, throat_forward_m=wide, geometry=envelope.geometry)
    return envelope.intersect(limit)


def envelope_record(envelope: PoseEnvelope) -> dict:
    """The envelope's bounds as plain numbers (what a bake file records)."""
    names = ("hinge_rad", "lateral_m", "lateral_open_m", "path_lo_m", "path_hi_m", "normal_m",
             "throat_up_m", "throat_forward_m")
    out = {k: [float(v) for v in getattr(envelope, k)] for k in names}
    out["path_angle_rad"] = float(envelope.geometry.path_angle_rad)
    return out


def envelope_from_record(record: dict) -> PoseEnvelope:
    """The envelope of ``envelope_record``."""
    from animajaw.kinematics.geometry import JawGeometry

    bounds = {k: tuple(v) for k, v in record.items() if k != "path_angle_rad"}
    return PoseEnvelope(geometry=JawGeometry(path_angle_rad=record["path_angle_rad"]), **bounds)


def chebyshev(u: np.ndarray) -> np.ndarray:
    """[0, 1] -> [0, 1] with the Chebyshev density (denser at both ends)."""
    return 0.5 * (1.0 - np.cos(np.pi * np.asarray(u, dtype=float)))


def envelope_poses(envelope: PoseEnvelope, count: int, seed: int, density: str = "chebyshev"):
    """(count, 6) poses (``CHANNELS``) inside ``envelope``: scrambled Sobol points of its
    parameter box, through the Chebyshev density or "uniform"."""
    from scipy.stats import qmc

    if count <= 0:
        return np.zeros((0, 6))
    m = max(0, int(np.ceil(np.log2(count))))
    u = qmc.Sobol(6, scramble=True, seed=seed).random_base2(m)[:count]  # a prefix of 2^m
    if density == "chebyshev":
        u = chebyshev(u)
    elif density != "uniform":
        raise ValueError(f"density = {density!r}: expected chebyshev or uniform")
    lo, hi = envelope.params_lo_hi()
    h, t, throat = envelope.translation_from_params(lo + u * (hi - lo))
    return np.column_stack([h, t, throat])


@dataclass(frozen=True)
class SamplePlan:
    """poses (K, 6) (``CHANNELS``), sample 0 the rest pose; parent (K,): the sample each one is
    walked from (-1 for rest itself); order (K,): an order in which every parent comes before
    its children; steps: the walk's step limits."""

    poses: np.ndarray
    parent: np.ndarray
    order: np.ndarray
    steps: WalkSteps

    def __len__(self) -> int:
        return int(self.poses.shape[0])

    def walk_length(self, i: int) -> int:
        """Solves in the walk of sample ``i`` from its parent (0 for rest, solved in place)."""
        p = self.parent[i]
        return 0 if p < 0 else walk_steps(self.poses[p], self.poses[i], self.steps)


def walk_steps(a: np.ndarray, b: np.ndarray, steps: WalkSteps) -> int:
    """Solves in a walk from pose ``a`` to ``b``: equal steps no larger than ``steps``."""
    return max(1, int(np.ceil(np.max(np.abs(np.asarray(b) - np.asarray(a)) / steps.scale()) - 1e-9)))


def plan_from_rest(poses: np.ndarray, steps: WalkSteps = WalkSteps()) -> SamplePlan:
    """Rest, then each of ``poses`` (K, 6) walked straight from rest."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 6)
    count = poses.shape[0] + 1
    parent = np.zeros(count, dtype=np.int64)
    parent[0] = -1
    return SamplePlan(np.vstack([np.zeros((1, 6)), poses]), parent,
                      np.arange(count, dtype=np.int64), steps)


def plan_samples(envelope: PoseEnvelope, count: int, seed: int = 0,
                 steps: WalkSteps = WalkSteps()) -> SamplePlan:
    """The bake's ``count`` samples (rest first) over ``envelope``, each walked from rest."""
    if count < 1:
        raise ValueError(f"plan_samples: count = {count}: expected at least 1 (the rest pose)")
    return plan_from_rest(envelope_poses(envelope, count - 1, seed), steps)


def solve_plan(solver: "SampleSolver", plan: SamplePlan, clock=None) -> list:
    """Every sample of ``plan`` solved in this process, parents first (a list by index)."""
    out = [None] * len(plan)
    for i in plan.order:
        p = int(plan.parent[i])
        out[i] = (solver.rest(clock) if p < 0 else
                  solver.walk(int(i), plan.poses[p], out[p].x_free, plan.poses[i], plan.steps, clock))
    return out


@dataclass(frozen=True)
class SolvedSample:
    """One sample at rest: x_free (n_free, 3) the free nodes; solves: Newton solves in its walk
    (the sample's own included); iterations: Newton iterations of the sample's own solve;
    residual_n: its max residual force; converged: every solve of the walk reached its
    tolerance; wall_s: seconds (NaN without a clock)."""

    index: int
    x_free: np.ndarray
    solves: int
    iterations: int
    residual_n: float
    converged: bool
    wall_s: float


class SampleSolver:
    """Brings samples to rest for one ``SkinModel`` (one per worker, reused across samples)."""

    def __init__(self, model: SkinModel, walk_tol_n: float = WALK_TOL_N,
                 sample_tol_n: float = SAMPLE_TOL_N, max_iter: int = 100):
        self.model = model
        self.walk_tol_n = walk_tol_n
        self.sample_tol_n = sample_tol_n
        self.newton = NewtonSolver(model, tol_n=walk_tol_n, max_iter=max_iter)

    def rest(self, clock=None) -> SolvedSample:
        """Sample 0: the rest pose, from the kinematic first guess (as ``SkinSimulator``)."""
        t0 = clock() if clock else math.nan
        kin = self.model.kinematic_positions(JawPose())
        self.newton.tol_n = self.sample_tol_n
        x, info = self.newton.solve(kin, kin[self.model.free])
        wall = (clock() - t0) if clock else math.nan
        return SolvedSample(0, x, 1, info.iterations, info.residual_n, info.converged, wall)

    def walk(self, index: int, start_pose: np.ndarray, start_free: np.ndarray,
             target_pose: np.ndarray, steps: WalkSteps, clock=None) -> SolvedSample:
        """Walk from a solved pose (``start_pose``, its free nodes ``start_free``) to
        ``target_pose`` (arrays, ``CHANNELS``) in equal steps no larger than ``steps``."""
        t0 = clock() if clock else math.nan
        model = self.model
        n, free = model.n_skin, model.free
        a, b = np.asarray(start_pose, dtype=float), np.asarray(target_pose, dtype=float)
        count = walk_steps(a, b, steps)
        kin_prev = model.kinematic_positions(JawPose.from_array(a))
        x = np.array(start_free, dtype=float)
        converged = True
        info = None
        for k in range(1, count + 1):
            kin = model.kinematic_positions(JawPose.from_array(a + (b - a) * (k / count)))
            x = x + (kin[n + free] - kin_prev[n + free])  # moved by their anchors' motion
            self.newton.tol_n = self.sample_tol_n if k == count else self.walk_tol_n
            x, info = self.newton.solve(kin, x)
            converged = converged and info.converged
            kin_prev = kin
        wall = (clock() - t0) if clock else math.nan
        return SolvedSample(index, x, count, info.iterations, info.residual_n, converged, wall)
