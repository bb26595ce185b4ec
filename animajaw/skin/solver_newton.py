"""The fast solver: the springs' rest state found directly, by minimising the elastic energy.

The paper integrates M x'' + C x' + f_K = 0 until the skin comes to rest; that rest state is a
minimum of the spring energy with the kinematic points held, so we solve for it with Newton's
method:

- the exact Hessian (quadratic convergence near the rest state); if conjugate gradients meet
  negative curvature (compressed springs far from rest), that call switches to the
  *projected* Hessian (compressed springs lose their negative transverse stiffness, see
  ``energy``), which is positive definite, so every direction descends; negative curvature met
  after some CG progress keeps the CG iterate as the step instead (truncated Newton: it
  descends too, and the exact Hessian keeps its fast convergence, where switching for the
  rest of the call stalls Newton with the scalar preconditioner);
- each Newton system is solved inexactly by conjugate gradients (relative residual
  ``cg_rtol``), preconditioned (``preconditioner``) by default with a sparse Cholesky factor
  of the Hessian's isotropic part at the rest pose (``SpringSystem.scalar_stiffness``: one
  n x n matrix, factored once, solved for the three coordinates at once; cholespy, else
  scipy's splu). Block Jacobi ("jacobi", the inverse 3x3 diagonal blocks) needs more CG
  iterations on finer meshes, as the membrane's long-wavelength modes are left to CG.
  "cholesky" factors the full projected Hessian at the rest pose: fewer iterations still, but
  each triangular solve costs about ten matrix products here;
- the Hessian is assembled once per iteration with a precomputed block pattern, and kept for
  the last iterations once the residual is within ``reuse_below`` tolerances, unless the step
  it gave cut the residual by less than 4x (a kept Hessian from too far away converges
  linearly);
- a backtracking (Armijo) line search on the energy: a step is taken only if the energy
  decreases, so the energy never increases along the iterations (but for changes below the
  energy's rounding, where a step must lower the largest force instead);
- the caller warm-starts from the previous frame moved by the anchors' rigid motion.

Stopping: the largest residual force on a free node below ``tol_n`` (N); portable across
resolutions, unlike a kinetic-energy threshold.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from animajaw.skin.factor import SparseFactor

log = logging.getLogger(__name__)

#: energy changes within this fraction of the energy are below its rounding (16 ulps)
_ROUNDING = 16 * np.finfo(float).eps


@dataclass(frozen=True)
class SolveInfo:
    """What one frame's solve did. iterations: Newton (or explicit) steps; inner: CG
    iterations (or force evaluations); residual_n: max |force| on a free node after the solve;
    energy_j: elastic energy; kinetic_j: kinetic energy (0 for the static solvers);
    converged: residual below the tolerance; energies: energy after each iteration (J)."""

    iterations: int
    inner: int
    residual_n: float
    energy_j: float
    kinetic_j: float = 0.0
    converged: bool = True
    energies: tuple = field(default=(), repr=False)


def _dot(u: np.ndarray, v: np.ndarray) -> float:
    # einsum, not BLAS: a threaded BLAS dot costs milliseconds when the cores are shared
    return float(np.einsum("i,i->", u, v))


def pcg(apply_a, b, precondition, rtol: float, max_iter: int):
    """Preconditioned conjugate gradients for SPD ``apply_a``.

    Returns (x, iterations, ok); ok is False when a direction of non-positive curvature was
    met (the matrix is not positive definite), x is then the iterate before it."""
    x = np.zeros_like(b)
    r = b.copy()
    z = precondition(r)
    p = z.copy()
    rz = _dot(r, z)
    b_norm = np.sqrt(_dot(b, b))
    if b_norm == 0.0:
        return x, 0, True
    for it in range(1, max_iter + 1):
        ap = apply_a(p)
        pap = _dot(p, ap)
        if pap <= 0.0:
            return x, it, False
        alpha = rz / pap
        x += alpha * p
        r -= alpha * ap
        if np.sqrt(_dot(r, r)) <= rtol * b_norm:
            return x, it, True
        z = precondition(r)
        rz_new = _dot(r, z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return x, max_iter, True


PRECONDITIONERS = ("jacobi", "laplacian", "cholesky")


class NewtonSolver:
    """Newton (exact Hessian, projected where needed) with preconditioned CG and an energy
    line search.

    model: ``animajaw.skin.model.SkinModel``. tol_n: rest tolerance (max residual force, N).
    cg_rtol: relative residual of each inner solve. reuse_below: below this many tolerances
    of residual the last Hessian is kept (the final polish). refactor_after: CG iterations in one
    Newton step beyond which the preconditioner is refactored at the current state.
    """

    name = "newton"

    def __init__(self, model, tol_n: float = 1e-5, max_iter: int = 40, cg_rtol: float = 0.05,
                 cg_max_iter: int = 200, refactor_after: int = 60, backend: str = "auto",
                 project: bool = False, preconditioner: str = "laplacian",
                 reuse_below: float = 30.0):
        if preconditioner not in PRECONDITIONERS:
            raise ValueError(f"NewtonSolver: preconditioner = {preconditioner!r}: expected "
                             f"one of {PRECONDITIONERS}")
        self.preconditioner = preconditioner
        self.reuse_below = reuse_below
        self.model = model
        self.system = model.system
        self.tol_n = tol_n
        self.max_iter = max_iter
        self.cg_rtol = cg_rtol
        self.cg_max_iter = cg_max_iter
        self.refactor_after = refactor_after
        self.backend = backend
        self.project = project
        self.factorizations = 0
        if preconditioner == "cholesky":
            self._factor(model.rest_positions())
        elif preconditioner == "laplacian":
            self._scalar = SparseFactor(self.system.scalar_stiffness(model.rest_positions()),
                                        backend)

    def _factor(self, x_all):
        h = self.system.hessian(x_all, project=True).tocsr()
        self._prec = SparseFactor(h, self.backend)
        self.factorizations += 1

    def _preconditioner(self, h):
        """M^-1 as a function: the prefactored Cholesky, or the inverse 3x3 diagonal blocks of
        the current Hessian (block Jacobi; the anchors make the Hessian well conditioned, so
        this needs more CG iterations but each is ~10x cheaper than a triangular solve)."""
        if self.preconditioner == "cholesky":
            return self._prec.solve
        if self.preconditioner == "laplacian":
            solve = self._scalar.solve
            return lambda r: solve(r.reshape(-1, 3)).ravel()
        inv = _inverse_3x3(self.system.diagonal_blocks_of(h))
        return lambda r: np.einsum("nij,nj->ni", inv, r.reshape(-1, 3)).ravel()

    def frame(self, x_kin, x0_free, v0_free, *, max_inner=None, should_stop=None):
        """One frame as a ``SkinSolver`` (:mod:`animajaw.skin.simulator`): a static solve; the
        velocities pass through unchanged."""
        x, info = self.solve(x_kin, x0_free, max_inner=max_inner)
        return x, v0_free, info

    def solve(self, x_kin: np.ndarray, x0_free: np.ndarray, max_inner: int | None = None,
              record: bool = False) -> tuple[np.ndarray, SolveInfo]:
        """Rest state of the free nodes with the kinematic points of ``x_kin`` (2n, 3).

        x0_free (n_free, 3): the warm start. max_inner: a budget of CG iterations for this
        call (the live mode); None for "until converged". Returns (x_free, SolveInfo)."""
        sys_ = self.system
        free = self.model.free
        x_all = x_kin.copy()
        x_all[free] = x0_free
        energy, force, geom = sys_.energy_and_forces(x_all, keep_geometry=True)
        energies = [energy]
        inner = 0
        it = 0
        residual = _max_norm(force)
        budget = max_inner if max_inner is not None else 10**9
        exact_ok = True
        h = None
        stale = False  # the kept Hessian did not cut the residual by 4x: assemble it afresh
        while residual >= self.tol_n and it < self.max_iter and inner < budget:
            # the exact Hessian (quadratic convergence near rest); once it has shown itself not
            # positive definite in this call (compressed springs far from rest), the projected
            # one, which always is
            # near rest the Hessian hardly changes: keep the last one for the final polish
            if h is None or residual > self.reuse_below * self.tol_n or not exact_ok or stale:
                h = sys_.hessian(x_all, project=self.project or not exact_ok, geometry=geom,
                                 coupling=False)
                apply_h = sys_.product(h)
                precondition = self._preconditioner(h)
            step, used, ok = pcg(apply_h, force.ravel(), precondition,
                                 self.cg_rtol, min(self.cg_max_iter, max(budget - inner, 1)))
            inner += used
            # negative curvature met after some progress: the CG iterate so far lowers the
            # quadratic model, so it is a descent direction (truncated Newton); keep the exact
            # Hessian. Met at once: this call switches to the projected Hessian.
            if not ok and exact_ok and not np.any(step):
                exact_ok = False
                h = sys_.hessian(x_all, project=True, geometry=geom, coupling=False)
                apply_h = sys_.product(h)
                precondition = self._preconditioner(h)
                step, used2, _ = pcg(apply_h, force.ravel(), precondition,
                                     self.cg_rtol, min(self.cg_max_iter, max(budget - inner, 1)))
                inner += used2
                used += used2
            it += 1
            if (self.preconditioner == "cholesky" and used >= self.refactor_after
                    and max_inner is None):
                log.info("newton: %d CG iterations, refactoring the preconditioner", used)
                self._factor(x_all)
            step = step.reshape(-1, 3)
            slope = -_dot(force.ravel(), step.ravel())  # directional derivative of E, < 0
            alpha, accepted = 1.0, False
            for _ in range(30):
                trial = x_all.copy()
                trial[free] += alpha * step
                _, f_new, g_new = sys_.energy_and_forces(trial, keep_geometry=True)
                # the change itself, not a difference of totals (rounding, see energy_change)
                change = sys_.energy_change(geom, g_new)
                # at the rounding floor of the energy (the last steps of a tight tolerance, where
                # the terms' changes are summed from residuals of millimetres) the change says
                # nothing: a step that lowers the largest force is taken instead
                if change <= 1e-4 * alpha * slope or (
                        abs(change) <= _ROUNDING * abs(energy) and _max_norm(f_new) < residual):
                    e_new = energy + change
                    accepted = True
                    break
                alpha *= 0.5
            if not accepted:
                log.debug("newton: line search failed at residual %.3g N", residual)
                break
            log.debug("newton it %d: cg %d alpha %.3g residual %.3g", it, used, alpha, _max_norm(f_new))
            x_all, energy, force, geom = trial, e_new, f_new, g_new
            energies.append(energy)
            previous, residual = residual, _max_norm(force)
            stale = residual > 0.25 * previous
        info = SolveInfo(it, inner, residual, energy, 0.0, residual < self.tol_n,
                         tuple(energies) if record else ())
        return x_all[free], info


def _inverse_3x3(m: np.ndarray) -> np.ndarray:
    """Inverses of (n, 3, 3) matrices by cofactors (several times faster than LAPACK's
    batched inverse for 3x3)."""
    a, b, c = m[:, 0, 0], m[:, 0, 1], m[:, 0, 2]
    d, e, f = m[:, 1, 0], m[:, 1, 1], m[:, 1, 2]
    g, h, i = m[:, 2, 0], m[:, 2, 1], m[:, 2, 2]
    co = np.empty_like(m)
    co[:, 0, 0] = e * i - f * h
    co[:, 0, 1] = c * h - b * i
    co[:, 0, 2] = b * f - c * e
    co[:, 1, 0] = f * g - d * i
    co[:, 1, 1] = a * i - c * g
    co[:, 1, 2] = c * d - a * f
    co[:, 2, 0] = d * h - e * g
    co[:, 2, 1] = b * g - a * h
    co[:, 2, 2] = a * e - b * d
    det = a * co[:, 0, 0] + b * co[:, 1, 0] + c * co[:, 2, 0]
    return co / det[:, None, None]


def _max_norm(force: np.ndarray) -> float:
    """Largest per-node force magnitude (N) of an (n, 3) array."""
    if force.size == 0:
        return 0.0
    return float(np.sqrt(np.max(np.einsum("ij,ij->i", force, force))))
