"""Skin physics against independent computations: finite differences of the energy, a one-spring
analytic case, RK4 against Newton, symmetry, the closed mouth, swallowing, on the procedural head
(small and quick to build); the default head's own checks over the pose envelope are in
test_head_skin.py."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial import cKDTree

from animajaw.kinematics.pose import JawPose
from animajaw.motions.chewing import chew
from animajaw.motions.eating import swallow
from animajaw.skin import regions as R
from animajaw.skin.energy import SpringSystem
from animajaw.skin.face import Face, triangle_normals
from animajaw.skin.model import SkinModel
from animajaw.skin.params import SkinParams
from animajaw.skin.simulator import SkinSimulator
from animajaw.skin.solver_newton import NewtonSolver
from animajaw.skin.solvers_explicit import ExplicitSolver
from animajaw.skin.springs import ANCHOR, SpringNetwork

TOL_N = 1e-5


@pytest.fixture(scope="module")
def face():
    return Face.procedural(900)


@pytest.fixture(scope="module")
def chewing(face):
    return SkinModel(face, "chewing")


@pytest.fixture(scope="module")
def opening(face):
    return SkinModel(face, "open")


#: the default bending modulus (skin about 2 mm thick, E about 1 MPa)
BEND_N_M = SkinParams().bend_modulus_n_m


@pytest.fixture(scope="module")
def bending(opening):
    assert BEND_N_M > 0 and opening.system.coupling is not None
    return opening


@pytest.fixture(scope="module")
def springs_only():
    """The paper's spring set alone (no bending, no tissue term)."""
    return SkinModel(Face.procedural(900, params=SkinParams(bend_modulus_n_m=0.0,
                                                            tissue_stiffness_n_m3=0.0)), "open")


@pytest.fixture(scope="module")
def bending_only():
    """The springs and the bending term (no tissue term)."""
    return SkinModel(Face.procedural(900, params=SkinParams(tissue_stiffness_n_m3=0.0)), "open")


@pytest.fixture(scope="module")
def tissue_only():
    """The springs and the tissue term (no bending)."""
    return SkinModel(Face.procedural(900, params=SkinParams(bend_modulus_n_m=0.0)), "open")


def _perturbed(model, seed=0):
    x = model.kinematic_positions(JawPose(0.15, (0.001, -0.002, 0.003)))
    rng = np.random.default_rng(seed)
    x[model.free] += rng.normal(0.0, 5e-4, (model.n_free, 3))
    return x


@pytest.mark.parametrize("which", ["springs_only", "bending", "tissue_only"])
def test_forces_are_minus_the_energy_gradient(which, request):
    opening = request.getfixturevalue(which)
    sys_, x = opening.system, _perturbed(opening)
    force = sys_.forces(x)
    rng = np.random.default_rng(1)
    h = 1e-7
    for i in rng.choice(opening.n_free, 15, replace=False):
        for c in range(3):
            xp, xm = x.copy(), x.copy()
            xp[opening.free[i], c] += h
            xm[opening.free[i], c] -= h
            grad = (sys_.energy(xp) - sys_.energy(xm)) / (2 * h)
            assert force[i, c] == pytest.approx(-grad, abs=1e-6 * max(1.0, abs(grad)))


@pytest.mark.parametrize("which", ["springs_only", "bending", "tissue_only"])
def test_hessian_matches_finite_differences_of_the_force(which, request):
    opening = request.getfixturevalue(which)
    sys_, x = opening.system, _perturbed(opening, 2)
    v = np.random.default_rng(3).normal(size=3 * opening.n_free)
    h = 1e-7
    xp, xm = x.copy(), x.copy()
    xp[opening.free] += h * v.reshape(-1, 3)
    xm[opening.free] -= h * v.reshape(-1, 3)
    fd = -(sys_.forces(xp) - sys_.forces(xm)).ravel() / (2 * h)
    hv = sys_.hessian(x, project=False) @ v
    assert np.max(np.abs(hv - fd)) < 1e-5 * np.max(np.abs(fd))
    # the projected Hessian is positive definite
    hp = sys_.hessian(x, project=True).toarray()
    np.linalg.cholesky(hp)  # raises LinAlgError unless positive definite


def _coupling_energy(model):
    """(the generated skin and inner layer (2n, 3), x -> the energy of ``model``'s coupling
    term alone at x)."""
    term, face, n = model.system.coupling, model.face, model.n_skin
    return (np.vstack([face.points_m, face.anchors_m]),
            lambda xa: term.energy(term.residual(xa[:n] - xa[n:], xa[n:])))


