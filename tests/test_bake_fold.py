"""The baked skin's mirror fold: the skin at a pose with the jaw shifted left is the mirror
image of the one shifted right, so a bake fits the half of the pose box with tx >= 0 and
mirrors the other half (skin.mirror: MirrorFold, mirror_partner, face_mirror; skin.baked.fit_baked).

Checked here: the physics the fold rests on (Newton's rest states at mirrored poses are
mirror images, on the procedural head exactly and on the MakeHuman head within its lip
midline's 0.06 mm; without the tissue term the skin under the chin buckles towards the side
the jaw is shifted to, with it that skin follows the shift smoothly); what counts as symmetric; that a folded fit follows a rest state that jumps at tx = 0
where an unfolded one cannot; and that the fold survives the bake file.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from animajaw.kinematics.envelope import PHYSIOLOGICAL
from animajaw.kinematics.pose import JawPose
from animajaw.skin.bake_io import load_bake, save_bake
from animajaw.skin.bake_samples import SampleSolver, envelope_for_mode, envelope_poses
from animajaw.skin.baked import fit_baked
from animajaw.skin.mirror import face_mirror, fold_for, mirror_partner
from animajaw.skin.face import Face
from animajaw.skin.model import SkinModel

#: A pose where the MakeHuman head's skin under the chin buckles sideways (jaw wide open, the
#: Adam's apple up and forward; found by the open-mode bake's largest misses before the fold).
BUCKLED = (math.radians(36.0), 0.5e-3, -0.0109, 0.0107, 0.0175, 0.0143)


def _mirror_pose(p):
    q = np.array(p, dtype=float)
    q[1] = -q[1]
    return q


def _rest_state(model, pose):
    solver = SampleSolver(model)
    rest = solver.rest()
    s = solver.walk(1, np.zeros(6), rest.x_free, np.asarray(pose, dtype=float), _steps())
    assert s.converged
    kin = model.kinematic_positions(JawPose.from_array(pose))
    return model.compose(kin, s.x_free)[: model.n_skin]


def _steps():
    from animajaw.skin.bake_samples import WalkSteps

    return WalkSteps()


@pytest.mark.parametrize("face, bound_m", [(lambda: Face.procedural(1500), 1e-7),
                                           (lambda: Face.default(5000), 2e-4)],
                         ids=["procedural", "makehuman"])
def test_rest_states_at_mirrored_poses_are_mirror_images(face, bound_m):
    """Newton's rest states (each walked from rest) at a pose and at its mirror image are
    mirror images of each other: exactly on the procedural head; on the MakeHuman head within
    its lip midline's offset from x = 0 (its nodes 0.06 mm off the plane)."""
    face = face()
    env = envelope_for_mode(PHYSIOLOGICAL, "open")
    partner = face_mirror(face, env)
    assert partner is not None
    model = SkinModel(face, "open")
    pose = (math.radians(20.0), 3e-3, -4e-3, 5e-3, 8e-3, 6e-3)
    right, left = _rest_state(model, pose), _rest_state(model, _mirror_pose(pose))
    rest = _rest_state(model, np.zeros(6))
    fold = fold_for(partner, rest)
    gap = np.linalg.norm(fold.mirrored(right) - left, axis=1).max()
    assert gap <= bound_m, gap
    # and the pose is not symmetric in effect: the two states differ by millimetres
    assert np.linalg.norm(right - left, axis=1).max() > 1e-3


def _chin_shift(model, tx_m):
    """The largest sideways difference (m) of the throat's midline under the chin between the
    rest states at ``BUCKLED`` with the jaw shifted by +tx and by -tx."""
    face = model.face
    pose = np.array(BUCKLED)
    pose[1] = tx_m
    right, left = _rest_state(model, pose), _rest_state(model, _mirror_pose(pose))
    midline = np.flatnonzero((np.abs(face.points_m[:, 0]) < 1e-6) & (face.points_m[:, 1] < -0.07))
    assert midline.size
    dx = right[midline, 0] - left[midline, 0]
    return float(dx[np.argmax(np.abs(dx))])


def test_the_skin_under_the_chin_follows_the_jaw_shift_without_the_buckle_the_tissue_stops():
    """Why the fold was made: on the MakeHuman head at a wide-open pose with the Adam's apple up
    and forward, the skin on the throat's midline under the chin of the springs without the
    tissue term buckles sideways by millimetres, to the side of the jaw's lateral shift, for a
    shift of half a millimetre either way (across tx = 0 the rest state jumps). With the tissue
    it follows the shift smoothly: a tenth of the shift, a tenth of the response."""
    from animajaw.skin.params import SkinParams

    loose = SkinModel(Face.default(5000, params=SkinParams(tissue_stiffness_n_m3=0.0)), "open")
    assert _chin_shift(loose, 0.5e-3) > 2e-3  # pushed to +x when the jaw shifts to +x
    model = SkinModel(Face.default(5000), "open")
    big, small = _chin_shift(model, 0.5e-3), _chin_shift(model, 0.05e-3)
    assert 0 < big < 2e-3 and 0.7 < big / (10 * small) < 1.3, (big, small)


