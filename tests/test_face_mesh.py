"""The default head and user face meshes: regions, files, and the errors for bad meshes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from animajaw.errors import DataFileError
from animajaw.skin import regions as R
from animajaw.skin.face import Face, triangle_normals
from animajaw.skin.mesh_io import load_face, save_face
from animajaw.skin.params import SkinParams


@pytest.fixture(scope="module")
def face():
    return Face.procedural(1000)


@pytest.mark.parametrize("n", [1000, 5000])
def test_default_head_has_the_requested_resolution_and_every_region(n):
    f = Face.procedural(n)
    assert abs(f.n_nodes - n) < 0.1 * n
    for name in R.REGION_CODES:
        if name != "held":  # the procedural head is simulated everywhere
            assert f.region(name).size > 0, name
    assert {b.name for b in f.bones} == {"maxilla", "mandible", "upper_teeth", "lower_teeth"}


def test_default_head_reads_as_a_face(face):
    p, lab = face.points_m, face.labels
    front = p[:, 2] > 0.05
    nose = p[np.argmax(np.where(front, p[:, 2], -1))]
    assert abs(nose[0]) < 1e-9 and -0.02 < nose[1] < 0.01  # nose tip, the most forward point
    lips = p[np.isin(lab, (R.UPPER_LIP, R.LOWER_LIP))]
    assert -0.05 < lips[:, 1].mean() < -0.03  # mouth below the nose
    assert p[lab == R.ADAMS_APPLE][:, 1].max() < -0.1  # Adam's apple on the throat
    # outward normals on the front of the face
    n = triangle_normals(p, face.triangles)
    centres = p[face.triangles].mean(axis=1)
    facing = (centres[:, 2] > 0.07) & (np.abs(centres[:, 0]) < 0.02)
    assert np.all(n[facing, 2] > 0)
    # the mouth is a slit: upper and lower lip nodes face each other across it
    pairs = face.lip_pairs
    assert np.all(lab[pairs[:, 0]] == R.UPPER_LIP) and np.all(lab[pairs[:, 1]] == R.LOWER_LIP)
    gap = np.linalg.norm(p[pairs[:, 0]] - p[pairs[:, 1]], axis=1)
    assert gap.min() < 1e-3


def test_inner_layer_is_an_inward_offset(face):
    depth = np.linalg.norm(face.points_m - face.anchors_m, axis=1)
    assert np.allclose(depth, face.params.inner_depth_m)
    inward = np.einsum("ij,ij->i", face.points_m - face.anchors_m, face.normals)
    assert inward.min() > 0.5 * face.params.inner_depth_m  # along smoothed normals, still inward
    assert face.jaw_weight[face.region("lower_lip")].min() > 0.5
    assert face.jaw_weight[face.region("upper_face")].min() >= 0.0
    assert face.jaw_weight.max() <= 1.0


@pytest.mark.parametrize("suffix", [".ply", ".vtk", ".vtu"])
def test_round_trip_with_point_data_regions(face, tmp_path, suffix):
    path = save_face(face, tmp_path / f"face{suffix}")
    loaded = load_face(path)
    assert np.allclose(loaded.points_m, face.points_m)
    assert np.array_equal(loaded.labels, face.labels)
    assert np.array_equal(loaded.triangles, face.triangles)


@pytest.mark.parametrize("suffix", [".obj", ".stl"])
def test_sidecar_regions(face, tmp_path, suffix):
    path = save_face(face, tmp_path / f"face{suffix}")
    order = np.arange(face.n_nodes)
    if suffix == ".stl":  # a triangle soup: points are numbered as they first appear
        _, first = np.unique(face.triangles.ravel(), return_index=True)
        order = face.triangles.ravel()[np.sort(first)]
    labels = face.labels[order]
    side = tmp_path / "regions.json"
    side.write_text(json.dumps({"regions": [R.REGION_NAMES[c] for c in labels]}))
    loaded = load_face(path, side)
    assert loaded.n_nodes == face.n_nodes
    assert np.allclose(loaded.points_m, face.points_m[order], atol=1e-6)  # STL is float32
    assert np.array_equal(loaded.labels, labels)
    csv_side = tmp_path / "regions.csv"
    csv_side.write_text("index,region\n" + "\n".join(f"{i},{c}" for i, c in enumerate(labels)))
    assert np.array_equal(load_face(path, csv_side).labels, labels)


def _write(tmp_path, points, triangles, labels, name="bad.ply"):
    import meshio

    path = tmp_path / name
    meshio.write(path, meshio.Mesh(points, [("triangle", triangles)],
                                   point_data={"regions": np.asarray(labels, dtype=np.int32)}))
    return path


def test_non_manifold_mesh_is_refused(face, tmp_path):
    tri = face.triangles
    a, b = tri[0, 0], tri[0, 1]
    extra = np.vstack([tri, [[a, b, tri[5, 2]], [b, a, tri[9, 2]]]])
    path = _write(tmp_path, face.points_m, extra, face.labels)
    with pytest.raises(DataFileError, match=r"bad\.ply: triangles = .*manifold"):
        load_face(path)


def test_missing_region_is_named(face, tmp_path):
    labels = face.labels.copy()
    labels[labels == R.LOWER_LIP] = R.LOWER_FACE
    path = _write(tmp_path, face.points_m, face.triangles, labels)
    with pytest.raises(DataFileError, match="lower_lip"):
        load_face(path)


def test_millimetres_are_recognised(face, tmp_path):
    path = _write(tmp_path, face.points_m * 1000.0, face.triangles, face.labels)
    with pytest.raises(DataFileError) as err:
        load_face(path)
    msg = str(err.value)
    assert "size" in msg and "millimetres" in msg and "\n" not in msg


def test_bad_region_name_and_missing_array(face, tmp_path):
    path = save_face(face, tmp_path / "face.obj")
    side = tmp_path / "r.json"
    side.write_text(json.dumps({"regions": ["nose"] * face.n_nodes}))
    with pytest.raises(DataFileError, match="'nose'"):
        load_face(path, side)
    with pytest.raises(DataFileError, match="point_data"):
        load_face(path)
    short = tmp_path / "short.csv"
    short.write_text("0\n1\n")
    with pytest.raises(DataFileError, match="one per point"):
        load_face(path, short)


def _areas(points, triangles):
    p = points[triangles]
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


@pytest.mark.parametrize("n", [5000, 20000])
def test_inner_layer_has_no_slivers_where_the_jaw_moves_it(n):
    """Offset along the skin's own normals, the inner layer's triangles at the chin and lips
    shrank to 1-4 % of the skin's (curvature radii near the 6 mm depth); along the smoothed
    normals none is below a quarter where the jaw moves the layer (jaw weight over 0.1; the tip
    of the procedural nose, a sliver of 0.17, takes 0.06 of the jaw's motion)."""
    f = Face.procedural(n)
    moved = f.jaw_weight[f.triangles].max(axis=1) > 0.1
    ratio = _areas(f.anchors_m, f.triangles) / _areas(f.points_m, f.triangles)
    assert ratio[moved].min() > 0.25
    raw = f.points_m - f.params.inner_depth_m * f.normals
    assert (_areas(raw, f.triangles) / _areas(f.points_m, f.triangles))[moved].min() < 0.15


@pytest.mark.parametrize("n", [5000, 10000, 20000])
def test_rows_beside_the_mouth_are_evenly_spaced(n):
    """The mouth row lies on the mouth key and the rows next to it are as far from it as the
    rows are from each other (a row snapped onto the key left one at half the spacing)."""
    f = Face.procedural(n)
    p = f.points_m
    mid = np.abs(p[:, 0]) < 1e-9
    mid &= ~np.isin(np.arange(f.n_nodes), f.lip_pairs[:, 1])  # the slit's upper copy only
    y = np.unique(np.round(p[mid, 1], 7))[::-1]
    mouth = np.argmin(np.abs(y - p[f.lip_pairs[:, 0], 1].max()))
    steps = -np.diff(y[mouth - 3: mouth + 4])
    assert steps.min() > 0.6 * np.median(steps)


def test_lips_share_their_jaw_weight_at_the_corners():
    """Facing slit nodes: towards the corners the two lips' jaw weights meet (the jump across
    the slit within 6 mm of a corner is less than 0.6 of what it is without the ties); in the
    middle of the mouth the lower lip goes with the jaw and the upper with the skull."""
    jumps = {}
    for fraction in (SkinParams().lip_tie_fraction, 0.0):
        f = Face.procedural(20000, params=SkinParams(lip_tie_fraction=fraction))
        pairs = f.lip_pairs
        x = np.abs(f.points_m[pairs[:, 0], 0])
        jumps[fraction] = f.jaw_weight[pairs[:, 1]] - f.jaw_weight[pairs[:, 0]]
    # (at the corners themselves both lips are one modiolus, with one weight, ties or not)
    near = (x > x.max() - 0.006) & ~f.modiolus[pairs[:, 0]]
    assert near.sum() >= 4
    tied, untied = jumps[SkinParams().lip_tie_fraction], jumps[0.0]
    assert np.all(tied[near] < 0.6 * untied[near])
    assert tied[np.argmin(x)] > 0.5