def test_bending_costs_nothing_at_the_generated_shape_or_under_a_rigid_motion(bending_only):
    """The bending term alone (springs subtracted) is zero for the generated skin and its
    inner layer, and stays zero when both are turned and moved rigidly; a wrinkle costs more
    the shorter its wavelength (the fourth power, where springs offer nothing)."""
    face, n = bending_only.face, bending_only.n_skin
    x, bend_energy = _coupling_energy(bending_only)
    assert bend_energy(x) == pytest.approx(0.0, abs=1e-15)
    c, s_ = np.cos(0.7), np.sin(0.7)
    rot = np.array([[1, 0, 0], [0, c, -s_], [0, s_, c]]) @ np.array([[c, 0, s_], [0, 1, 0], [-s_, 0, c]])
    moved = x @ rot.T + [0.01, -0.02, 0.03]
    assert bend_energy(moved) == pytest.approx(0.0, abs=1e-12)
    # a sinusoidal ripple of the skin (front-back, along the face's height) at two wavelengths
    # of the same amplitude: the energy goes as the fourth power of the wavenumber (16x for
    # half the wavelength in the continuum; 10.6x measured at 900 nodes, 4 cm = 6 edges)
    y = face.points_m[:, 1]
    energies = []
    for wavelength in (0.08, 0.04):
        bumped = x.copy()
        bumped[:n, 2] += 1e-4 * np.sin(2 * np.pi * y / wavelength)
        energies.append(bend_energy(bumped))
    assert energies[0] > 0 and 8.0 < energies[1] / energies[0] < 20.0


def test_the_tissue_resists_sliding_at_any_wavelength_and_nothing_rigid(tissue_only):
    """The tissue term alone (springs subtracted): zero for the generated skin and under a rigid
    motion of skin and inner layer together; the skin slid over its held inner layer by u costs
    kt/2 sum A |u|^2 (a zero-length spring per node, by area), whatever the slide's wavelength,
    where the springs to the neighbours' anchors offer less and less on finer meshes."""
    term = tissue_only.system.coupling
    face = tissue_only.face
    kt = face.params.tissue_stiffness_n_m3
    assert kt > 0 and term.modulus == 0.0
    n = tissue_only.n_skin
    x, energy = _coupling_energy(tissue_only)
    assert energy(x) == pytest.approx(0.0, abs=1e-15)
    c, s_ = np.cos(0.5), np.sin(0.5)
    rot = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])
    assert energy(x @ rot.T + [0.02, 0.0, -0.01]) == pytest.approx(0.0, abs=1e-12)
    y = face.points_m[:, 1]
    for wavelength in (0.08, 0.02):
        u = np.zeros((n, 3))
        u[:, 0] = 2e-4 * np.sin(2 * np.pi * y / wavelength)  # sideways, along the surface
        slid = x.copy()
        slid[:n] += u
        expected = 0.5 * kt * np.sum(face.area_m2 * np.einsum("ij,ij->i", u, u))
        assert energy(slid) == pytest.approx(expected, rel=1e-9)
    with pytest.raises(ValueError, match=r"tissue_stiffness_n_m3 = -1.0: expected a number >= 0"):
        SkinParams(tissue_stiffness_n_m3=-1.0)


def _one_spring(k=50.0, m=0.01, rest=0.02):
    """A free node (0) on a spring to a fixed anchor (point 1 = anchor of node 0)."""
    net = SpringNetwork(np.array([0]), np.array([1]), np.array([rest]), np.array([k]),
                        np.array([ANCHOR]), 1)
    system = SpringSystem(net, np.array([0]))
    model = SimpleNamespace(system=system, free=np.array([0]), mass_kg=np.array([m]),
                            n_skin=1, rest_positions=lambda: np.array([[rest, 0, 0], [0, 0, 0.0]]))
    return model


@pytest.mark.parametrize("method", ["euler", "midpoint", "rk4"])
def test_one_spring_comes_to_its_rest_length(method):
    model = _one_spring()
    solver = ExplicitSolver(model, method, "paper", tol_n=1e-7, atol_m=1e-7, atol_m_s=1e-5)
    x_kin = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    x, v, info = solver.solve(x_kin, np.array([[0.03, 0.0, 0.0]]))
    assert info.converged
    assert x[0, 0] == pytest.approx(0.02, abs=1e-7 / 50 * 10)


