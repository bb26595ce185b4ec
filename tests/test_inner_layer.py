"""Skin pushed through its inner layer: found (``SkinModel.through_inner_layer``), warned of by
the simulator, refused by the bake. Every level of the default head holds, the finest too; without
the tissue term (``SkinParams.tissue_stiffness_n_m3``) the levels finer than 15,278 nodes do not
(the pre-tension pushes the chin's skin through)."""

from __future__ import annotations

import numpy as np
import pytest

from animajaw.kinematics.pose import JawPose
from animajaw.skin.face import Face
from animajaw.skin.model import SkinModel
from animajaw.skin.simulator import SkinSimulator


def _outward(face):
    d = face.points_m - face.anchors_m
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def test_nodes_under_their_own_anchor_are_found_at_any_pose():
    face = Face.procedural(600)
    model = SkinModel(face, "open")
    n = model.n_skin
    for pose in (JawPose(), JawPose(0.4, (0.0, -0.004, 0.006))):
        skin = model.kinematic_positions(pose)[:n]  # every node carried with its anchor
        assert model.through_inner_layer(skin, pose).size == 0
        anchors = model.anchor_positions(pose)
        turn = model.anchor_rotations(pose)
        up = np.einsum("nij,nj->ni", turn, _outward(face))
        pushed = skin.copy()
        k = [5, n // 2]
        pushed[k] = anchors[k] - 1e-3 * up[k]  # a millimetre past the anchor
        pushed[7] = anchors[7] + 1e-4 * up[7]  # just short of it: still outside
        np.testing.assert_array_equal(model.through_inner_layer(pushed, pose), sorted(k))
    # the layer turns with the jaw: a jaw node outside its turned anchor along a direction
    # that pointed inwards at rest is outside (it would not be, were the turn left out)
    pose = JawPose(0.6)
    jaw = np.flatnonzero(face.jaw_weight > 0.999)
    rest_up = _outward(face)[jaw]
    up = np.einsum("nij,nj->ni", model.anchor_rotations(pose)[jaw], rest_up)
    c = np.einsum("ij,ij->i", up, rest_up)[:, None] + 0.1
    v = up - c * rest_up  # v . rest_up = -0.1, v . up = sin^2 - 0.1 cos > 0
    assert (np.einsum("ij,ij->i", v, up) > 0).all()
    skin = model.kinematic_positions(pose)[:n]
    skin[jaw] = model.anchor_positions(pose)[jaw] + 1e-3 * v
    assert model.through_inner_layer(skin, pose).size == 0

@pytest.mark.parametrize("nodes", [3000, 5000, 15000, 20000, pytest.param(50000, marks=pytest.mark.slow)])
@pytest.mark.parametrize("mode", ["open", "chewing"])
def test_the_default_heads_levels_hold_their_skin_outside_the_inner_layer(nodes, mode):
    sim = SkinSimulator(SkinModel(Face.default(nodes), mode), "newton")
    assert sim.rest_through == 0
    # and with a margin: the closest node stays most of the layer's depth out
    model = sim.model
    depth = np.einsum("ij,ij->i", sim.rest_m[: model.n_skin] - model.face.anchors_m,
                      _outward(model.face))
    assert depth.min() > 0.5 * model.face.params.inner_depth_m


def test_without_the_tissue_a_fine_level_is_pushed_through_warned_of_and_not_baked(tmp_path, caplog):
    from animajaw.bake.engine import BakeError, run_bake
    from animajaw.skin.params import SkinParams

    face = Face.default(20000, params=SkinParams(tissue_stiffness_n_m3=0.0))
    model = SkinModel(face, "open")
    with caplog.at_level("WARNING", logger="animajaw.skin.simulator"):
        sim = SkinSimulator(model, "newton")
    assert sim.rest_through > 100
    assert f"{sim.rest_through} of the {model.n_skin} nodes" in caplog.text
    out = tmp_path / "fine.npz"
    with pytest.raises(BakeError, match=rf"{sim.rest_through} of its {model.n_skin} skin nodes settle "
                                        r"under their inner layer at rest"):
        run_bake(face, "open", out, samples=2, workers=1, progress=False)
    assert not out.exists() and not list(tmp_path.iterdir())
