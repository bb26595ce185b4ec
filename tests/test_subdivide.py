"""Refinement of the skin: the partial level (``split_where``: red-green closure, Loop's edge
rule) and the choice among levels (``mesh_io`` nearest node count)."""

from __future__ import annotations

import numpy as np
import pytest

from animajaw.skin import regions as R
from animajaw.skin.subdivide import level_counts, loop_subdivide, split_where


def _grid(n: int = 8, bump: bool = False):
    """An n x n grid of squares, each cut into two triangles wound counter-clockwise seen
    from +z; ``bump``: the points lifted onto z = x^2 - y^2 / 2 + x y."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    x, y = i.ravel() / n, j.ravel() / n
    z = x ** 2 - 0.5 * y ** 2 + x * y if bump else np.zeros_like(x)
    pts = np.column_stack([x, y, z])
    v = lambda a, b: a * (n + 1) + b  # noqa: E731
    tri = []
    for a in range(n):
        for b in range(n):
            tri += [(v(a, b), v(a + 1, b), v(a + 1, b + 1)), (v(a, b), v(a + 1, b + 1), v(a, b + 1))]
    return pts, np.array(tri)


def _signed_area_z(pts, tri):
    p = pts[tri]
    return 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2]


def _edge_counts(tri):
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return counts


def test_split_where_keeps_a_flat_mesh_conforming_and_wound_as_before():
    pts, tri = _grid()
    centre = pts[tri].mean(axis=1)
    marked = np.linalg.norm(centre[:, :2] - 0.5, axis=1) < 0.2
    sub = split_where(pts, tri, marked)
    # every marked triangle became four, and the closure added whole triangles only
    assert len(sub.triangles) >= len(tri) + 3 * marked.sum()
    assert np.allclose(sub.points[: len(pts)], pts)  # the old vertices keep their place
    # conforming: no edge in more than two triangles, the boundary only where it was (4n edges
    # of the square, none inside), and no split edge left in the mesh (no hanging vertex)
    counts = _edge_counts(sub.triangles)
    assert counts.max() == 2 and (counts == 1).sum() == 4 * 8
    left = {tuple(e) for e in np.sort(sub.triangles[:, [0, 1]], axis=1)}
    left |= {tuple(e) for e in np.sort(sub.triangles[:, [1, 2]], axis=1)}
    left |= {tuple(e) for e in np.sort(sub.triangles[:, [2, 0]], axis=1)}
    assert not left & {tuple(e) for e in sub.edges}
    # the same square covered once, every triangle wound as its parent was
    area = _signed_area_z(sub.points, sub.triangles)
    assert area.min() > 0 and np.isclose(area.sum(), 1.0)
    # the unmarked triangles away from the marked disc are untouched
    far = np.linalg.norm(centre[:, :2] - 0.5, axis=1) > 0.45
    kept = {tuple(t) for t in sub.triangles}
    assert all(tuple(t) in kept for t in tri[far])


def test_split_where_places_new_vertices_by_loops_edge_rule():
    """Interior edge (a, b) with opposite corners c, d: 3/8 (a + b) + 1/8 (c + d); a boundary
    edge: its midpoint. Checked against the opposite corners found here from the triangles."""
    pts, tri = _grid(6, bump=True)
    sub = split_where(pts, tri, np.ones(len(tri), dtype=bool))
    for e, (a, b) in enumerate(sub.edges):
        opp = [t[[k for k in range(3) if t[k] not in (a, b)][0]] for t in tri
               if a in t and b in t]
        expect = 0.5 * (pts[a] + pts[b]) if len(opp) == 1 else (
            0.375 * (pts[a] + pts[b]) + 0.125 * (pts[opp[0]] + pts[opp[1]]))
        assert sub.boundary[e] == (len(opp) == 1)
        np.testing.assert_allclose(sub.points[len(pts) + e], expect, atol=1e-12)
    # all marked: the same triangles as a Loop level's, which splits everything
    loop = loop_subdivide(pts, tri)
    assert len(sub.triangles) == len(loop.triangles) and len(sub.points) == len(loop.points)


def test_split_where_closes_two_split_edges_into_a_red_triangle():
    """Two marked triangles on either side of a third leave it with two split edges; the
    closure splits it in four too, so no triangle is ever cut in three."""
    pts, tri = _grid(4)
    marked = np.zeros(len(tri), dtype=bool)
    marked[[0, 2]] = True  # triangle 1 lies between them, sharing an edge with each
    sub = split_where(pts, tri, marked)
    counts = _edge_counts(sub.triangles)
    assert counts.max() == 2
    parents = {tuple(e) for e in sub.edges}
    for t in tri:
        k = sum(tuple(sorted((t[i], t[(i + 1) % 3]))) in parents for i in range(3))
        assert k in (0, 1, 3)
    sides = [tuple(sorted((tri[1][i], tri[1][(i + 1) % 3]))) for i in range(3)]
    assert all(e in parents for e in sides)


def test_level_counts_follow_loops_euler_bookkeeping():
    pts, tri = _grid(5)
    edges = len(R.edges_of(tri))
    counts = level_counts(len(pts), edges, len(tri), 10_000)
    sub = loop_subdivide(pts, tri)
    sub2 = loop_subdivide(sub.points, sub.triangles)
    assert counts[:3] == [len(pts), len(sub.points), len(sub2.points)]
    assert counts[-2] < 10_000 <= counts[-1]


@pytest.mark.parametrize("wanted, level", [(5000, "half"), (15000, "full"), (20000, "half"),
                                           (50000, "full")])
def test_default_head_takes_the_resolution_nearest_the_nodes_asked(wanted, level):
    """Between two Loop levels the head also has a level with its moving skin one level finer;
    ``--nodes`` gets whichever of them is nearest on a log scale."""
    from animajaw.skin.mesh_io import _default_arrays, default_face, default_nodes

    _, (points, tris, labels, *_rest) = _default_arrays()
    full = level_counts(len(points), len(R.edges_of(tris)), len(tris), 200_000)
    face = default_face(wanted)
    assert face.n_nodes == default_nodes(wanted)
    assert (face.n_nodes in full) == (level == "full")
    assert all(abs(np.log(face.n_nodes / wanted)) <= abs(np.log(v / wanted)) for v in full)


def test_moving_skin_refinement_keeps_the_head_a_mirror_image_and_the_still_skin_as_it_was():
    """The half level splits only the coarse moving skin: the skin held by the skull keeps the
    level below's vertices and triangles, the lips (already twice as fine) and their slit get no
    new vertex, and the head stays its own mirror image (what the bake's fold needs)."""
    from animajaw.kinematics.envelope import PHYSIOLOGICAL
    from animajaw.skin.bake_samples import envelope_for_mode
    from animajaw.skin.mesh_io import default_face
    from animajaw.skin.mirror import face_mirror

    coarse, half = default_face(3000), default_face(5000)
    assert half.n_nodes > coarse.n_nodes
    np.testing.assert_allclose(half.points_m[: coarse.n_nodes], coarse.points_m)
    held = (coarse.labels[coarse.triangles] == R.HELD).all(axis=1)
    assert {tuple(t) for t in coarse.triangles[held]} <= {tuple(t) for t in half.triangles}
    new = np.arange(coarse.n_nodes, half.n_nodes)
    assert np.isin(half.labels[new], R.MOVING_REGIONS + (R.UPPER_FACE,)).all()
    assert np.isin(half.labels[new], R.MOVING_REGIONS).mean() > 0.5
    assert not np.isin(half.labels[new], (R.UPPER_LIP, R.LOWER_LIP)).any()
    np.testing.assert_array_equal(half.lip_pairs, coarse.lip_pairs)
    assert face_mirror(half, envelope_for_mode(PHYSIOLOGICAL, "open")) is not None