def test_paper_damping_is_critical_for_one_spring():
    """x(t) - r = d0 (1 + w t) exp(-w t) with w = sqrt(k/m) when c = 2 sqrt(m k)."""
    k, m, rest, d0 = 50.0, 0.01, 0.02, 0.01
    model = _one_spring(k, m, rest)
    solver = ExplicitSolver(model, "rk4", "paper")
    assert solver.damping[0, 0] == pytest.approx(2 * np.sqrt(m * k))
    w = np.sqrt(k / m)
    x_all = np.array([[0.0, 0, 0], [0.0, 0, 0]])
    x, v = np.array([[rest + d0, 0, 0]]), np.zeros((1, 3))
    dt = 0.01 / w
    for step in range(1, 801):
        x, v = solver._rk4(x_all, x, v, dt)
        if step % 100 == 0:
            t = step * dt
            assert x[0, 0] - rest == pytest.approx(d0 * (1 + w * t) * np.exp(-w * t), abs=1e-9)


def test_newton_rest_state_agrees_with_rk4(chewing):
    traj = chew(cycles=1, rate_hz=30.0)
    poses = [traj.pose(i) for i in range(1, 4)]
    newton = SkinSimulator(chewing, "newton", tol_n=TOL_N)
    rk4 = SkinSimulator(chewing, "rk4", tol_n=TOL_N)
    for pose in poses:
        a, b = newton.step(pose), rk4.step(pose)
        assert a.diagnostics.converged and b.diagnostics.converged
        assert a.diagnostics.residual_n < TOL_N and b.diagnostics.residual_n < TOL_N
        assert a.diagnostics.energy_j == pytest.approx(b.diagnostics.energy_j, rel=1e-5)
        gap = np.linalg.norm(a.positions_m - b.positions_m, axis=1).max()
        assert gap < 1e-4  # every node within 0.1 mm
    # an independent residual from the returned positions
    force = chewing.system.forces(a.positions_m)
    assert np.linalg.norm(force, axis=1).max() < TOL_N


def test_energy_never_increases_along_newton_iterations(opening):
    solver = NewtonSolver(opening, tol_n=1e-8)
    kin = opening.kinematic_positions(JawPose(np.deg2rad(8.0), (0.0, -0.001, 0.002)))
    _, info = solver.solve(kin, kin[opening.free], record=True)
    energies = np.array(info.energies)
    assert len(energies) >= 3
    assert np.all(np.diff(energies) <= 0.0)
    assert info.residual_n < 1e-8


def test_symmetric_pose_gives_a_mirror_symmetric_face(opening):
    sim = SkinSimulator(opening, "newton", tol_n=1e-8)
    for deg in (4.0, 8.0, 12.0):
        frame = sim.step(JawPose(np.deg2rad(deg), (0.0, -0.001, 0.003)))
    n = opening.n_skin
    rest = opening.face.points_m
    mirror = cKDTree(rest * [-1, 1, 1]).query(rest)[1]
    assert np.abs(rest[mirror] * [-1, 1, 1] - rest).max() < 1e-9  # the mesh is symmetric
    x = frame.positions_m[:n]
    assert np.abs(x[mirror] * [-1, 1, 1] - x).max() < 1e-6
    assert np.abs(x - rest).max() > 5e-3  # and it did move


def test_folds_are_counted_in_the_diagnostics():
    """A skin made to fold (no pre-tension, a short jaw blend: it buckles at wide opening)
    reports its turned-over triangles, as many as an independent count of normals turned
    more than 90 degrees from the rest state; the connected skin before it reports none."""
    from animajaw.skin.params import SkinParams

    model = SkinModel(Face.procedural(900, params=SkinParams(pretension_ratio=1.0, jaw_blend_radius_m=0.02)),
                      "open")
    sim = SkinSimulator(model, "newton", tol_n=TOL_N)
    tri = model.face.triangles
    rest_n = triangle_normals(sim.rest_m[: model.n_skin], tri)
    counts = []
    for k in range(1, 75):
        frame = sim.step(JawPose(np.deg2rad(0.5 * k)))
        now_n = triangle_normals(frame.positions_m[: model.n_skin], tri)
        independent = int(np.sum(np.einsum("ij,ij->i", rest_n, now_n) <= 0))
        assert frame.diagnostics.folded == independent
        counts.append(independent)
    assert counts[0] == 0 and max(counts) > 0


