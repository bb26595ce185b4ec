"""Loop subdivision of a triangle mesh with boundaries (Loop 1987; Warren's weights).

Each level splits every triangle into four and smooths: a new vertex on an interior edge is
3/8 of each end plus 1/8 of the two opposite corners, on a boundary edge the midpoint; an old
interior vertex of valence k keeps 1 - k beta of itself and beta of each neighbour (beta = 3/16
for k = 3, else 3/(8k)), an old boundary vertex 3/4 of itself and 1/8 of its two boundary
neighbours. ``fixed`` vertices (the corners of a slit, say) keep their place. The old vertices
keep their indices; the new ones follow, one per edge of ``edges``, so labels can be carried
over by the caller.

``split_where`` spends a level on part of a mesh only (the skin the jaw moves, say): the marked
triangles split in four as Loop's do, closed red-green so the mesh stays conforming, the new
vertices placed by Loop's edge rule and the old ones left where they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True)
class Subdivided:
    """points (n + E, 3), triangles (4F, 3), the parent edge (E, 2) of each new vertex (new
    vertex n + e lies on edge ``edges[e]``) and whether that edge was on the boundary (E,)."""

    points: np.ndarray
    triangles: np.ndarray
    edges: np.ndarray
    boundary: np.ndarray


def _edge_points(pts: np.ndarray, tri: np.ndarray, caller: str, smooth: bool = True):
    """(edges (E, 2) sorted, inverse (3F,): the edge of each triangle's sides 01 (all
    triangles), then 12, then 20; boundary (E,); the new point on each edge (E, 3) by Loop's edge
    rule: 3/8 of each end and 1/8 of each opposite corner, the midpoint on a boundary edge (and
    on every edge without ``smooth``)). ValueError naming ``caller`` for a non-manifold mesh."""
    from animajaw.skin.regions import edges_of

    half = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])  # (3F, 2)
    edges, count = edges_of(tri, return_counts=True)
    if np.any(count > 2):
        raise ValueError(f"{caller}: an edge in more than two triangles (not a manifold)")
    span = int(edges.max()) + 1
    half.sort(axis=1)
    inverse = np.searchsorted(edges[:, 0] * span + edges[:, 1], half[:, 0] * span + half[:, 1])
    boundary = count == 1
    mid = 0.5 * (pts[edges[:, 0]] + pts[edges[:, 1]])
    if smooth:
        opposite = np.concatenate([tri[:, 2], tri[:, 0], tri[:, 1]])
        opp_sum = np.zeros((len(edges), 3))
        np.add.at(opp_sum, inverse, pts[opposite])
        interior = ~boundary
        mid[interior] = 0.375 * (pts[edges[interior, 0]] + pts[edges[interior, 1]]) + 0.125 * opp_sum[interior]
    return edges, inverse, boundary, mid


def loop_subdivide(points: np.ndarray, triangles: np.ndarray, fixed: np.ndarray | None = None,
                   smooth: bool = True) -> Subdivided:
    """One level of Loop subdivision (module docstring); ``smooth=False`` only splits."""
    pts = np.asarray(points, dtype=float)
    tri = np.asarray(triangles, dtype=np.int64)
    n = len(pts)
    edges, inverse, boundary, mid = _edge_points(pts, tri, "loop_subdivide", smooth)
    if smooth:
        new_old = _smooth_old(pts, edges, boundary)
        if fixed is not None:
            new_old[np.asarray(fixed, dtype=bool)] = pts[np.asarray(fixed, dtype=bool)]
    else:
        new_old = pts.copy()
    e01, e12, e20 = (inverse[k * len(tri):(k + 1) * len(tri)] + n for k in range(3))
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    out = np.concatenate([
        np.column_stack([a, e01, e20]),
        np.column_stack([e01, b, e12]),
        np.column_stack([e20, e12, c]),
        np.column_stack([e01, e12, e20]),
    ])
    return Subdivided(np.vstack([new_old, mid]), out, edges, boundary)


def _smooth_old(pts: np.ndarray, edges: np.ndarray, boundary: np.ndarray) -> np.ndarray:
    n = len(pts)
    ones = np.ones(len(edges))
    adj = sp.coo_matrix((ones, (edges[:, 0], edges[:, 1])), shape=(n, n))
    adj = (adj + adj.T).tocsr()
    valence = np.asarray(adj.sum(axis=1)).ravel()
    k = np.maximum(valence, 1)
    beta = np.where(k == 3, 3.0 / 16.0, 3.0 / (8.0 * k))
    out = (1.0 - k * beta)[:, None] * pts + beta[:, None] * (adj @ pts)
    be = edges[boundary]
    if len(be):
        badj = sp.coo_matrix((np.ones(len(be)), (be[:, 0], be[:, 1])), shape=(n, n))
        badj = (badj + badj.T).tocsr()
        bval = np.asarray(badj.sum(axis=1)).ravel()
        on = bval > 0
        out[on] = 0.75 * pts[on] + 0.125 * (badj @ pts)[on]
        # a vertex with other than two boundary edges (where boundaries touch) stays put
        odd = on & (bval != 2)
        out[odd] = pts[odd]
    return out


def split_where(points: np.ndarray, triangles: np.ndarray, marked: np.ndarray) -> Subdivided:
    """Split the ``marked`` triangles ((F,) bool) in four as a Loop level does and keep the mesh
    conforming (red-green refinement): a triangle with two or three split edges is split in four
    as well (repeated until none has two), one with a single split edge in two through it. A new
    vertex sits where Loop's edge rule puts it (3/8 of each end, 1/8 of each opposite corner; the
    midpoint on a boundary edge); the old vertices keep their place, so the skin left unsplit is
    unchanged. Returns the ``Subdivided`` of the split edges."""
    pts = np.asarray(points, dtype=float)
    tri = np.asarray(triangles, dtype=np.int64)
    n, f = len(pts), len(tri)
    edges, inverse, boundary, mid = _edge_points(pts, tri, "split_where")
    tri_edges = inverse.reshape(3, f).T  # (F, 3): edges 01, 12, 20 of each triangle
    split = np.zeros(len(edges), dtype=bool)
    split[tri_edges[np.asarray(marked, dtype=bool)]] = True
    while True:
        k = split[tri_edges].sum(axis=1)
        grow = (k == 2)
        if not grow.any():
            break
        split[tri_edges[grow]] = True
    chosen = np.flatnonzero(split)
    new_index = np.full(len(edges), -1, dtype=np.int64)
    new_index[chosen] = n + np.arange(len(chosen))
    m = new_index[tri_edges]  # (F, 3): the new vertex on each edge, -1 where not split
    k = split[tri_edges].sum(axis=1)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    four = k == 3
    e01, e12, e20 = m[four, 0], m[four, 1], m[four, 2]
    out = [tri[k == 0],
           np.column_stack([a[four], e01, e20]), np.column_stack([e01, b[four], e12]),
           np.column_stack([e20, e12, c[four]]), np.column_stack([e01, e12, e20])]
    two = np.flatnonzero(k == 1)
    if len(two):
        which = np.argmax(m[two] >= 0, axis=1)  # the split edge (v_j, v_j+1), v_j+2 opposite
        va = tri[two, which]
        vb = tri[two, (which + 1) % 3]
        vc = tri[two, (which + 2) % 3]
        vm = m[two, which]
        out += [np.column_stack([va, vm, vc]), np.column_stack([vm, vb, vc])]
    return Subdivided(np.vstack([pts, mid[chosen]]), np.concatenate(out), edges[chosen],
                      boundary[chosen])


#: which region a new vertex between two differently labelled ones joins: the lower rank (so
#: the lips, the Adam's apple and the jaw-carried face do not grow with each level)
_RANK = {6: 0, 0: 1, 4: 2, 1: 3, 5: 4, 2: 5, 3: 6}  # held, upper face, throat, lower face, ...


#: how far from the jaw's regions the cheek (upper face, partly carried by the jaw) counts as
#: moving skin for ``coarse_moving_skin``
CHEEK_REACH_M = 0.02


def coarse_moving_skin(points: np.ndarray, triangles: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """(F,) bool: the triangles a half level splits. Those touching the skin the jaw and the
    larynx move (``regions.MOVING_REGIONS`` and the cheek within ``CHEEK_REACH_M`` of the jaw's
    regions) whose longest edge is above the mesh's median edge, but none touching the lips:
    the head has its lips at about half the spacing of its lower face already, and split again
    they crease and fold at the widest opening (a triangle by the corner of the mouth turned
    past 90 degrees, where the level below keeps every one within 73)."""
    from scipy.spatial import cKDTree

    from animajaw.skin.regions import JAW_REGIONS, LOWER_LIP, MOVING_REGIONS, UPPER_FACE, UPPER_LIP

    pts, tri, lab = np.asarray(points), np.asarray(triangles), np.asarray(labels)
    lengths = np.linalg.norm(pts[tri] - pts[np.roll(tri, 1, axis=1)], axis=2)  # (F, 3)
    cheek = lab == UPPER_FACE
    cheek[cheek] = cKDTree(pts[np.isin(lab, JAW_REGIONS)]).query(pts[cheek])[0] < CHEEK_REACH_M
    moving = np.isin(lab, MOVING_REGIONS) | cheek
    lips = np.isin(lab, (UPPER_LIP, LOWER_LIP))
    return (moving[tri].any(axis=1) & ~lips[tri].any(axis=1)
            & (lengths.max(axis=1) > np.median(lengths)))


def refine(points: np.ndarray, triangles: np.ndarray, labels: np.ndarray, levels: int,
           fixed: np.ndarray | None = None, pinned: np.ndarray | None = None,
           moving: bool = False):
    """``levels`` of Loop subdivision carrying region labels: (points, triangles, labels,
    fixed); ``moving``: then one more level, by ``split_where``, on the moving skin that is
    coarser than the rest (``coarse_moving_skin``). A new vertex takes its edge's label where both
    ends agree, on a boundary edge the label of the end that is not ``fixed`` (the slit's
    corners, where the lips meet), else the lower ranked (``_RANK``). ``fixed`` vertices keep
    their place, and so do ``pinned`` boundary vertices and the new ones between two of them (a
    boundary kept as a polyline: the closed slit's two sides, which smoothed each on its own would
    part between their vertices)."""
    pts, tri = np.asarray(points, dtype=float), np.asarray(triangles, dtype=np.int64)
    lab = np.asarray(labels, dtype=np.int64)
    fix = np.zeros(len(pts), dtype=bool) if fixed is None else np.asarray(fixed, dtype=bool)
    pin = np.zeros(len(pts), dtype=bool) if pinned is None else np.asarray(pinned, dtype=bool)
    for _ in range(levels):
        sub = loop_subdivide(pts, tri, fixed=fix | pin)
        pts, tri, lab, fix, pin = _carried(sub, lab, fix, pin)
    if moving:
        marked = coarse_moving_skin(pts, tri, lab)
        pts, tri, lab, fix, pin = _carried(split_where(pts, tri, marked), lab, fix, pin)
    return pts, tri, lab, fix


def _carried(sub: Subdivided, lab, fix, pin):
    """(points, triangles, labels, fixed, pinned) after ``sub``: ``refine``'s rules for the
    labels and the pins of its new vertices."""
    a, b = sub.edges[:, 0], sub.edges[:, 1]
    la, lb = lab[a], lab[b]
    rank = np.vectorize(lambda c: _RANK.get(int(c), 1), otypes=[np.int64])
    new = np.where(rank(la) <= rank(lb), la, lb) if len(la) else la
    new = np.where(la == lb, la, new)
    on_b = sub.boundary
    new = np.where(on_b & fix[a] & ~fix[b], lb, new)
    new = np.where(on_b & fix[b] & ~fix[a], la, new)
    return (sub.points, sub.triangles, np.concatenate([lab, new]),
            np.concatenate([fix, np.zeros(len(sub.edges), dtype=bool)]),
            np.concatenate([pin, on_b & pin[a] & pin[b]]))


def level_counts(n_vertices: int, n_edges: int, n_faces: int, n_wanted: int) -> list[int]:
    """Node counts of Loop levels 0, 1, ... of a mesh of these counts (each level adds a node
    per edge, splits each edge in two and adds three edges inside each triangle), up to the first
    level at or above ``n_wanted``."""
    counts = [int(n_vertices)]
    v, e, f = n_vertices, n_edges, n_faces
    while v < max(int(n_wanted), 1):
        v, e, f = v + e, 2 * e + 3 * f, 4 * f
        counts.append(int(v))
    return counts
