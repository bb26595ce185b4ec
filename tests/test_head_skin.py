"""The default (MakeHuman) head's skin over the whole pose envelope, at 5k and 20k nodes, in both
skin modes: connected, stretched within the stated bounds, the bones and teeth under it; the open
mouth shows the incisors, the chewing mouth stays sealed while the chin follows the jaw, the
Adam's apple's rise shows in profile."""

from __future__ import annotations

import numpy as np
import pytest

from animajaw.kinematics.envelope import PHYSIOLOGICAL
from animajaw.kinematics.pose import JawPose, hinge_rotation
from animajaw.motions.chewing import chew
from animajaw.skin import regions as R
from animajaw.skin.face import Face, closed_surface, triangle_normals
from animajaw.skin.model import CHEWING_LIP_SHARE, CHEWING_MAX_HINGE_RAD, SkinModel, blended_jaw_motion
from animajaw.skin.simulator import SkinSimulator

pv = pytest.importorskip("pyvista")

TOL_N = 1e-5
#: Stated bounds on skin-skin spring length / initial length over the pose envelope. Open mode:
#: the most stretched springs are the short ones where the free skin leaves each modiolus (the
#: mouth's corner, which moves as a unit) at the widest opening, 37 degrees of hinge (a 60 mm
#: incisal gape): 3.66x at 5k nodes (5,211), 4.51x at 20k (20,611), measured. Chewing mode,
#: tested to its own range (18 degrees): the skin between the sealed lips and the chin, 2.61x
#: and 2.35x.
MAX_STRETCH = {"open": 4.8, "chewing": 2.8}
#: the mandible, the maxilla and the teeth stay at least this deep under the skin at every pose
MIN_DEPTH_M = 1e-3
BONES = ("mandible", "maxilla", "upper_teeth", "lower_teeth")


def envelope_extremes(h_max=None):
    """The pose envelope's extremes (animajaw.kinematics.envelope.PHYSIOLOGICAL), up to hinge
    ``h_max`` (default: the envelope's own): the widest opening at both ends of its coupled
    forward translation, full protrusion, the lateral extremes at half the opening, and the
    widest opening with the full lateral shift allowed there (each with the translation in the
    middle of its band)."""
    env, g = PHYSIOLOGICAL, PHYSIOLOGICAL.geometry
    h_max = env.hinge_rad[1] if h_max is None else min(h_max, env.hinge_rad[1])

    def on_path(hinge, s_m, lateral_m=0.0):
        t = s_m * g.path_direction
        return JawPose(hinge, (lateral_m, float(t[1]), float(t[2])))

    lo, hi = env.path_bounds(h_max)
    half = 0.5 * h_max
    mid = float(np.mean(env.path_bounds(half)))
    mid_max = float(np.mean(env.path_bounds(h_max)))
    return {
        "widest-retruded": on_path(h_max, float(lo)),
        "widest-protruded": on_path(h_max, float(hi)),
        "protruded-closed": on_path(0.0, float(env.path_bounds(0.0)[1])),
        "lateral-left": on_path(half, mid, float(env.lateral_bounds(half)[1])),
        "lateral-right": on_path(half, mid, float(env.lateral_bounds(half)[0])),
        "widest-left": on_path(h_max, mid_max, float(env.lateral_bounds(h_max)[1])),
        "widest-right": on_path(h_max, mid_max, float(env.lateral_bounds(h_max)[0])),
    }


EXTREMES = {"open": envelope_extremes(), "chewing": envelope_extremes(CHEWING_MAX_HINGE_RAD)}


@pytest.fixture(scope="module")
def faces():
    return {5000: Face.default(5000), 20000: Face.default(20000)}


def _cells(triangles):
    return np.column_stack([np.full(len(triangles), 3), triangles]).ravel()


