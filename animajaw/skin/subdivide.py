"""Loop subdivision of a triangle mesh with boundaries (Loop 1987; Warren's weights).

Each level splits every triangle into four and smooths: a new vertex on an interior edge is
3/8 of each end plus 1/8 of the two opposite corners, on a boundary edge the midpoint; an old
interior vertex of valence k keeps 1 - k beta of itself and beta of each neighbour (beta = 3/16
for k = 3, else 3/(8k)), an old boundary vertex 3/4 of itself and 1/8 of its two boundary
neighbours. ``fixed`` vertices (the corners of a slit, say) keep their place. The old vertices
keep their indices; the new ones follow, one per edge of ``edges``, so labels can be carried
over by the caller.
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


def loop_subdivide(points: np.ndarray, triangles: np.ndarray, fixed: np.ndarray | None = None,
                   smooth: bool = True) -> Subdivided:
    """One level of Loop subdivision (module docstring); ``smooth=False`` only splits."""
    pts = np.asarray(points, dtype=float)
    tri = np.asarray(triangles, dtype=np.int64)
    n = len(pts)
    half = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])  # (3F, 2)
    opposite = np.concatenate([tri[:, 2], tri[:, 0], tri[:, 1]])
    key = np.sort(half, axis=1)
    edges, inverse, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    if np.any(count > 2):
        raise ValueError("loop_subdivide: an edge in more than two triangles (not a manifold)")
    boundary = count == 1
    mid = 0.5 * (pts[edges[:, 0]] + pts[edges[:, 1]])
    if smooth:
        opp_sum = np.zeros((len(edges), 3))
        np.add.at(opp_sum, inverse, pts[opposite])
        interior = ~boundary
        mid[interior] = 0.375 * (pts[edges[interior, 0]] + pts[edges[interior, 1]]) + 0.125 * opp_sum[interior]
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


#: which region a new vertex between two differently labelled ones joins: the lower rank (so
#: the lips, the Adam's apple and the jaw-carried face do not grow with each level)
_RANK = {6: 0, 0: 1, 4: 2, 1: 3, 5: 4, 2: 5, 3: 6}  # held, upper face, throat, lower face, ...


def refine(points: np.ndarray, triangles: np.ndarray, labels: np.ndarray, levels: int,
           fixed: np.ndarray | None = None, pinned: np.ndarray | None = None):
    """``levels`` of Loop subdivision carrying region labels: (points, triangles, labels,
    fixed). A new vertex takes its edge's label where both ends agree, on a boundary edge the
    label of the end that is not ``fixed`` (the slit's corners, where the lips meet), else the
    lower ranked (``_RANK``). ``fixed`` vertices keep their place, and so do ``pinned`` boundary
    vertices and the new ones between two of them (a boundary kept as a polyline: the closed
    slit's two sides, which smoothed each on its own would part between their vertices)."""
    pts, tri = np.asarray(points, dtype=float), np.asarray(triangles, dtype=np.int64)
    lab = np.asarray(labels, dtype=np.int64)
    fix = np.zeros(len(pts), dtype=bool) if fixed is None else np.asarray(fixed, dtype=bool)
    pin = np.zeros(len(pts), dtype=bool) if pinned is None else np.asarray(pinned, dtype=bool)
    rank = np.vectorize(lambda c: _RANK.get(int(c), 1))
    for _ in range(levels):
        sub = loop_subdivide(pts, tri, fixed=fix | pin)
        a, b = sub.edges[:, 0], sub.edges[:, 1]
        la, lb = lab[a], lab[b]
        new = np.where(rank(la) <= rank(lb), la, lb)
        new = np.where(la == lb, la, new)
        on_b = sub.boundary
        new = np.where(on_b & fix[a] & ~fix[b], lb, new)
        new = np.where(on_b & fix[b] & ~fix[a], la, new)
        lab = np.concatenate([lab, new])
        pin = np.concatenate([pin, on_b & pin[a] & pin[b]])
        fix = np.concatenate([fix, np.zeros(len(sub.edges), dtype=bool)])
        pts, tri = sub.points, sub.triangles
    return pts, tri, lab, fix


def levels_for(n_vertices: int, n_edges: int, n_faces: int, n_wanted: int) -> tuple[int, int]:
    """(level, node count) of the Loop subdivision level whose node count is nearest
    ``n_wanted`` on a log scale, for a mesh of these counts (each level adds a node per edge,
    splits each edge in two and adds three edges inside each triangle)."""
    target = np.log(max(int(n_wanted), 1))
    best = (0, n_vertices)
    v, e, f, level = n_vertices, n_edges, n_faces, 0
    while v < 16 * max(int(n_wanted), 1):
        v, e, f, level = v + e, 2 * e + 3 * f, 4 * f, level + 1
        if abs(np.log(v) - target) < abs(np.log(best[1]) - target):
            best = (level, v)
    return best