def _toy(n_side=6):
    """A symmetric toy 'skin': points at +-x and on the midline, one triangle fan."""
    rng = np.random.default_rng(0)
    half = rng.uniform([0.005, -0.05, 0.0], [0.05, 0.05, 0.05], size=(n_side, 3))
    mid = np.column_stack([np.zeros(3), rng.uniform(-0.05, 0.05, (3, 2))])
    pts = np.vstack([half, half * [-1, 1, 1], mid])
    tri = np.array([[0, 1, 2 * n_side], [n_side, n_side + 1, 2 * n_side]])
    return pts, tri


def test_what_counts_as_symmetric():
    pts, tri = _toy()
    partner = mirror_partner(pts, tri)
    assert partner is not None
    assert np.array_equal(partner[partner], np.arange(len(pts)))
    assert np.allclose(pts[partner] * [-1, 1, 1], pts)
    moved = pts.copy()
    moved[0, 1] += 1e-3  # a node 1 mm from its mirror image
    assert mirror_partner(moved, tri) is None
    assert mirror_partner(pts, np.array([[0, 1, 12]])) is None  # a triangle without its image
    weight = np.zeros(len(pts))
    weight[0] = 0.01  # a weight on one side only
    assert mirror_partner(pts, tri, (weight,)) is None
    assert mirror_partner(pts, tri, (np.ones(len(pts)),)) is not None
    # the envelope too: a lateral range not symmetric about 0 gives no fold
    from dataclasses import replace

    assert PHYSIOLOGICAL.mirror_symmetric
    assert not replace(PHYSIOLOGICAL, lateral_m=(-0.010, 0.008)).mirror_symmetric


def _jumping_skins(pts, poses):
    """A rest state that jumps across tx = 0: a smooth motion of every node, and the midline
    nodes pushed to the side of tx, by up to 3 mm as the hinge opens (as the chin's skin is)."""
    out = []
    for p in poses:
        h, tx = p[0], p[1]
        s = pts.copy()
        s[:, 1] -= 0.02 * np.sin(h) * (pts[:, 2] + 0.05)
        s[:, 0] += 0.5 * tx * (1.0 + pts[:, 1])
        buckle = 3e-3 * (h / 0.65) ** 2 * np.sign(tx)
        s[pts[:, 0] == 0.0, 0] += buckle
        out.append(s)
    return np.stack(out)


def test_a_folded_fit_follows_a_state_that_jumps_at_tx_0_and_an_unfolded_one_cannot():
    pts, tri = _toy()
    env = envelope_for_mode(PHYSIOLOGICAL, "open")
    train = np.vstack([np.zeros((1, 6)), envelope_poses(env, 400, seed=1)])
    test = envelope_poses(env, 60, seed=99, density="uniform")
    skins = _jumping_skins(pts, train)
    partner = mirror_partner(pts, tri)
    folded = fit_baked({}, train, skins, skins[0], tri, mirror=partner)
    plain = fit_baked({}, train, skins, skins[0], tri)
    assert folded.record["mirror_fold"] and not plain.record["mirror_fold"]
    truth = _jumping_skins(pts, test)

    def worst(model):
        return max(np.linalg.norm(model.skin(JawPose.from_array(p)) - t, axis=1).max()
                   for p, t in zip(test, truth))

    assert worst(folded) < 1e-5, worst(folded)
    assert worst(plain) > 5e-4, worst(plain)


def _folded_toy_bake(path, samples):
    """(a folded fit of the toy skin to ``samples`` poses, the file it is saved to)."""
    pts, tri = _toy()
    env = envelope_for_mode(PHYSIOLOGICAL, "open")
    train = np.vstack([np.zeros((1, 6)), envelope_poses(env, samples, seed=1)])
    skins = _jumping_skins(pts, train)
    model = fit_baked({"mode": "open"}, train, skins, skins[0], tri,
                      mirror=mirror_partner(pts, tri))
    return model, save_bake(path, model, train)


def test_the_fold_survives_the_bake_file(tmp_path):
    env = envelope_for_mode(PHYSIOLOGICAL, "open")
    model, path = _folded_toy_bake(tmp_path / "fold.npz", 200)
    again = load_bake(path)
    assert again.fold is not None
    assert np.array_equal(again.fold.partner, model.fold.partner)
    for p in envelope_poses(env, 8, seed=7, density="uniform"):
        pose = JawPose.from_array(p)
        assert np.array_equal(again.skin(pose), model.skin(pose))
        mirrored = JawPose.from_array(_mirror_pose(p))
        assert np.allclose(again.skin(mirrored), model.fold.mirrored(model.skin(pose)), atol=1e-7)


def test_a_bake_file_whose_fold_does_not_fit_is_refused_in_one_line(tmp_path):
    from animajaw.errors import DataFileError

    _, path = _folded_toy_bake(tmp_path / "fold.npz", 60)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["mirror_partner"] = arrays["mirror_partner"][:-1]  # one node short
    np.savez(path, **arrays)
    with pytest.raises(DataFileError) as err:
        load_bake(path)
    line = str(err.value)
    assert "\n" not in line and str(path) in line and "mirror fold" in line, line