def depths(skin_m: np.ndarray, triangles: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Depth (k,) m of ``points`` under the skin: the distance to the skin surface (pyvista's
    implicit distance), positive inside the head, negative outside. Inside is inside the skin
    closed over its openings (``closed_surface``: the mouth and the neck capped)."""
    skin = pv.PolyData(skin_m, _cells(triangles))
    dist = np.abs(pv.PolyData(points).compute_implicit_distance(skin)["implicit_distance"])
    cp, ct = closed_surface(skin_m, triangles)
    closed = pv.PolyData(cp, _cells(ct))
    inside = pv.PolyData(points).select_interior_points(closed, method="signed_distance",
                                                        check_surface=False)["selected_points"]
    return np.where(inside.astype(bool), dist, -dist)


def _walk(face, mode, name, bones_every):
    model = SkinModel(face, mode)
    target = EXTREMES[mode][name]
    assert PHYSIOLOGICAL.contains(target, tol=1e-9)
    sim = SkinSimulator(model, "newton", tol_n=TOL_N)
    steps = int(max(np.ceil(np.rad2deg(target.hinge_rad) / 0.5),
                    np.ceil(np.abs(target.translation_m).max() / 2.5e-4)))
    n, tri = model.n_skin, face.triangles
    rest_normals = triangle_normals(sim.rest_m[:n], tri)
    worst, shallowest = 0.0, np.inf
    for s in range(1, steps + 1):
        f = s / steps
        pose = JawPose(f * target.hinge_rad, tuple(f * np.array(target.translation_m)))
        frame = sim.step(pose)
        d = frame.diagnostics
        assert d.converged, (s, d)
        worst = max(worst, d.max_stretch)
        assert d.max_stretch < MAX_STRETCH[mode], (s, d)
        now = triangle_normals(frame.positions_m[:n], tri)
        assert np.einsum("ij,ij->i", rest_normals, now).min() > 0, (s, "a triangle turned over")
        if s % bones_every == 0 or s == steps:
            bones = model.bone_positions(pose)
            deepest = min(depths(frame.positions_m[:n], tri, bones[b]).min() for b in BONES)
            shallowest = min(shallowest, deepest)
            assert deepest > MIN_DEPTH_M, (s, name, deepest)
    return worst, shallowest


@pytest.mark.slow
@pytest.mark.parametrize("n_nodes", [5000, 20000])
@pytest.mark.parametrize("mode", ["open", "chewing"])
@pytest.mark.parametrize("name", list(EXTREMES["open"]))
def test_skin_stays_connected_over_the_envelope(faces, n_nodes, mode, name):
    """From rest to each extreme in small steps (half a degree of hinge or 0.25 mm of translation
    each): every frame converges, no skin spring beyond the stated stretch, no triangle turned
    over, and the jaw bones and teeth at least 1 mm under the skin (checked every 2 degrees at
    5k nodes, every 4 at 20k, and at the extreme)."""
    worst, _ = _walk(faces[n_nodes], mode, name, bones_every=4 if n_nodes == 5000 else 8)
    assert worst > 1.05  # the skin was really strained


def test_the_bones_lie_inside_the_head_at_rest(faces):
    """The depth check's sign is the right way round: at rest every bone and tooth is inside,
    the jaw bones about a centimetre deep; an eye, which stands out of its socket, is partly
    outside."""
    face = faces[5000]
    model = SkinModel(face, "open")
    sim = SkinSimulator(model, "newton", tol_n=TOL_N)
    rest = model.bone_positions(JawPose())
    skin = sim.rest_m[: model.n_skin]
    for name in BONES:
        assert depths(skin, face.triangles, rest[name]).min() > 1.5e-3, name
    assert np.median(depths(skin, face.triangles, rest["mandible"])) > 8e-3
    assert depths(skin, face.triangles, rest["l_eye"]).min() < 0


def _open_to(face, hinge_deg, mode="open"):
    """Walk the skin along the envelope's coupled path (the middle of its band) to ``hinge_deg``."""
    env, g = PHYSIOLOGICAL, PHYSIOLOGICAL.geometry
    model = SkinModel(face, mode)
    sim = SkinSimulator(model, "newton", tol_n=TOL_N)
    steps = int(np.ceil(hinge_deg / 0.5))
    for k in range(1, steps + 1):
        h = np.deg2rad(hinge_deg * k / steps)
        t = float(np.mean(env.path_bounds(h))) * g.path_direction
        frame = sim.step(JawPose(h, (0.0, float(t[1]), float(t[2]))))
    return model, frame


def _midline_slit(face, code):
    on_b = np.zeros(face.n_nodes, dtype=bool)
    on_b[face.lip_pairs.ravel()] = True
    return np.flatnonzero(on_b & (face.labels == code) & (np.abs(face.points_m[:, 0]) < 0.004))


@pytest.mark.parametrize("n_nodes", [5000, 20000])
def test_an_open_mouth_shows_the_incisors(faces, n_nodes):
    """At 22 degrees of hinge the lips at the midline part by at least 70 % of the incisal gape,
    and seen from the front neither lip covers the edges of the central incisors: the upper
    lip's edge is above the upper incisors' and the lower lip's below the lower incisors'."""
    face = faces[n_nodes]
    model, frame = _open_to(face, 22.0)
    x = frame.positions_m[: face.n_nodes]
    bones = model.bone_positions(frame.pose)

    def edge(points, upper):
        central = points[np.abs(points[:, 0]) < 0.004]
        return central[:, 1].min() if upper else central[:, 1].max()

    upper_edge, lower_edge = edge(bones["upper_teeth"], True), edge(bones["lower_teeth"], False)
    gape = upper_edge - lower_edge
    upper_lip = x[_midline_slit(face, R.UPPER_LIP), 1].min()
    lower_lip = x[_midline_slit(face, R.LOWER_LIP), 1].max()
    assert gape > 0.02  # the teeth really parted
    assert upper_lip - lower_lip >= 0.7 * gape
    assert upper_lip > upper_edge and lower_lip < lower_edge


@pytest.mark.parametrize("n_nodes", [5000, 20000])
def test_chewing_keeps_the_lips_sealed_while_the_chin_follows_the_jaw(faces, n_nodes):
    """Chewing mode at the chew's widest gape: the slit stays closed (under 0.5 mm wider than at
    rest) and the skin at the chin moves at least 80 % as far as the bony chin under it."""
    face = faces[n_nodes]
    traj = chew(cycles=1, rate_hz=30.0)
    widest = int(np.argmax(traj.hinge_rad))
    model = SkinModel(face, "chewing")
    sim = SkinSimulator(model, "newton", tol_n=TOL_N)
    for i in range(widest + 1):
        frame = sim.step(traj.pose(i))
        assert frame.diagnostics.lip_gap_m < 5e-4
    pose = traj.pose(widest)
    assert np.rad2deg(pose.hinge_rad) > 8.0  # a real chewing gape
    # the chin: the most forward skin node at the midline 25-35 mm below the slit, and the bone
    # under it
    p = face.points_m
    drop = p[face.lip_pairs.ravel(), 1].min() - p[:, 1]
    below = (np.abs(p[:, 0]) < 0.003) & (drop > 0.025) & (drop < 0.035)
    chin = np.flatnonzero(below)[np.argmax(p[below, 2])]
    mandible = next(b for b in face.bones if b.name == "mandible")
    bone = mandible.points[np.argmin(np.linalg.norm(mandible.points - p[chin], axis=1))]
    bone_moved = np.linalg.norm(model.bone_positions(pose)["mandible"][
        np.argmin(np.linalg.norm(mandible.points - p[chin], axis=1))] - bone)
    skin_moved = np.linalg.norm(frame.positions_m[chin] - sim.rest_m[chin])
    assert bone_moved > 0.01
    assert skin_moved >= 0.8 * bone_moved


def test_the_adams_apple_rise_shows_in_profile(faces):
    """A 12 mm rise of the throat channel (swallowing) moves the throat skin at the larynx by at
    least 8 mm, the front of the neck's profile with it, and it all comes back down."""
    face = faces[5000]
    model = SkinModel(face, "open")
    sim = SkinSimulator(model, "newton", tol_n=TOL_N)
    apple = face.region("adams_apple")
    peak = apple[np.argmax(face.throat_skin_weight[apple])]
    profile = np.flatnonzero((np.abs(face.points_m[:, 0]) < 0.002) & (face.labels == R.THROAT))
    for k in range(1, 13):
        frame = sim.step(JawPose(throat_m=(0.001 * k, 0.0)))
        assert frame.diagnostics.converged
    moved = frame.positions_m[peak] - sim.rest_m[peak]
    assert moved[1] >= 0.008
    assert np.linalg.norm(frame.positions_m[profile] - sim.rest_m[profile], axis=1).max() >= 0.008
    for k in range(11, -1, -1):
        frame = sim.step(JawPose(throat_m=(0.001 * k, 0.0)))
    assert np.abs(frame.positions_m[peak] - sim.rest_m[peak]).max() < 1e-3


def test_chewing_lips_are_one_rigid_body_with_their_anchors(faces):
    """Chewing mode, sealed: both lips, and their own anchors, take CHEWING_LIP_SHARE of the jaw's
    pose (a rigid motion, so the slit cannot open); the chin's anchors take the jaw's field with
    the lips held at that share, and the bending targets turn with each anchor's share."""
    face = faces[5000]
    model = SkinModel(face, "chewing")
    n = model.n_skin
    pose = JawPose(np.deg2rad(12.0), (0.002, -0.001, 0.002))
    x = model.kinematic_positions(pose)
    lips = np.isin(face.labels, (R.UPPER_LIP, R.LOWER_LIP))
    share = np.full(lips.sum(), CHEWING_LIP_SHARE)
    assert np.abs(x[:n][lips] - blended_jaw_motion(pose, face.pivot_m, face.points_m[lips], share)).max() < 1e-12
    assert np.abs(x[n:][lips] - blended_jaw_motion(pose, face.pivot_m, face.anchors_m[lips], share)).max() < 1e-12
    # a rigid motion: distances between lip nodes are kept
    i, j = np.flatnonzero(lips)[[0, -1]]
    assert abs(np.linalg.norm(x[i] - x[j]) - np.linalg.norm(face.points_m[i] - face.points_m[j])) < 1e-12
    w = model.anchor_weight
    assert np.allclose(w[lips], CHEWING_LIP_SHARE)
    chin = face.labels == R.LOWER_FACE
    assert w[chin].max() > 0.9  # the chin's tissue goes with the jaw
    bend = model.system.coupling
    target = bend.targets(x[n:])
    rest = bend.area[:, None] * bend.target_rest
    k = np.flatnonzero(chin)[np.argmax(w[chin])]
    assert np.abs(target[k] - hinge_rotation(w[k] * pose.hinge_rad) @ rest[k]).max() < 1e-12