def test_closed_mouth_stays_closed_at_rest(opening):
    """Lips solved (open mode): the settled rest state keeps the lips as generated, 0.5 mm
    apart in the middle (the pre-tension pulled them 3.5 mm apart before it was relieved on
    the lips)."""
    sim = SkinSimulator(opening, "newton", tol_n=1e-7)
    pairs = opening.face.lip_pairs
    x = opening.face.points_m[pairs[:, 0], 0] - opening.face.mouth_centre_m[0]
    middle = np.abs(x) < 0.5 * np.abs(x).max()
    gap = np.linalg.norm(sim.rest_m[pairs[:, 0]] - sim.rest_m[pairs[:, 1]], axis=1)
    assert np.max(gap[middle]) < 2.0e-3


def test_mouth_stays_closed_while_chewing(chewing):
    traj = chew(cycles=1, rate_hz=30.0)
    sim = SkinSimulator(chewing, "newton", tol_n=TOL_N)
    frames = sim.run(traj.poses())
    gaps = [f.diagnostics.lip_gap_m for f in frames]
    assert max(np.rad2deg(traj.hinge_rad)) > 8.0  # a real chewing gape
    assert max(gaps) < 1.5e-3  # the lips stay within 1.5 mm of closed
    assert all(f.diagnostics.converged for f in frames)
    assert max(f.diagnostics.max_stretch for f in frames) < 2.5
    # whereas the teeth open: the lower incisors drop by more than 12 mm
    jaw = chewing.bone_positions(traj.pose(int(np.argmax(traj.hinge_rad))))["lower_teeth"]
    rest = chewing.bone_positions(JawPose())["lower_teeth"]
    assert (rest[:, 1] - jaw[:, 1]).max() > 0.012


def test_adams_apple_rises_and_falls_when_swallowing(opening):
    traj = swallow(rate_hz=30.0)
    sim = SkinSimulator(opening, "newton", tol_n=TOL_N)
    apple = opening.face.region("adams_apple")
    centre = apple[np.argmax(opening.face.throat_skin_weight[apple])]
    y = []
    for pose in traj.poses():
        frame = sim.step(pose)
        assert frame.diagnostics.converged and frame.diagnostics.max_stretch < 1.6
        y.append(frame.positions_m[centre, 1])
    y = np.array(y) - sim.rest_m[centre, 1]
    top = int(np.argmax(y))
    assert y[top] > 0.008  # rises about the channel's 12 mm
    assert 0 < top < len(y) - 1
    assert abs(y[-1]) < 1e-3 and abs(y[0]) < 1e-3  # and comes back down
    assert np.all(opening.face.labels[apple] == R.ADAMS_APPLE)


def test_live_mode_reaches_rest_within_a_few_frames_after_the_jaw_stops(chewing):
    traj = chew(cycles=1, rate_hz=30.0)
    sim = SkinSimulator(chewing, "live", tol_n=TOL_N, live_budget=6)
    hold = traj.pose(7)  # near maximum gape
    moving = [sim.step(traj.pose(i)).diagnostics for i in range(1, 8)]
    # the fixed budget: one Newton step and at most 6 CG iterations a frame, so not at rest
    # while the jaw moves, but the residual is reported
    assert all(d.iterations <= 1 and d.inner <= 6 for d in moving)
    assert not moving[-1].converged and moving[-1].residual_n > TOL_N
    held = [sim.step(hold).diagnostics for _ in range(6)]
    residuals = [d.residual_n for d in held]
    assert all(d.iterations <= 1 and d.inner <= 6 for d in held)
    assert residuals[-1] < TOL_N
    assert min(i for i, r in enumerate(residuals) if r < TOL_N) <= 4


def test_kinetic_energy_criterion_stops_near_rest():
    """The paper's stopping rule: integrate until the kinetic energy is below a threshold."""
    model = _one_spring()
    solver = ExplicitSolver(model, "rk4", "tuned", criterion="kinetic", ke_threshold_j=1e-14)
    x_kin = np.zeros((2, 3))
    x, v, info = solver.solve(x_kin, np.array([[0.03, 0.0, 0.0]]))
    assert info.converged and info.iterations > 5
    assert 0.5 * 0.01 * float(np.sum(v * v)) < 1e-14
    assert abs(x[0, 0] - 0.02) < 1e-4
