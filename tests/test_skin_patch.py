"""A patch of the skin brought to rest on its own (skin.patch.SkinPatch), and the baked skin's
polish that uses it (skin.baked: polish_nodes, BakedSkin.bind).

The patch is checked against the whole model: its forces on its nodes at any positions are
the model's, and its rest state with the other nodes held at the whole model's rest state is
that rest state. The polish: it moves only its nodes, and at a held-out pose it brings them
nearer Newton's rest state than the fit alone.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from animajaw.kinematics.pose import JawPose
from animajaw.skin.baked import fit_baked, polish_nodes
from animajaw.skin.face import Face
from animajaw.skin.model import SkinModel
from animajaw.skin.patch import SkinPatch
from animajaw.skin.solver_newton import NewtonSolver

POSE = JawPose(math.radians(20.0), (0.001, -0.006, 0.007), (0.008, 0.006))


@pytest.fixture(scope="module", params=["open", "chewing"])
def solved(request):
    """(model, pose's kinematic points, Newton's rest state (2n, 3) at a tight tolerance)."""
    model = SkinModel(Face.procedural(1500), request.param)
    kin = model.kinematic_positions(POSE)
    x, info = NewtonSolver(model, tol_n=1e-9, max_iter=100).solve(kin, kin[model.free])
    assert info.converged
    return model, kin, model.compose(kin, x)


def _patch_nodes(model, centre, radius_m):
    pts = model.face.points_m
    return np.flatnonzero(np.linalg.norm(pts - pts[centre], axis=1) < radius_m)


def test_the_patch_forces_are_the_whole_models(solved):
    model, kin, ref = solved
    nodes = _patch_nodes(model, model.free[len(model.free) // 2], 0.015)
    patch = SkinPatch(model, nodes)
    assert 5 <= patch.nodes.size < model.n_free and set(patch.nodes) <= set(model.free)
    rng = np.random.default_rng(1)
    skin = ref[: model.n_skin].copy()
    skin[patch.nodes] += rng.normal(0.0, 5e-4, (patch.nodes.size, 3))
    x_all = kin.copy()
    x_all[: model.n_skin] = skin
    model.kinematic_positions(POSE)  # primes the whole model's bending for the pose
    _, f_model = model.system.energy_and_forces(x_all)
    _, f_patch = patch.system.energy_and_forces(patch.positions(POSE, skin))
    rows = np.searchsorted(model.free, patch.nodes)
    assert np.abs(f_patch).max() > 1e-3  # the perturbation does load the springs
    assert np.allclose(f_patch, f_model[rows], rtol=0, atol=1e-12 * np.abs(f_model).max() + 1e-15)


def test_the_patch_at_rest_is_the_whole_models_rest(solved):
    model, kin, ref = solved
    nodes = _patch_nodes(model, model.free[len(model.free) // 3], 0.02)
    patch = SkinPatch(model, nodes, tol_n=1e-9)
    skin = ref[: model.n_skin].copy()
    moved = skin.copy()
    moved[patch.nodes] += np.array([1e-3, -5e-4, 8e-4])  # off by a millimetre
    out = patch.rest(POSE, moved)
    assert patch.last.converged
    others = np.setdiff1d(np.arange(model.n_skin), patch.nodes)
    assert np.array_equal(out[others], moved[others])
    assert np.linalg.norm(out - skin, axis=1).max() < 1e-7


def test_polish_nodes_are_the_missed_ones_and_their_ring():
    tri = np.array([[0, 1, 2], [1, 3, 2], [3, 4, 2], [4, 5, 6]])
    err = np.zeros(7)
    err[0] = 2e-4
    assert list(polish_nodes(err, tri, above_m=1e-4)) == [0, 1, 2]
    err[6] = 5e-5  # under the threshold: not a seed
    assert list(polish_nodes(err, tri, above_m=1e-4)) == [0, 1, 2]
    assert polish_nodes(np.zeros(7), tri).size == 0


def test_the_polish_brings_its_nodes_nearer_newton_and_leaves_the_rest(solved):
    """A deliberately coarse fit (20 samples, degree 1) misses by millimetres, over too much of
    the skin to be polished. Given the nodes it misses worst to polish and bound to the model,
    those end nearer Newton's rest state at a pose it was not fitted to, and every other node is
    where the fit put it."""
    from animajaw.kinematics.envelope import PHYSIOLOGICAL
    from animajaw.skin.bake_samples import SampleSolver, envelope_for_mode, plan_samples, solve_plan

    model, kin, ref = solved
    env = envelope_for_mode(PHYSIOLOGICAL, model.mode)
    plan = plan_samples(env, 20, seed=2)
    states = solve_plan(SampleSolver(model), plan)
    skins = np.stack([model.compose(model.kinematic_positions(JawPose.from_array(p)),
                                    s.x_free)[: model.n_skin] for p, s in zip(plan.poses, states)])
    baked = fit_baked({}, plan.poses, skins, skins[0], model.face.triangles, max_degree=1)
    # so coarse a fit misses too much of the skin for a polish: it gets none, and says so
    assert baked.polish_nodes.size == 0 and baked.record["missed_nodes"] > 0.02 * model.n_skin
    assert np.array_equal(baked.bind(model).skin(POSE), baked.fitted(POSE))
    # polish the nodes it misses worst at this pose (and their ring)
    miss = np.linalg.norm(baked.fitted(POSE) - ref[: model.n_skin], axis=1)
    miss[model.kinematic] = 0.0
    baked.polish_nodes = polish_nodes(miss, model.face.triangles, above_m=np.sort(miss)[-8])
    baked.polish = None
    fitted = baked.fitted(POSE)
    assert np.array_equal(baked.skin(POSE), fitted)  # unbound: the fit alone
    polished = baked.bind(model).skin(POSE)
    nodes = baked.polish.nodes
    others = np.setdiff1d(np.arange(model.n_skin), nodes)
    assert np.array_equal(polished[others], fitted[others])
    truth = ref[: model.n_skin]
    before = np.linalg.norm(fitted[nodes] - truth[nodes], axis=1)
    after = np.linalg.norm(polished[nodes] - truth[nodes], axis=1)
    assert after.mean() < 0.7 * before.mean(), (after.mean(), before.mean())
