"""SkinSimulator: one call per frame, ``step(pose) -> SkinFrame`` (positions and diagnostics).

Solvers by name:
- "newton" (default): the fast static solver (``solver_newton``), to tolerance each frame;
- "live": the same with a fixed work budget per frame, for the display: at most ``live_newton``
  Newton steps (each one Hessian assembly and a line search) and ``live_budget`` CG iterations
  in all. It reports its residual and reaches the tolerance within a few frames once the jaw
  stops, because each frame starts where the last one ended. Capping the CG iterations alone
  leaves the frames that need more Newton steps (each a Hessian and a line search) over a 30 fps
  frame's time, hence the cap on both (``animajaw bench skin`` prints what it costs);
- "rk4", "midpoint", "euler": the paper's explicit integrators with "tuned" damping;
  "rk4-paper" etc. with the paper's per-node critical damping;
- "baked": the rest state read off a model fitted to full-solver samples (``bake``: a
  ``baked.BakedSkin`` or its file, made by ``animajaw bake`` for this face and mode; one made
  for anything else is refused). Poses outside the envelope it was baked over are solved by
  ``fallback`` ("newton" or "live") from the last frame; each frame's diagnostics name the
  solver that made it. ``skin_at`` is the display's step: the skin and its fold count only.

Warm start: the previous frame's free nodes moved by their own anchors' motion since then.
The first frame starts from the settled rest pose (the pre-tensioned skin at the rest pose,
solved once at construction). Wall time needs a clock: pass ``clock`` (e.g.
``time.perf_counter``); without one ``wall_s`` is NaN (this package reads no clock itself).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from animajaw.kinematics.pose import JawPose
from animajaw.skin.face import triangle_normals
from animajaw.skin.model import SkinModel
from animajaw.skin.solver_newton import NewtonSolver
from animajaw.skin.solvers_explicit import METHODS, ExplicitSolver

log = logging.getLogger(__name__)

SOLVERS = ("newton", "live") + tuple(METHODS) + tuple(f"{m}-paper" for m in METHODS) + ("baked",)
#: Poses this far outside a bake's envelope (rad or m, per channel) go to the fallback solver.
BAKED_MARGIN = 1e-4


class SkinSolver(Protocol):
    """What the simulator asks of a solver, once per frame: the free nodes' positions and
    velocities from a warm start, with the kinematic points of ``x_kin`` held; ``max_inner`` a
    budget of inner iterations (None: until converged), ``should_stop`` a callable to give up
    early. Returns (x_free, v_free, info with iterations, inner, residual_n, kinetic_j,
    energy_j, converged)."""

    def frame(self, x_kin, x0_free, v0_free, *, max_inner=None, should_stop=None): ...


@dataclass(frozen=True)
class FrameDiagnostics:
    """Per-frame figures. iterations: Newton iterations or explicit steps; inner: CG
    iterations or force evaluations; residual_n: max |f| on a free node (N); kinetic_j (J; 0
    for static solvers); energy_j: elastic energy (J); max_stretch: largest skin-skin spring
    length / initial length; lip_gap_m: widening of the mouth slit (m); wall_s: seconds
    (NaN without a clock); converged: residual under the tolerance; folded: skin triangles
    turned over (normal more than 90 degrees from the settled rest state's; 0 when the skin
    is connected); solver: the solver that made the frame ("baked" frames: no iterations,
    residual and energy NaN, not computed)."""

    iterations: int
    inner: int
    residual_n: float
    kinetic_j: float
    energy_j: float
    max_stretch: float
    lip_gap_m: float
    wall_s: float
    converged: bool
    folded: int = 0
    solver: str = ""


@dataclass(frozen=True)
class SkinFrame:
    """positions_m (2n, 3): skin nodes then inner-layer anchors; diagnostics."""

    pose: JawPose
    positions_m: np.ndarray
    diagnostics: FrameDiagnostics


def make_solver(model: SkinModel, name: str, tol_n: float, **options) -> SkinSolver:
    """A solver object for ``name`` (see ``SOLVERS``); ValueError for an unknown name."""
    if name in ("newton", "live"):
        return NewtonSolver(model, tol_n=tol_n, **options)
    method, _, damping = name.partition("-")
    if method in METHODS and damping in ("", "paper", "tuned"):
        return ExplicitSolver(model, method, damping or "tuned", tol_n=tol_n, **options)
    raise ValueError(f"solver = {name!r}: expected one of {SOLVERS}")


class SkinSimulator:
    """Steps a ``SkinModel`` through poses. See the module docstring for the solvers.
    ``warn_through``: log a warning when the rest state has skin pushed through its inner layer
    (``rest_through``; off for a caller that reports it itself)."""

    def __init__(self, model: SkinModel, solver: str = "newton", tol_n: float = 1e-5,
                 live_budget: int = 20, clock=None, extrapolate: bool = True,
                 live_newton: int = 1, bake=None, fallback: str = "newton", envelope=None,
                 warn_through: bool = True, **solver_options):
        if solver not in SOLVERS:
            raise ValueError(f"solver = {solver!r}: expected one of {SOLVERS}")
        self.model = model
        self.solver_name = solver
        self.tol_n = tol_n
        self.live_budget = live_budget
        self.live_newton = live_newton
        self.clock = clock
        self.extrapolate = extrapolate
        self.baked = None
        self._solver: SkinSolver | None = None
        kin = model.kinematic_positions(JawPose())
        if solver == "baked":
            if fallback not in ("newton", "live"):
                raise ValueError(f"fallback = {fallback!r}: expected newton or live")
            from animajaw.skin.baked import baked_for

            self.baked = baked_for(model, bake, envelope)
            self._bake_envelope = self.baked.envelope()
            self.fallback = fallback
            self._solver_options = solver_options
            x_free = self.baked.rest_skin_m[model.free]  # solved when it was baked
        else:
            self.fallback = solver
            self._settler = NewtonSolver(model, tol_n=min(tol_n, 1e-7), max_iter=100)
            if solver == "live":
                solver_options = {"max_iter": live_newton, **solver_options}
            self._solver = (self._settler if solver == "newton" and not solver_options
                            else make_solver(model, solver, tol_n, **solver_options))
            x_free, _ = self._settler.solve(kin, kin[model.free])
            self._settler.tol_n = tol_n
        self.rest_m = model.compose(kin, x_free)  # the settled rest state
        #: skin nodes of the rest state pushed through their inner layer (``through_inner_layer``)
        self.rest_through = int(model.through_inner_layer(self.rest_m[:model.n_skin]).size)
        if self.rest_through and warn_through:
            log.warning("skin: %d of the %d nodes of %s (%s mode) %s", self.rest_through,
                        model.n_skin, model.face.source, model.mode, SkinModel.THROUGH_LAYER)
        self._rest_normals = triangle_normals(self.rest_m[:model.n_skin], model.face.triangles)
        self._x = x_free
        self._v = np.zeros_like(x_free)
        self._kin = kin
        self._slip = 0.0
        self._last_move = 0.0

    @property
    def solver(self) -> SkinSolver:
        """The solver object of the solved frames (for "baked": the fallback's, made on the
        first pose outside the bake's envelope)."""
        if self._solver is None:
            options = dict(self._solver_options)
            if self.fallback == "live":
                options = {"max_iter": self.live_newton, **options}
            self._solver = make_solver(self.model, self.fallback, self.tol_n, **options)
        return self._solver

    def reset(self) -> None:
        """Back to the settled rest state."""
        self._x = self.rest_m[self.model.free].copy()
        self._v = np.zeros_like(self._x)
        self._slip = 0.0
        self._last_move = 0.0
        self._kin = self.model.kinematic_positions(JawPose())

    def warm_start(self, kin: np.ndarray) -> np.ndarray:
        """Previous free positions moved by their own anchors' motion since the last frame,
        plus the last frame's motion relative to the anchors (a second-order predictor for a
        smooth motion; zero after a reset)."""
        n, free = self.model.n_skin, self.model.free
        if self._kin is None:  # the last frame was read off a bake: it is the warm start
            self._last_move = 0.0
            return self._x.copy()
        moved = kin[n + free] - self._kin[n + free]
        # scale the predicted slip by how much the anchors move now compared with last frame
        # (none when the jaw has stopped)
        now = float(np.abs(moved).max()) if moved.size else 0.0
        scale = min(1.0, now / self._last_move) if self._last_move > 0 else 0.0
        self._last_move = now
        return self._x + moved + scale * self._slip

    def in_bake(self, pose: JawPose) -> bool:
        """A "baked" simulator reads ``pose`` off the bake (inside its envelope)."""
        return self.baked is not None and not self._bake_envelope.violations(pose, BAKED_MARGIN)

    def step(self, pose: JawPose, should_stop=None) -> SkinFrame:
        """Advance to ``pose`` and bring the skin to rest (or spend the live budget, or read
        it off the bake)."""
        if self.in_bake(pose):
            return self._baked_step(pose)
        t0 = self.clock() if self.clock else np.nan
        model = self.model
        kin = model.kinematic_positions(pose)
        x0 = self.warm_start(kin)
        budget = self.live_budget if self.fallback == "live" else None
        x, self._v, info = self.solver.frame(kin, x0, self._v, max_inner=budget, should_stop=should_stop)
        self._slip = (x - x0) + self._slip if self.extrapolate else 0.0
        self._x, self._kin = x, kin
        wall = (self.clock() - t0) if self.clock else float("nan")
        full = model.compose(kin, x)
        diag = FrameDiagnostics(
            iterations=info.iterations, inner=info.inner, residual_n=info.residual_n,
            kinetic_j=info.kinetic_j, energy_j=info.energy_j,
            max_stretch=model.max_skin_stretch(full), lip_gap_m=model.lip_gap_m(full, self.rest_m),
            wall_s=wall, converged=info.converged,
            folded=self._folded(full), solver=self.fallback,
        )
        return SkinFrame(pose, full, diag)

    def _baked_skin(self, pose: JawPose):
        """(skin (n, 3) float32, seconds) read off the bake; the fallback's warm start follows."""
        t0 = self.clock() if self.clock else np.nan
        skin = self.baked.skin(pose)
        wall = (self.clock() - t0) if self.clock else float("nan")
        self._x = skin[self.model.free].astype(float)
        self._kin = None  # the fallback's next warm start takes the anchors afresh
        self._slip = 0.0
        return skin, wall

    def _baked_step(self, pose: JawPose) -> SkinFrame:
        model = self.model
        skin, wall = self._baked_skin(pose)
        full = model.kinematic_positions(pose)  # the anchors (and the kinematic skin nodes)
        full[: model.n_skin] = skin
        self._kin = full
        nan = float("nan")
        diag = FrameDiagnostics(
            iterations=0, inner=0, residual_n=nan, kinetic_j=0.0, energy_j=nan,
            max_stretch=model.max_skin_stretch(full), lip_gap_m=model.lip_gap_m(full, self.rest_m),
            wall_s=wall, converged=True, folded=self.baked.folded(skin), solver="baked")
        return SkinFrame(pose, full, diag)

    def skin_at(self, pose: JawPose) -> tuple[np.ndarray, int, str]:
        """(skin (n, 3), triangles turned over, solver) at ``pose``: what a display needs. Read
        off a bake it costs the bake's evaluation and a fold count only (no anchors, stretch
        or lip gap); otherwise it is ``step``."""
        if self.in_bake(pose):
            skin, _ = self._baked_skin(pose)
            return skin, self.baked.folded(skin), "baked"
        frame = self.step(pose)
        return frame.positions_m[: self.model.n_skin], frame.diagnostics.folded, self.fallback

    def _folded(self, x_all: np.ndarray) -> int:
        """Skin triangles whose normal turned more than 90 degrees from the settled rest's."""
        now = triangle_normals(x_all[: self.model.n_skin], self.model.face.triangles)
        return int(np.count_nonzero(np.einsum("ij,ij->i", self._rest_normals, now) <= 0.0))

    def run(self, poses, progress=None) -> list[SkinFrame]:
        """Step through ``poses``; ``progress`` (optional) is called with each frame index."""
        frames = []
        for i, pose in enumerate(poses):
            frames.append(self.step(pose))
            if progress is not None:
                progress(i)
        return frames
